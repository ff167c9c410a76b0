#!/bin/sh
# tools/setup-deps.sh — installs the Debian packages the build needs, only when missing.
#
#   tools/setup-deps.sh [build|bench|fixtures|web|fuzz|valgrind|blender|python]
#
# build    (default) the libraries the product links against (OpenBLAS: the OpenMP build,
#          libopenblas0-openmp, which the Makefile links by path, see OPENBLAS_DIR) and what the tests use
#          (python3-numpy: a test reads a C-written checkpoint with tools/read_safetensors.py, and
#          the Python package test; pkgconf: the examples are built with `pkg-config pandas`;
#          libopenmpi-dev + openmpi-bin: data-parallel training, src/train/dist.c, and mpirun
#          for its tests);
# bench    adds python3-torch (run on the same OpenMP OpenBLAS) and python3-threadpoolctl (to
#          print which OpenBLAS kernel it chose) for the PyTorch comparison in `make bench`;
# fixtures adds python3-torch to regenerate the reference fixtures (tools/make_reference.py);
# web      adds chromium (driven headless by `make test-web`) and node + npm (the page's bundle).
# fuzz     adds clang, its libFuzzer/sanitizer runtimes, libomp and time (/usr/bin/time) for
#          `make fuzz` / `make fuzz-ci`;
# valgrind adds valgrind for `make valgrind`;
# blender  adds Debian's blender (3.4, run headless by `make test-blender`, tests/blender/);
# python   adds python3-venv, python3-pip, python3-setuptools and python3-wheel: `make test-python`
#          pip-installs python/ offline into a fresh venv (docs/python.md).
# Runs `apt-get update` once, then `apt-get install -y` for the missing packages.  When it cannot
# install (not root, no apt-get, no network) it prints the exact command to run and exits 1.
set -eu

BUILD_PKGS="build-essential libopenblas-dev libopenblas0-openmp liblapacke-dev libsuitesparse-dev \
libarpack2-dev libdnnl-dev libpng-dev libcjson-dev libhdf5-dev libmicrohttpd-dev python3-numpy pkgconf \
libopenmpi-dev openmpi-bin"
WEB_PKGS="chromium"
BENCH_PKGS="python3-torch python3-threadpoolctl"
FIXTURE_PKGS="python3-torch"
FUZZ_PKGS="clang libclang-rt-dev libomp-dev time"
VALGRIND_PKGS="valgrind"
BLENDER_PKGS="blender"
PYTHON_PKGS="python3-venv python3-pip python3-setuptools python3-wheel"

case "${1:-build}" in
    build)    want="$BUILD_PKGS" ;;
    bench)    want="$BUILD_PKGS $BENCH_PKGS" ;;
    fixtures) want="$BUILD_PKGS $FIXTURE_PKGS" ;;
    web)      want="$BUILD_PKGS $WEB_PKGS" ;;
    fuzz)     want="$BUILD_PKGS $FUZZ_PKGS" ;;
    valgrind) want="$BUILD_PKGS $VALGRIND_PKGS" ;;
    blender)  want="$BUILD_PKGS $BLENDER_PKGS" ;;
    python)   want="$BUILD_PKGS $PYTHON_PKGS" ;;
    *) echo "usage: $0 [build|bench|fixtures|web|fuzz|valgrind|blender|python]" >&2; exit 2 ;;
esac

missing=""
for p in $want; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done
# node + npm for `web`: any install that provides the commands will do (Debian's or another)
if [ "${1:-build}" = web ] && ! { command -v node && command -v npm; } >/dev/null 2>&1; then
    missing="$missing nodejs npm"
fi
[ -z "$missing" ] && exit 0

echo "setup: missing Debian packages:$missing" >&2
if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
    echo "setup: cannot install them here (not root or no apt-get). Run:" >&2
    echo "    sudo apt-get update && sudo apt-get install -y$missing" >&2
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
if ! apt-get update -qq >&2 || ! apt-get install -y -qq --no-install-recommends $missing >&2; then
    echo "setup: installing failed (no network?). Install by hand:" >&2
    echo "    apt-get update && apt-get install -y$missing" >&2
    exit 1
fi
echo "setup: installed$missing" >&2
