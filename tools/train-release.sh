#!/bin/sh
# tools/train-release.sh — reproduces the shipped models (models/README.md):
#   models/hand.safetensors   trained on ../shared/data/mh_hand_xl, h25,h26 validation, h27-h30 held out
#   models/body.safetensors   trained on ../shared/data/mh_body_xl, b14 validation, b15-b18 held out
# and their held-out numbers (models/<name>.heldout.txt, the row of models/heldout.tsv).
#
# usage: tools/train-release.sh [hand|body|all]      (default all; `make models` runs it)
# environment:
#   P               the pandas binary (build/pandas)
#   PN_SHARED_DATA  the data folder (../shared/data)
#   OUT             where the runs go (build/release); the models are then copied to models/
#   STEPS_HAND, STEPS_BODY   step budgets (the shipped ones by default, see models/README.md;
#                   60 quiet minutes on 2 cores is about 10000 / 4000 steps of batch 8 at
#                   width 128, see models/README.md "Budget")
#   RESUME_BODY     the body run is then resumed to this many steps (300; 0 = no second part)
#   THREADS         threads per training (1; the shipped hand used 2, the body 1: bit-identical
#                   losses need the same thread count)
#   NICE            nice level (0)
#   SKIP_TRAIN=1    only copy OUT/NAME.best.safetensors to models/ and evaluate it
# The template shipped beside each model is a TRAINING subject's neutral mesh (h01, b01; CC0).
set -eu
P=${P:-build/pandas}
D=${PN_SHARED_DATA:-../shared/data}
OUT=${OUT:-build/release}
STEPS_HAND=${STEPS_HAND:-4000}
STEPS_BODY=${STEPS_BODY:-150}
THREADS=${THREADS:-1}
RESUME_BODY=${RESUME_BODY:-300}
NICE=${NICE:-0}
WHAT=${1:-all}
mkdir -p "$OUT" models

ids() {   # ids PREFIX FIRST LAST -> PREFIX01,...  (two digits)
    i=$2; s=""
    while [ "$i" -le "$3" ]; do s="$s${s:+,}$(printf '%s%02d' "$1" "$i")"; i=$((i + 1)); done
    echo "$s"
}

# release NAME SET TRAIN VAL TEST TEMPLATE_SUBJECT STEPS WARMUP WIDTH HELDOUT_SUBJECT HELDOUT_POSES
#         RESUME_STEPS BATCH
release() {
    name=$1 set=$2 train=$3 val=$4 test=$5 tsub=$6 steps=$7 warmup=$8 width=$9
    shift 9
    hsub=$1 hposes=$2 resume=$3 batch=$4
    [ -d "$D/$set" ] || { echo "train-release: $D/$set: no such data folder" >&2; exit 1; }
    m="$OUT/$name.safetensors"
    if [ "${SKIP_TRAIN:-0}" != 1 ]; then
    rm -f "$m" "$m.state" "$m.log.jsonl" "$OUT/$name.best.safetensors"
    echo "== $name: $steps steps on $set (log $m.log.jsonl)"
    ck=$((steps / 15)); [ "$ck" -ge 1 ] || ck=1   # checkpoints only: they do not change the run
    for s in "$steps" "$resume"; do
        [ "$s" -gt 0 ] || continue
        more=""; [ "$s" = "$steps" ] || more="--resume"
        nice -n "$NICE" "$P" train --data "$D/$set" --out "$m" --recipe default --width "$width" \
            --lr 3e-4 --schedule cosine --warmup "$warmup" --batch "$batch" --batch-mix subject --clip 1 \
            --steps "$s" $more --train "$train" --val "$val" --test "$test" \
            --checkpoint-steps "$ck" --threads "$THREADS"
    done
    fi
    # the model kept is the one with the best validation MSE (validation subjects only)
    cp "$OUT/$name.best.safetensors" "models/$name.safetensors"
    rm -f "models/${name}_template.ply"
    cp "$D/$set/templates/${tsub}_rest.ply" "models/${name}_template.ply"
    chmod 644 "models/${name}_template.ply"
    {   # every pose of the held-out subjects, with the means per pose family
        echo "# $name: held-out subjects $test ($set), model models/$name.safetensors"
        nice -n "$NICE" "$P" eval --model "models/$name.safetensors" --data "$D/$set" \
            --test "$test" 2>/dev/null | sed -n '/split,/,$p'
    } > "models/$name.heldout.txt"
    cat "models/$name.heldout.txt"
    # the row the test checks (tests/test_models.c): a few poses of one held-out subject
    row=$(nice -n "$NICE" "$P" eval --model "models/$name.safetensors" --data "$D/$set" \
        --test "$hsub" --poses "$hposes" --cache "" --json 2>/dev/null |
        sed -n 's/.*\], "n": \([0-9]*\), "mse_vertex": \([^,]*\), .*"identity_mse_vertex": \([^,]*\), "identity_mse_coord".*/\1 \2 \3/p')
    [ -n "$row" ] || { echo "train-release: eval of $name failed" >&2; exit 1; }
    tsv=models/heldout.tsv
    [ -f "$tsv" ] || echo "# model data subject poses n mse_vertex identity_mse_vertex (tests/test_models.c)" > "$tsv"
    grep -v "^$name " "$tsv" > "$tsv.tmp" || true
    echo "$name $set $hsub $hposes $row" >> "$tsv.tmp"
    mv "$tsv.tmp" "$tsv"
}

HTRAIN="h01,h02,h03,h04,$(ids h 7 24)"
BTRAIN="b01,b02,b03,b04,$(ids b 7 13)"
case "$WHAT" in
hand|all)
    release hand mh_hand_xl "$HTRAIN" h25,h26 "$(ids h 27 30)" h01 "$STEPS_HAND" 200 128 \
        h27 'rnd00[0-4]' 0 1 ;;
esac
case "$WHAT" in
body|all)
    release body mh_body_xl "$BTRAIN" b14 "$(ids b 15 18)" b01 "$STEPS_BODY" 15 64 \
        b15 'rnd00[0-2]' "$RESUME_BODY" 8 ;;
esac
case "$WHAT" in
hand|body|all) ;;
*) echo "usage: tools/train-release.sh [hand|body|all]" >&2; exit 2 ;;
esac
