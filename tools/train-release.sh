#!/bin/sh
# tools/train-release.sh — trains the shipped models (models/README.md) and measures them:
#   models/hand.safetensors   on ../shared/data/mh_hand_xl: train h01-h04 + h07-h24, validate
#                             h25,h26, held out (test) h27-h30
#   models/body.safetensors   on ../shared/data/mh_body_xl: train b01-b04 + b07-b13, validate
#                             b14, held out b15-b18
#   models/face.safetensors   on ../shared/data/ict_face_xl: train f01-f04 + f07-f24, validate
#                             f25,f26, held out f27-f30 (the set's recommended split) — only when
#                             asked for (`face`): the face model is not shipped yet (session 7:
#                             0.27x identity on f27-f30, below issue 25's goals)
# Each run is `pandas train` with its model's recipe (RECIPE_HAND: `--recipe paper --zero-code
# exact`; RECIPE_BODY: the same; session 6; RECIPE_FACE: that with `--loss-scale 1e5 --dropout 0
# --code-scale 60`, session 7, docs/experiments/faces_session7.md; docs/model.md) for a fixed
# number of steps, cut into segments of SEGMENT seconds with exact resumes (the cosine horizon
# is the full --steps, so the segments change nothing in the result); after each segment the
# current model is kept as OUT/NAME.stepN.safetensors, and at the end every snapshot is
# evaluated on the held-out subjects: OUT/NAME.curve.tsv is the curve of held-out error against
# training time (tools/train-curve.py draws the validation curve from the log).
#
# usage: tools/train-release.sh [hand|body|face|all]  (default all = hand + body; `make models`)
# environment:
#   P               the pandas binary (build/pandas)
#   PN_SHARED_DATA  the data folder (../shared/data)
#   OUT             where the runs go (build/release); the best models are copied to models/
#   STEPS_HAND, STEPS_BODY, STEPS_FACE   step budgets (what was shipped, models/README.md)
#   RECIPE_HAND, RECIPE_BODY, RECIPE_FACE the recipe options of each (see above)
#   STEPS2_HAND     the hand run is then resumed to this many steps (0: no second phase, as
#                   shipped in session 6; session 3 used 24000; 0 = no second
#                   phase) on THREADS2 threads (2): a warm restart of the cosine schedule
#   SEGMENT         seconds per training segment (600)
#   THREADS         threads per training (1; bit-identical losses need the same thread count)
#   NICE            nice level (0)
#   MODELS          where the best models, templates and held-out numbers go (models)
#   SKIP_TRAIN=1    only evaluate OUT's runs and copy the best models to models/
set -eu
MODELS=${MODELS:-models}
P=${P:-build/pandas}
D=${PN_SHARED_DATA:-../shared/data}
OUT=${OUT:-build/release}
STEPS_HAND=${STEPS_HAND:-19448}
RECIPE_HAND=${RECIPE_HAND:---recipe paper --zero-code exact}
RECIPE_BODY=${RECIPE_BODY:---recipe paper --zero-code exact}
STEPS_BODY=${STEPS_BODY:-33279}
RECIPE_FACE=${RECIPE_FACE:---recipe paper --zero-code exact --loss-scale 1e5 --dropout 0 --code-scale 60}
STEPS_FACE=${STEPS_FACE:-5472}
STEPS2_HAND=${STEPS2_HAND:-0}
THREADS2=${THREADS2:-2}
SEGMENT=${SEGMENT:-600}
THREADS=${THREADS:-1}
NICE=${NICE:-0}
WHAT=${1:-all}
case "$WHAT" in hand|body|face|all) ;; *) echo "usage: tools/train-release.sh [hand|body|face|all]" >&2; exit 2 ;; esac
[ -x "$P" ] || { echo "train-release: $P: no pandas binary (make first)" >&2; exit 1; }
mkdir -p "$OUT" "$MODELS"

ids() {   # ids PREFIX FIRST LAST -> PREFIX01,...  (two digits)
    i=$2; s=""
    while [ "$i" -le "$3" ]; do s="$s${s:+,}$(printf '%s%02d' "$1" "$i")"; i=$((i + 1)); done
    echo "$s"
}

