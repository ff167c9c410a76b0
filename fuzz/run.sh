#!/bin/sh
# fuzz/run.sh FUZZ_BUILD SECONDS HARNESS... — runs each libFuzzer harness for SECONDS on its
# committed seeds (fuzz/corpus/<name>/, read only) and its working corpus (FUZZ_BUILD/corpus/
# <name>/, kept between runs), then prints one line per harness with its executions.
#
# A harness fails on a crash or sanitizer report, a leak (LeakSanitizer, or pn_malloc blocks left:
# fuzz/fuzz_util.h), an input that runs over FUZZ_TIMEOUT seconds (1), RSS over FUZZ_RSS_MB
# (2048), one malloc over FUZZ_MALLOC_MB (512), or bytes held through pn_malloc over the
# per-input limit of fuzz/fuzz_util.h.  The input that failed is kept as
# FUZZ_BUILD/artifacts/<name>-crash-... (or -leak-, -timeout-, -oom-); replay it with
# `FUZZ_BUILD/fuzz_<name> FILE`.  Logs: FUZZ_BUILD/logs/.  libFuzzer's timeout is wall-clock
# time, and on a loaded machine a process can stall past it: so the input of a timeout is
# replayed once, and when it runs in under FUZZ_TIMEOUT seconds of user CPU time the timeout is
# reported as not reproduced (the input kept as ...-timeout-*.not-reproduced) and fuzzing goes
# on for the rest of the time.  Exit status non-zero when any harness failed.
B=${1:?usage: fuzz/run.sh FUZZ_BUILD SECONDS HARNESS...}
S=${2:?seconds}
shift 2
RSS=${FUZZ_RSS_MB:-2048}
MAL=${FUZZ_MALLOC_MB:-512}
TMO=${FUZZ_TIMEOUT:-1}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 PANDAS_QUIET=1
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:quarantine_size_mb=16}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
mkdir -p "$B/logs" "$B/artifacts"
status=0
summary=""
now() { date +%s; }
for bin in "$@"; do
    name=${bin##*/fuzz_}
    mkdir -p "$B/corpus/$name"
    log="$B/logs/$name.log"
    : >"$log"
    end=$(($(now) + S))
    execs=0 notes="" verdict=ok
    while :; do
        left=$((end - $(now)))
        [ "$left" -ge 1 ] || break
        part="$B/logs/$name.part.log"
        "$bin" -max_total_time="$left" -timeout="$TMO" -rss_limit_mb="$RSS" \
            -malloc_limit_mb="$MAL" -print_final_stats=1 -artifact_prefix="$B/artifacts/$name-" \
            ${FUZZ_ARGS:-} "$B/corpus/$name" "fuzz/corpus/$name" >"$part" 2>&1
        rc=$?
        cat "$part" >>"$log"
        e=$(sed -n 's/^stat::number_of_executed_units: *//p' "$part" | tail -n 1)
        execs=$((execs + ${e:-0}))
        [ "$rc" = 0 ] && break
        unit=$(sed -n 's/.*Test unit written to \(.*timeout-[0-9a-f]*\).*/\1/p' "$part" | tail -n 1)
        if [ "$rc" = 70 ] && [ -n "$unit" ]; then
            # replay alone; user CPU time decides (wall time is the machine's load)
            /usr/bin/time -f '%U' -o "$B/logs/$name.replay-time" "$bin" -timeout=$((TMO * 20)) \
                "$unit" >"$B/logs/$name.replay.log" 2>&1
            rrc=$?
            t=$(tail -n 1 "$B/logs/$name.replay-time")
            [ "$rrc" = 0 ] || t=""
            if awk -v t="$t" -v l="$TMO" 'BEGIN { exit !(t != "" && t + 0 < l) }'; then
                notes="$notes, timeout not reproduced (${t}s CPU on replay)"
                mv "$unit" "$unit.not-reproduced"
                continue
            fi
        fi
        verdict="FAILED (exit $rc, see $log)"
        status=1
        grep -E "^==[0-9]+==ERROR|SUMMARY|pn_fuzz:|fuzz:|ALARM|out-of-memory|leak" "$part" | head -n 5
        break
    done
    line=$(printf '%-14s %12s execs in %4ss  %s%s' "$name" "$execs" "$S" "$verdict" "$notes")
    echo "$line"
    summary="$summary$line
"
done
echo "== fuzz: $S s per harness =="
printf '%s' "$summary"
nok=$(printf '%s' "$summary" | grep -c ' ok' || true)
nbad=$(printf '%s' "$summary" | grep -c 'FAILED' || true)
echo "fuzz: $nok passed, $nbad failed"
exit $status
