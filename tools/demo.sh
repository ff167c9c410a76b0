#!/bin/sh
# tools/demo.sh BUILD — the main job on the embedded default data (`make demo`).
#
# Today: generates a synthetic hand set, checks it, builds its operators and renders a figure,
# running each stage whose command has landed (see README "Status").  Once the model lands
# (issues "The PaNDaS model and its training" and "Localized control") this script trains a small
# model and writes partial interpolations; it is the one place to extend.
# Outputs go to $PANDAS_DEMO_DIR (default build/demo); the folder is printed at the end.
set -eu
BUILD=${1:-build}
P="$BUILD/pandas"
OUT=${PANDAS_DEMO_DIR:-$BUILD/demo}
mkdir -p "$OUT"
has() { "$P" help "$1" >/dev/null 2>&1; }
step() { printf '\n== %s ==\n' "$*"; }
ran=""

if has synth; then
    step "1. synthetic hand set (pandas synth hand)"
    if [ -f "$OUT/hand/dataset.json" ]; then echo "(cached: $OUT/hand)"
    else "$P" synth hand --out "$OUT/hand" --identities 4 --poses 12 --sequences 2 --frames 6 --seed 1
    fi
    ran="$ran synth"
    DATA="$OUT/hand"
else
    step "1. data: no synthetic generator yet, using ../shared/data/mh_hand when present"
    DATA=../shared/data/mh_hand
fi

if [ -d "$DATA" ]; then
    TEMPLATE=$(ls "$DATA"/templates/*.ply | head -n 1)
    step "2. the first template (pandas info mesh)"
    "$P" info mesh "$TEMPLATE" | tee "$OUT/template-info.txt"
    ran="$ran info"
    if has info && "$P" info dataset --help >/dev/null 2>&1; then
        step "3. dataset check (pandas info dataset)"
        "$P" info dataset "$DATA" | tee "$OUT/dataset-info.txt" | tail -n 15
    fi
    if has prepare; then
        step "4. operators of every mesh, cached (pandas prepare)"
        "$P" prepare "$DATA"
        ran="$ran prepare"
    fi
    if has render; then
        step "5. figure of the first template and two poses (pandas render)"
        SUBJ=$(basename "$TEMPLATE" | cut -d_ -f1)
        POSES=$(ls "$DATA"/poses/"${SUBJ}"_*.ply 2>/dev/null | head -n 2)
        # shellcheck disable=SC2086
        "$P" render "$TEMPLATE" $POSES --out "$OUT/figure.png"
        ran="$ran render"
    fi
else
    echo "no data found (expected $DATA)"
fi

step "done"
echo "stages run:$ran"
echo "outputs in: $OUT"
ls -1 "$OUT"
