#!/bin/sh
# bench/run.sh BUILD — runs the C benchmarks and the PyTorch reference scripts in the same run,
# then prints ratios (torch time / our time) for every key measured on both sides.
#
# The PyTorch side runs on OpenBLAS with OpenMP (libopenblas0-openmp) instead of Debian's default
# reference BLAS, with as many threads as ours (PN_BENCH_THREADS, default: nproc), so the ratio is
# fair.  Results: build/bench/results.txt.
set -eu
BUILD=${1:-build}
THREADS=${PN_BENCH_THREADS:-$(nproc)}
OUT=$BUILD/bench
mkdir -p "$OUT"
export OMP_NUM_THREADS=$THREADS OPENBLAS_NUM_THREADS=$THREADS PANDAS_QUIET=1
echo "== C benchmarks ($THREADS threads) =="
"$BUILD/pn_bench" | tee "$OUT/c.txt"
OBLAS_DIR=$(dpkg -L libopenblas0-openmp 2>/dev/null | grep '/libblas.so.3$' | head -n 1 | xargs -r dirname)
: > "$OUT/torch.txt"
for py in bench/torch_*.py; do
    [ -e "$py" ] || continue
    echo "== PyTorch reference: $py (BLAS: ${OBLAS_DIR:-default}) =="
    LD_LIBRARY_PATH="${OBLAS_DIR:+$OBLAS_DIR:}${LD_LIBRARY_PATH:-}" \
        "${PYTHON:-/usr/bin/python3}" "$py" --threads "$THREADS" | tee -a "$OUT/torch.txt"
done
echo "== ratios (PyTorch ms / C ms; > 1 means we are faster) =="
cat "$OUT/c.txt" "$OUT/torch.txt" | awk '
    $1 == "RESULT" { k = $2; if (k ~ /^torch:/) { t[substr(k, 7)] = $3 } else { c[k] = $3; order[n++] = k } }
    END { for (i = 0; i < n; i++) { k = order[i]; if (k in t && c[k] > 0)
            printf "  %-40s C %10.3f ms  torch %10.3f ms  ratio %6.2fx\n", k, c[k], t[k], t[k] / c[k] } }' \
    | tee "$OUT/ratios.txt"
