#!/bin/sh
# examples/build.sh PREFIX OUTDIR [CFLAGS...] — compiles examples/*.c against the libpandas
# installed in PREFIX (`make install PREFIX=...`) with the command line of each example's header
# comment ("Build: cc ... $(pkg-config --cflags --libs pandas) ... -o NAME"), run as written but
# for the output folder (-o OUTDIR/NAME), the warnings -Wall -Wextra -Wpedantic, the extra
# CFLAGS and an rpath to the installed library (so that the programs run without
# LD_LIBRARY_PATH).  An example without such a line is an error.
set -eu
prefix=$(cd "$1" && pwd) out=$2
shift 2
export PKG_CONFIG_PATH="$prefix/lib/pkgconfig"
libdir="$(pkg-config --variable=libdir pandas)"
mkdir -p "$out"
out=$(cd "$out" && pwd)
cd "$(dirname "$0")"
for src in *.c; do
    line=$(sed -n 's/^ \* Build: //p' "$src")
    case "$line" in
        "cc "*"$src "*" -o $(basename "$src" .c)") ;;
        *) echo "examples/$src: its header has no line 'Build: cc ... $src ... -o $(basename "$src" .c)'"
           exit 1 ;;
    esac
    cmd="${CC:-cc} ${line#cc }"
    eval "${cmd% -o *} -o \"\$out/$(basename "$src" .c)\" -Wall -Wextra -Wpedantic \"\$@\" \
        -Wl,-rpath,\"\$libdir\""
    echo "built $out/$(basename "$src" .c): $line"
done
