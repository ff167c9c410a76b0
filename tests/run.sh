#!/bin/sh
# tests/run.sh BUILD [PREFIX...] — runs the float suite (build/pn_tests) and the double-precision
# gradient-check suite (build/pn_tests_f64), then prints the combined "N passed, N failed" line.
# Exit status non-zero when any test failed (or a runner crashed).
BUILD=${1:-build}
shift
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
export PANDAS_QUIET=1 PN_PANDAS="$(cd "$BUILD" && pwd)/pandas"
export PN_PANDAS_HOOKS="$(cd "$BUILD" && pwd)/pandas-hooks"   # with the test hooks compiled in
status=0
passed=0 failed=0 skipped=0
for runner in pn_tests pn_tests_f64; do
    echo "== $runner =="
    out=$("$BUILD/$runner" "$@"; echo "exit=$?")
    printf '%s\n' "$out" | grep -v '^exit='
    rc=$(printf '%s\n' "$out" | sed -n 's/^exit=//p')
    line=$(printf '%s\n' "$out" | grep -E '^[0-9]+ passed, [0-9]+ failed' | tail -n 1)
    if [ -z "$line" ]; then
        echo "$runner did not finish (exit $rc): counted as a failure"
        failed=$((failed + 1))
        status=1
        continue
    fi
    [ "$rc" = 0 ] || status=1
    p=$(echo "$line" | sed 's/^\([0-9]*\) passed.*/\1/')
    f=$(echo "$line" | sed 's/.* \([0-9]*\) failed.*/\1/')
    s=$(echo "$line" | sed -n 's/.* \([0-9]*\) skipped.*/\1/p')
    passed=$((passed + p)) failed=$((failed + f)) skipped=$((skipped + ${s:-0}))
done
echo "== all =="
if [ "$skipped" -gt 0 ]; then
    echo "$passed passed, $failed failed, $skipped skipped"
else
    echo "$passed passed, $failed failed"
fi
exit $status