# family_ratios MODEL SET TEST -> per pose family of the held-out subjects' targets:
# "random_mse random_identity random_ratio public_mse public_identity public_ratio"
family_ratios() {
    nice -n "$NICE" "$P" eval --model "$1" --data "$D/$2" --test "$3" --json 2>/dev/null |
        python3 -c '
import json, sys
f = json.load(sys.stdin)["families"]
out = []
for k in ("random", "public"):
    m, i = f[k]["mse_vertex"], f[k]["identity_mse_vertex"]
    out += ["%.6g" % m, "%.6g" % i, "%.4f" % (m / i)]
print(" ".join(out))'
}

# train_seconds MODEL -> the training wall time recorded in its metadata
train_seconds() {
    python3 -c '
import json, struct, sys
with open(sys.argv[1], "rb") as f:
    n = struct.unpack("<Q", f.read(8))[0]
    print(json.loads(f.read(n)).get("__metadata__", {}).get("train.seconds", "?"))' "$1"
}

# train_segments CMD STEPS MORE: runs CMD --time SEGMENT [MORE], then --resume, until STEPS are
# done; keeps OUT/NAME.stepN.safetensors after each segment (uses $name, $m)
train_segments() {
    more=$3
    while :; do
        # shellcheck disable=SC2086
        nice -n "$NICE" $1 --time "$SEGMENT" $more > "$OUT/$name.segment.out" 2>&1 ||
            { cat "$OUT/$name.segment.out" >&2; exit 1; }
        more="--resume"
        done_steps=$(sed -n 's/^trained \([0-9]*\) steps.*/\1/p' "$OUT/$name.segment.out")
        [ -n "$done_steps" ] || { cat "$OUT/$name.segment.out" >&2; exit 1; }
        cp "$m" "$OUT/$name.step$done_steps.safetensors"
        echo "$name: step $done_steps of $2 ($(date -u +%H:%M:%S))"
        [ "$done_steps" -lt "$2" ] || break
    done
}

