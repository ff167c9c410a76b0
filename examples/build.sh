#!/bin/sh
# examples/build.sh PREFIX OUTDIR [CFLAGS...] — compiles examples/*.c against the libpandas
# installed in PREFIX (`make install PREFIX=...`), with `pkg-config --cflags --libs pandas` only
# (plus an rpath to the installed library, so the programs run without LD_LIBRARY_PATH) and
# -std=c11, exactly as the examples' header comments say: each defines what it needs itself.
set -eu
prefix=$1 out=$2
shift 2
export PKG_CONFIG_PATH="$prefix/lib/pkgconfig"
pc="$(pkg-config --cflags --libs pandas)"
libdir="$(pkg-config --variable=libdir pandas)"
mkdir -p "$out"
for src in "$(dirname "$0")"/*.c; do
    exe="$out/$(basename "$src" .c)"
    ${CC:-cc} -std=c11 -Wall -Wextra -Wpedantic "$@" "$src" \
        -o "$exe" $pc -Wl,-rpath,"$libdir" -lm
    echo "built $exe"
done
