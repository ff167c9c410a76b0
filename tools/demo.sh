#!/bin/sh
# tools/demo.sh BUILD — the main job on the embedded synthetic data (`make demo`).
#
# Generates a synthetic hand set (pandas synth hand), trains a small PaNDaS model on it (a few
# minutes on 2 cores; PANDAS_DEMO_TRAIN_SECONDS, default 240), then writes a partial
# interpolation of one finger (binary and soft mask, with the locality report), a mix of two poses
# on two parts, a full interpolation and a statistics run, with figures when `pandas render`
# exists, and the same partial edit from Python (pandasmesh over BUILD/libpandas.so, which
# `make demo` builds; skipped without Debian's python3-numpy).  Everything goes to one folder ($PANDAS_DEMO_DIR, default BUILD/demo) whose path and a
# summary (README.txt there) are printed at the end.  A second run reuses the data, the operator
# cache and the trained model (delete DIR/model to retrain).
set -eu
BUILD=${1:-build}
P="$BUILD/pandas"
OUT=${PANDAS_DEMO_DIR:-$BUILD/demo}
SECS=${PANDAS_DEMO_TRAIN_SECONDS:-240}
CACHE="$OUT/cache"
mkdir -p "$OUT"
has() { "$P" help "$1" >/dev/null 2>&1; }
step() { printf '\n== %s ==\n' "$*"; }
SUMMARY="$OUT/README.txt"
note() { printf '%s\n' "$*" >> "$SUMMARY"; }
: > "$SUMMARY"
note "PaNDaS demo ($(date -u '+%Y-%m-%d %H:%M UTC')): what each file shows"
note ""

# ---- 1. data ---------------------------------------------------------------------------------
if has synth; then
    step "1. synthetic hand set (pandas synth hand)"
    if [ -f "$OUT/hand/dataset.json" ]; then echo "(cached: $OUT/hand)"
    else "$P" synth hand --out "$OUT/hand" --identities 4 --poses 12 --sequences 2 --frames 6 \
             --vertices 800 --remeshed 1 --seed 1 --quiet
    fi
    DATA="$OUT/hand"
    SUBJ=s01
    TEMPLATE="$DATA/templates/${SUBJ}_rest.ply"
    MASKS="$DATA/masks"
else
    step "1. data: no synthetic generator, using ../shared/data/mh_hand"
    DATA=../shared/data/mh_hand
    SUBJ=h01
    TEMPLATE="$DATA/templates/${SUBJ}_rest.ply"
    MASKS=""
fi
note "hand/                 the synthetic data set (templates/, poses/, labels/, masks/, dataset.json)"
"$P" info mesh "$TEMPLATE" > "$OUT/template-info.txt"
if "$P" info dataset --help >/dev/null 2>&1; then
    "$P" info dataset "$DATA" > "$OUT/dataset-info.txt" 2>&1 || true
    tail -n 6 "$OUT/dataset-info.txt"
fi

# ---- 2. model ---------------------------------------------------------------------------------
MODEL="$OUT/model/hand.safetensors"
step "2. a small model (pandas train, ${SECS} s budget)"
mkdir -p "$OUT/model"
if [ -f "$MODEL" ]; then
    echo "(cached: $MODEL)"
else
    if has prepare; then "$P" prepare "$DATA" --k-eig 32 --cache "$CACHE" 2>&1 | tail -n 2; fi
    "$P" train --recipe paper --data "$DATA" --out "$MODEL" --width 32 --blocks 2 --k-eig 32 --latent 32 \
        --decoder-width 64 --lr 1e-3 --dropout 0 --time "$SECS" --val-every 5 \
        --cache "$CACHE" 2>&1 | tee "$OUT/model/train.txt" | grep -v '^train: [0-9]' || true
fi
"$P" eval --model "$MODEL" --data "$DATA" --cache "$CACHE" > "$OUT/model/eval.txt" 2>&1 || true
TRAINED=$(grep -E '^trained' "$OUT/model/train.txt" 2>/dev/null | head -n 1 || true)
EVAL=$(tail -n 1 "$OUT/model/eval.txt")
echo "$EVAL"
note "model/hand.safetensors  the trained model (width 32, 2 blocks, K 32, latent 32, decoder 64)"
note "    training: ${TRAINED:-see model/train.txt}"
note "    test:     $EVAL"
note ""

C="--model $MODEL --cache $CACHE --source $TEMPLATE"
POSE_I="$DATA/poses/${SUBJ}_index-flex.ply"
POSE_T="$DATA/poses/${SUBJ}_thumb-flex.ply"
MASK_I="$MASKS/${SUBJ}_index.npy"
MASK_T="$MASKS/${SUBJ}_thumb.npy"
if [ -z "$MASKS" ] || [ ! -f "$MASK_I" ]; then
    echo "no part masks in $DATA: the editing steps need the synthetic set"; exit 1
fi

# ---- 3. partial interpolation of one finger ----------------------------------------------------
step "3. partial interpolation of the index finger (pandas partial, 5 steps)"
"$P" mask --mesh "$TEMPLATE" --from "$MASK_I" --grow 0.02 --out "$OUT/index_grown.npy" \
    --preview "$OUT/index_grown_mask.ply"
"$P" partial $C --target "$POSE_I" --mask "$OUT/index_grown.npy" --steps 5 --report \
    --out "$OUT/partial" | tee "$OUT/partial-report.txt" | grep -E 'locality|normal|against'
"$P" partial $C --target "$POSE_I" --mask "$OUT/index_grown.npy" --soft 0.02 --report \
    --out "$OUT/partial-soft" > "$OUT/partial-soft-report.txt"
