#!/bin/sh
# tools/valgrind.sh BUILD PREFIX... — runs BUILD/pn_tests PREFIX... under valgrind memcheck
# (--error-exitcode=1 --leak-check=full; children traced, except system programs), one thread
# (OpenMP and OpenBLAS), with the `pandas` the CLI tests call from BUILD.  Any invalid access,
# use of uninitialised memory or leak (definite or possible) fails.  `make valgrind` builds BUILD
# without -march=native and runs the subset the Makefile lists (docs/reliability.md).
B=${1:?usage: tools/valgrind.sh BUILD PREFIX...}
shift
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 PANDAS_QUIET=1
B=$(cd "$B" && pwd)   # absolute: the CLI tests run children in other folders
export PN_PANDAS="$B/pandas"
log="$B/valgrind.log"
valgrind -q --error-exitcode=1 --leak-check=full --trace-children=yes \
    --trace-children-skip='/usr/bin/*,/usr/lib/*,*python*' \
    --log-file="$B/valgrind.%p.log" "$B/pn_tests" "$@"
rc=$?
cat "$B"/valgrind.*.log > "$log" 2>/dev/null
rm -f "$B"/valgrind.[0-9]*.log
if [ -s "$log" ]; then
    echo "valgrind reported (full log: $log):"
    head -n 60 "$log"
    rc=1
fi
[ "$rc" = 0 ] && echo "valgrind: clean"
exit $rc