# release NAME SET TRAIN VAL TEST TEMPLATE_SUBJECT STEPS STEPS2 WIDTH HELDOUT_SUBJECT HELDOUT_POSES
release() {
    name=$1 set=$2 train=$3 val=$4 test=$5 tsub=$6 steps=$7 steps2=$8 width=$9
    shift 9
    hsub=$1 hposes=$2
    [ -d "$D/$set" ] || { echo "train-release: $D/$set: no such data folder" >&2; exit 1; }
    m="$OUT/$name.safetensors"
    case "$name" in hand) recipe=$RECIPE_HAND ;; face) recipe=$RECIPE_FACE ;; *) recipe=$RECIPE_BODY ;; esac
    base="$P train --data $D/$set --out $m $recipe --width $width \
--train $train --val $val --test $test"
    if [ "${SKIP_TRAIN:-0}" != 1 ]; then
        rm -f "$m" "$m.state" "$m.log.jsonl" "$OUT/$name.best.safetensors" "$OUT/$name".step*.safetensors "$OUT/$name.curve.tsv"
        echo "== $name: $steps steps on $set, segments of $SEGMENT s (log $m.log.jsonl)"
        echo "$base --steps $steps --threads $THREADS" > "$OUT/$name.command"
        git rev-parse HEAD > "$OUT/$name.commit" 2>/dev/null || echo unknown > "$OUT/$name.commit"
        train_segments "$base --steps $steps --threads $THREADS" "$steps" ""
        if [ "$steps2" -gt "$steps" ]; then
            # phase 2: the same run resumed with a later cosine horizon (a warm restart at the
            # schedule's value for step `steps` of `steps2`), on THREADS2 threads
            echo "then: $base --steps $steps2 --threads $THREADS2 --resume" >> "$OUT/$name.command"
            train_segments "$base --steps $steps2 --threads $THREADS2" "$steps2" --resume
        fi
    fi
    # the curve of held-out error against training time: every snapshot on the test subjects
    # (a snapshot already in the curve file of an earlier call is not evaluated again)
    curve="$OUT/$name.curve.tsv"
    touch "$curve"
    echo "# step seconds random_mse identity ratio public_mse identity ratio (held out: $test)" > "$curve.tmp"
    for f in $(ls "$OUT/$name".step*.safetensors | sed 's/.*\.step\([0-9]*\)\.safetensors/\1/' | sort -n); do
        snap="$OUT/$name.step$f.safetensors"
        if grep -q "^$f " "$curve"; then grep "^$f " "$curve" >> "$curve.tmp"; continue; fi
        echo "$f $(train_seconds "$snap") $(family_ratios "$snap" "$set" "$test")" >> "$curve.tmp"
    done
    mv "$curve.tmp" "$curve"
    cat "$curve"
    # the model kept is the one with the best validation MSE (validation subjects only)
    cp "$OUT/$name.best.safetensors" "$MODELS/$name.safetensors"
    rm -f "$MODELS/${name}_template.ply"
    rest=rest; [ -f "$D/$set/templates/${tsub}_rest.ply" ] || rest=neutral   # faces: neutral
    cp "$D/$set/templates/${tsub}_$rest.ply" "$MODELS/${name}_template.ply"
    chmod 644 "$MODELS/${name}_template.ply"
    for l in "$D/$set"/LICENSE*; do   # a set's licence notice travels with its template
        [ -f "$l" ] && cp "$l" "$MODELS/${name}_$(basename "$l")" && chmod 644 "$MODELS/${name}_$(basename "$l")"
    done
    {   # every pose of the held-out subjects, with the means per pose family
        echo "# $name: held-out subjects $test ($set), model models/$name.safetensors"
        echo "# trained by: $(cat "$OUT/$name.command" 2>/dev/null) (commit $(cat "$OUT/$name.commit" 2>/dev/null))"
        echo "# random (new poses) mse identity ratio, public mse identity ratio: $(family_ratios "$MODELS/$name.safetensors" "$set" "$test")"
        nice -n "$NICE" "$P" eval --model "$MODELS/$name.safetensors" --data "$D/$set" \
            --test "$test" 2>/dev/null | sed -n '/split,/,$p'
    } > "$MODELS/$name.heldout.txt"
    cat "$MODELS/$name.heldout.txt"
    # the row the test checks (tests/test_models.c): a few poses of one held-out subject
    row=$(nice -n "$NICE" "$P" eval --model "$MODELS/$name.safetensors" --data "$D/$set" \
        --test "$hsub" --poses "$hposes" --cache "" --json 2>/dev/null |
        sed -n 's/.*\], "n": \([0-9]*\), "mse_vertex": \([^,]*\), .*"identity_mse_vertex": \([^,]*\), "identity_mse_coord".*/\1 \2 \3/p')
    [ -n "$row" ] || { echo "train-release: eval of $name failed" >&2; exit 1; }
    tsv=$MODELS/heldout.tsv
    [ -f "$tsv" ] || echo "# model data subject poses n mse_vertex identity_mse_vertex (tests/test_models.c)" > "$tsv"
    grep -v "^$name " "$tsv" > "$tsv.tmp" || true
    echo "$name $set $hsub $hposes $row" >> "$tsv.tmp"
    mv "$tsv.tmp" "$tsv"
}

HTRAIN="h01,h02,h03,h04,$(ids h 7 24)"
BTRAIN="b01,b02,b03,b04,$(ids b 7 13)"
case "$WHAT" in
hand|all) release hand mh_hand_xl "$HTRAIN" h25,h26 "$(ids h 27 30)" h01 "$STEPS_HAND" \
              "$STEPS2_HAND" 128 h27 'rnd00[0-4]' ;;
esac
case "$WHAT" in
face) release face ict_face_xl "f01,f02,f03,f04,$(ids f 7 24)" f25,f26 "$(ids f 27 30)" f01 \
              "$STEPS_FACE" 0 128 f27 'rnd00[0-4]' ;;
esac
case "$WHAT" in
body|all) release body mh_body_xl "$BTRAIN" b14 "$(ids b 15 18)" b01 "$STEPS_BODY" 0 64 \
              b15 'rnd00[0-2]' ;;
esac
