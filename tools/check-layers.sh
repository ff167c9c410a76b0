#!/bin/sh
# tools/check-layers.sh — fails when a module includes a module above it
# (docs/design.md "The layers": each folder depends only on the folders listed before it).  Run by `make test`.
order="core mesh linalg geom nn model data synth edit render train api serve cli"
cd "$(dirname "$0")/.." || exit 2
rank() { i=0; for d in $order; do [ "$d" = "$1" ] && { echo $i; return; }; i=$((i + 1)); done; echo -1; }
bad=0
for f in src/*/*.c src/*/*.h; do
    [ -f "$f" ] || continue
    mod=${f#src/}; mod=${mod%%/*}
    rm=$(rank "$mod")
    for inc in $(sed -n 's/^#include "\([a-z]*\)\/.*/\1/p' "$f" | sort -u); do
        ri=$(rank "$inc")
        if [ "$ri" -gt "$rm" ]; then
            echo "layering: $f includes $inc/ (above $mod/)"
            bad=1
        fi
    done
done
[ $bad = 0 ] && echo "layering: no module includes one above it ($order)"
exit $bad
