#!/bin/sh
# fuzz/run.sh FUZZ_BUILD SECONDS HARNESS... — runs each libFuzzer harness for SECONDS on its
# committed seeds (fuzz/corpus/<name>/, read only) and its working corpus (FUZZ_BUILD/corpus/
# <name>/, kept between runs), then prints one line per harness with its executions.
#
# A harness fails on a crash or sanitizer report, a leak (LeakSanitizer, or pn_malloc blocks left:
# fuzz/fuzz_util.h), an input that runs over 1 s (-timeout=1), RSS over FUZZ_RSS_MB (2048), one
# malloc over FUZZ_MALLOC_MB (512), or bytes held through pn_malloc over the per-input limit of
# fuzz/fuzz_util.h.  The input that failed is kept as FUZZ_BUILD/artifacts/<name>-crash-... (or
# -leak-, -timeout-, -oom-); replay it with `FUZZ_BUILD/fuzz_<name> FILE`.  Logs: FUZZ_BUILD/logs/.
# Exit status non-zero when any harness failed.
B=${1:?usage: fuzz/run.sh FUZZ_BUILD SECONDS HARNESS...}
S=${2:?seconds}
shift 2
RSS=${FUZZ_RSS_MB:-2048}
MAL=${FUZZ_MALLOC_MB:-512}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 PANDAS_QUIET=1
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:quarantine_size_mb=16}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
mkdir -p "$B/logs" "$B/artifacts"
status=0
summary=""
for bin in "$@"; do
    name=${bin##*/fuzz_}
    mkdir -p "$B/corpus/$name"
    log="$B/logs/$name.log"
    "$bin" -max_total_time="$S" -timeout=1 -rss_limit_mb="$RSS" -malloc_limit_mb="$MAL" \
        -print_final_stats=1 -artifact_prefix="$B/artifacts/$name-" ${FUZZ_ARGS:-} \
        "$B/corpus/$name" "fuzz/corpus/$name" >"$log" 2>&1
    rc=$?
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    speed=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
    if [ "$rc" = 0 ]; then
        verdict=ok
    else
        verdict="FAILED (exit $rc, see $log)"
        status=1
        grep -E "^==[0-9]+==ERROR|SUMMARY|pn_fuzz:|fuzz:|ALARM|out-of-memory|leak" "$log" | head -n 5
    fi
    line=$(printf '%-14s %12s execs %8s/s  %s' "$name" "${execs:-?}" "${speed:-?}" "$verdict")
    echo "$line"
    summary="$summary$line
"
done
echo "== fuzz: $S s per harness =="
printf '%s' "$summary"
exit $status