"$P" partial $C --target "$POSE_I" --mask "$OUT/index_grown.npy" --plain --report \
    --out "$OUT/partial-plain" > "$OUT/partial-plain-report.txt"
note "index_grown.npy       face mask: the index finger grown by 2 cm into the palm (pandas mask)"
note "partial/partial_00K.ply  the index finger bending from the rest pose (alpha = K/4), the"
note "                      rest of the hand in place; vertex colours show the mask"
note "partial-soft/         the same at alpha = 1 with a soft mask (heat diffusion, width 2 cm)"
note "partial-plain/        the same at alpha = 1 decoded plainly (D(f,Z), no residual)"
note "    locality (mean displacement outside / inside the mask; border normal-angle error vs the"
note "    ground-truth pose, degrees):"
for v in partial partial-soft partial-plain; do
    f="$OUT/$v-report.txt"
    R=$(grep -o 'ratio [0-9.e-]*' "$f" | head -n 1)
    A=$(grep -o 'error [0-9.e-]* deg' "$f" | head -n 1)
    note "      $v: $R; border normal-angle $A"
done
note ""

# ---- 4. mix of two poses on two parts ------------------------------------------------------------
step "4. mix: thumb of one pose, index finger of another (pandas mix)"
"$P" mix $C --pose "$POSE_T" --mask "$MASK_T" --pose "$POSE_I" --mask "$MASK_I" --out "$OUT/mix"
note "mix/mix.ply           thumb from ${SUBJ}_thumb-flex, index from ${SUBJ}_index-flex, the rest of the"
note "                      hand at rest (colours: the union of the two masks)"

# ---- 5. full interpolation ----------------------------------------------------------------------
step "5. full interpolation rest -> pose (pandas interp, 6 steps)"
"$P" interp $C --target "$DATA/poses/${SUBJ}_p003.ply" --steps 6 --out "$OUT/interp" | tail -n 1
note "interp/interp_00K.ply the rest pose morphing into ${SUBJ}_p003 (alpha = K/5)"

# ---- 6. statistics --------------------------------------------------------------------------------
step "6. statistics of the random poses (pandas stats)"
# shellcheck disable=SC2046
"$P" stats $C --out "$OUT/stats" --modes 2 --samples 3 $(ls "$DATA"/poses/${SUBJ}_p0*.ply) | head -n 1
note "stats/mean.ply        the mean pose of ${SUBJ}'s random poses; stats/mode_K_0S.ply: mode K at"
note "                      -2, 0, +2 standard deviations"

# ---- 7. figures -------------------------------------------------------------------------------------
if has render; then
    step "7. figures (pandas render)"
    R="--size 320x320 --azimuth 90 --elevation 60"
    # shellcheck disable=SC2086
    "$P" render "$OUT"/partial/partial_00*.ply "$POSE_I" --mask "$OUT/index_grown.npy" \
        --mask-panels 1,2,3,4,5 $R --out "$OUT/partial.png"
    # shellcheck disable=SC2086
    "$P" render "$TEMPLATE" "$OUT/partial/partial_004.ply" "$OUT/partial-soft/partial_000.ply" \
        "$OUT/partial-plain/partial_000.ply" "$POSE_I" --captions "rest,binary,soft,plain,truth" \
        --error-to "$POSE_I" --colorbar-label "distance to truth" $R --out "$OUT/partial-compare.png"
    # shellcheck disable=SC2086
    "$P" render "$POSE_T" "$POSE_I" "$OUT/mix/mix.ply" --captions "thumb pose,index pose,mix" \
        $R --out "$OUT/mix.png"
    # shellcheck disable=SC2086
    "$P" render "$OUT"/interp/interp_00*.ply $R --out "$OUT/interp.png"
    # shellcheck disable=SC2086
    "$P" render "$OUT"/interp/interp_00*.ply $R --out "$OUT/interp.gif" --delay 25
    note ""
    note "partial.png           the partial interpolation strip (mask in orange) and the true pose"
    note "partial-compare.png   binary / soft / plain partial deformations coloured by the distance"
    note "                      to the true pose"
    note "mix.png, interp.png, interp.gif   the mix and the full interpolation"
fi

# ---- 8. the same edit from Python ----------------------------------------------------------------
if [ -f "$BUILD/libpandas.so" ] && /usr/bin/python3 -c "import numpy" 2>/dev/null; then
    step "8. the same partial edit from Python (pandasmesh over $BUILD/libpandas.so)"
    ROOT=$(cd "$(dirname "$0")/.." && pwd)
    PYTHONPATH="$ROOT/python" PANDASMESH_LIBRARY="$BUILD/libpandas.so" /usr/bin/python3 - \
        "$MODEL" "$CACHE" "$TEMPLATE" "$POSE_I" "$OUT/index_grown.npy" "$OUT" <<'PYEOF'
import sys
import numpy as np
import pandasmesh as pm
model, cache, template, pose, mask, out = sys.argv[1:]
src = pm.Model(model, cache=cache).source(pm.Mesh.read(template))
m = src.mask_read(mask)
V = src.partial(src.code(pm.Mesh.read(pose)), alpha=1.0, mask=m)
src.write(V, out + "/python_partial.ply", mask=m)
d = np.abs(V - pm.Mesh.read(out + "/partial/partial_004.ply").vertices).max()
print("python_partial.ply: max |python - pandas partial (alpha 1)| = %.2e" % d)
PYEOF
    note ""
    note "python_partial.ply    the index edit at alpha = 1 made from Python (docs/python.md), the"
    note "                      same vertices as partial/partial_004.ply"
fi

step "done"
cat "$SUMMARY"
echo
echo "outputs in: $OUT"
