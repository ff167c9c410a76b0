#!/bin/sh
# bench/run.sh BUILD — runs the C benchmarks and the PyTorch reference scripts in the same run,
# then prints ratios (torch time / our time) for every key measured on both sides, and the
# summary table of issue 14 (rows x {pytorch, pandas, ratio, goal}).
#
# Two passes, both sides each time:
#   1. "env"   the environment as it is (all C benchmarks, both PyTorch scripts);
#   2. "unset" OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE removed for those commands alone (the model
#              benchmarks only): OpenBLAS then picks its kernel for this CPU by itself.
# Each pass prints the OpenBLAS kernel each side runs ("openblas: core ...").
# The 7994-vertex body (mh_body subdivided once) runs in a process of its own on each side, so
# that its peak RSS is its own.
#
# The PyTorch side runs on OpenBLAS with OpenMP (libopenblas0-openmp, the same build our
# executables link) instead of Debian's default reference BLAS, with as many threads as ours
# (PN_BENCH_THREADS, default: nproc), so the ratio is fair.  Results: BUILD/bench/*.txt.
# PN_BENCH_PASSES="env unset" (default) selects the passes.
set -eu
BUILD=${1:-build}
THREADS=${PN_BENCH_THREADS:-$(nproc)}
PASSES=${PN_BENCH_PASSES:-env unset}
OUT=$BUILD/bench
PY=${PYTHON:-/usr/bin/python3}
mkdir -p "$OUT"
export OMP_NUM_THREADS=$THREADS OPENBLAS_NUM_THREADS=$THREADS PANDAS_QUIET=1
OBLAS_DIR=$(dpkg -L libopenblas0-openmp 2>/dev/null | grep '/libblas.so.3$' | head -n 1 | xargs -r dirname)
TLD="${OBLAS_DIR:+$OBLAS_DIR:}${LD_LIBRARY_PATH:-}"

# run_pass NAME ENV-PREFIX...: both sides, results in $OUT/NAME.c.txt and $OUT/NAME.torch.txt
run_pass() {
    name=$1
    shift
    c="$OUT/$name.c.txt" t="$OUT/$name.torch.txt"
    : > "$c"
    : > "$t"
    if [ "$name" = env ]; then
        echo "== [$name] C benchmarks ($THREADS threads) =="
        "$@" "$BUILD/pn_bench" | tee -a "$c"
    else
        echo "== [$name] C model benchmarks ($THREADS threads, $*) =="
        "$@" "$BUILD/pn_bench" model_ | tee -a "$c"
    fi
    "$@" "$BUILD/pn_bench" solo_model_body8k | tee -a "$c"
    for py in bench/torch_*.py; do
        [ -e "$py" ] || continue
        case "$py" in *torch_model.py) ;; *) [ "$name" = env ] || continue ;; esac
        echo "== [$name] PyTorch reference: $py (BLAS: ${OBLAS_DIR:-default}) =="
        if [ "${py##*/}" = torch_model.py ]; then
            "$@" env LD_LIBRARY_PATH="$TLD" "$PY" "$py" --threads "$THREADS" --only hand800,body2000 | tee -a "$t"
            "$@" env LD_LIBRARY_PATH="$TLD" "$PY" "$py" --threads "$THREADS" --only body7994 | tee -a "$t"
        else
            "$@" env LD_LIBRARY_PATH="$TLD" "$PY" "$py" --threads "$THREADS" | tee -a "$t"
        fi
    done
    echo "== [$name] ratios (PyTorch ms / C ms; > 1 means we are faster) =="
    cat "$c" "$t" | awk '
        $1 == "RESULT" { k = $2; if (k ~ /^torch:/) { t[substr(k, 7)] = $3 } else { c[k] = $3; order[n++] = k } }
        END { for (i = 0; i < n; i++) { k = order[i]; if (k in t && c[k] > 0)
                printf "  %-40s C %10.3f ms  torch %10.3f ms  ratio %6.2fx\n", k, c[k], t[k], t[k] / c[k] } }' \
        | tee "$OUT/$name.ratios.txt"
}

# summary NAME: the table from the RESULT lines of pass NAME
summary() {
    name=$1
    echo "== [$name] summary (issue 14; medians of >= 5; 'ratio' = how many times better pandas is) =="
    cat "$OUT/$name.c.txt" "$OUT/$name.torch.txt" | awk '
        $1 == "RESULT" { k = $2; side = "c"; if (k ~ /^torch:/) { side = "t"; k = substr(k, 7) }
                         ms[side, k] = $3; rss[side, k] = $5 }
        function row(label, key, kind, goal, goalop,    tv, cv, r, ok, ts, cs, rs, unit) {
            tv = ""; cv = ""
            if (kind == "ms") { tv = ms["t", key]; cv = ms["c", key] }
            else if (kind == "sps") { if (ms["t", key] > 0) tv = 8000 / ms["t", key]; if (ms["c", key] > 0) cv = 8000 / ms["c", key] }
            else if (kind == "rss") { tv = rss["t", key]; cv = rss["c", key] }
            r = (tv != "" && cv != "" && cv > 0 && tv > 0) ? (kind == "sps" ? cv / tv : tv / cv) : 0
            ok = cv == "" ? "?" : (goalop == "<=" ? (cv <= goal ? "met" : "not met") : (cv >= goal ? "met" : "not met"))
            ts = (tv == "") ? "-" : sprintf("%.2f", tv)
            cs = (cv == "") ? "-" : sprintf("%.2f", cv)
            rs = (r > 0) ? sprintf("%.2fx", r) : "-"
            unit = (kind == "ms") ? "ms" : ((kind == "rss") ? "MiB" : "/s")
            printf("| %-48s | %10s | %10s | %7s | %-12s %-7s |\n", label, ts, cs, rs,
                   sprintf("%s %g %s", goalop, goal, unit), ok)
        }
        END {
            printf("| %-48s | %10s | %10s | %7s | %-20s |\n", "", "pytorch", "pandas", "ratio", "goal")
            row("train step, batch 1, hand 800 v (ms)", "model/train_step_b1/hand800", "ms", 40, "<=")
            row("train step, batch 1, body 2000 v (ms)", "model/train_step_b1/body2000", "ms", 100, "<=")
            row("train step, batch 1, body 7994 v (ms)", "model/train_step_b1/body7994", "ms", 450, "<=")
            row("training throughput, hand, batch 8 (samples/s)", "model/train_step_b8/hand800", "sps", 50, ">=")
            row("training throughput, body 2000 v, batch 8 (/s)", "model/train_step_b8/body2000", "sps", 18, ">=")
            row("inference, new pose, cached source, hand (ms)", "model/infer_cached_source/hand800", "ms", 5, "<=")
            row("inference, new pose, cached source, body (ms)", "model/infer_cached_source/body2000", "ms", 12, "<=")
            row("full-field decode, hand (ms)", "model/decode/hand800", "ms", 1.5, "<=")
            row("full-field decode, body (ms)", "model/decode/body2000", "ms", 4, "<=")
            row("peak RSS, training, 7994 v (MiB)", "model/train_step_b1/body7994", "rss", 450, "<=")
        }' | tee "$OUT/$name.summary.txt"
}

for p in $PASSES; do
    case "$p" in
        env) run_pass env env ;;
        unset) run_pass unset env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE ;;
        *) echo "bench/run.sh: unknown pass '$p' (env, unset)" >&2; exit 2 ;;
    esac
done
for p in $PASSES; do summary "$p"; done
