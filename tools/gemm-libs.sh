#!/bin/sh
# tools/gemm-libs.sh — measures SGEMM of OpenBLAS (the environment as is, and OPENBLAS_CORETYPE /
# OPENBLAS_L2_SIZE unset), oneDNN (libdnnl-dev, if installed) and BLIS (Debian's libblis4-openmp,
# unpacked into a temporary folder with `apt-get download` + `dpkg -x`, never installed) on the
# shapes of a training step, at 1 and THREADS threads.  Run it on a quiet machine.
#   sh tools/gemm-libs.sh [THREADS]      (default: nproc)
set -eu
cd "$(dirname "$0")/.."
TH=${1:-$(nproc)}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
SRC=tools/gemm/gemm.c
INC=$(ls -d /usr/include/x86_64-linux-gnu/openblas-openmp 2>/dev/null || echo /usr/include)
cc -std=c11 -D_XOPEN_SOURCE=700 -O2 -o "$T/openblas" "$SRC" -I"$INC" -lopenblas
have_dnnl=0
if [ -e /usr/include/dnnl.h ]; then cc -std=c11 -D_XOPEN_SOURCE=700 -O2 -DUSE_DNNL -o "$T/dnnl" "$SRC" -ldnnl && have_dnnl=1; fi
have_blis=0
if (cd "$T" && apt-get download libblis4-openmp >/dev/null 2>&1); then
    dpkg -x "$T"/libblis4-openmp_*.deb "$T/blis"
    L=$(dirname "$(find "$T/blis" -name 'libblis.so.4' | head -n 1)")
    ln -sf "$L/libblis.so.4" "$L/libblis.so"
    cc -std=c11 -D_XOPEN_SOURCE=700 -O2 -o "$T/blis" "$SRC" -I"$INC" -L"$L" -lblis -Wl,-rpath,"$L" && have_blis=1
fi
for th in 1 "$TH"; do
    echo "== OpenBLAS, environment as is (OPENBLAS_CORETYPE=${OPENBLAS_CORETYPE:-unset}), $th thread(s)"
    OMP_NUM_THREADS=$th OPENBLAS_NUM_THREADS=$th "$T/openblas"
    echo "== OpenBLAS, OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset, $th thread(s)"
    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE OMP_NUM_THREADS=$th OPENBLAS_NUM_THREADS=$th "$T/openblas"
    if [ $have_dnnl = 1 ]; then
        echo "== oneDNN dnnl_sgemm ($(dpkg-query -W -f '${Version}' libdnnl-dev 2>/dev/null)), $th thread(s)"
        OMP_NUM_THREADS=$th "$T/dnnl"
    fi
    if [ $have_blis = 1 ]; then
        echo "== BLIS (Debian libblis4-openmp), $th thread(s)"
        OMP_NUM_THREADS=$th BLIS_NUM_THREADS=$th "$T/blis"
    fi
done
