#!/bin/sh
# tools/partial-frames.sh — the shipped models' partial edits on held-out subjects against the
# part-only ground truth of ../shared/data, in the paper's world frame and in the parent frame
# (docs/model.md "Partial edits: the parent frame").  One line per edit and frame:
#   model subject pose mask frame error_inside motion_inside error_outside   (metres, mean)
# then the mean error inside per model and frame.
#   tools/partial-frames.sh [BODY_SUBJECTS] [HAND_SUBJECTS]   (default b15..b18, h27..h30)
# Env: PANDAS (default build/pandas), DATA (default ../shared/data).
set -eu
cd "$(dirname "$0")/.."
P=${PANDAS:-build/pandas}
DATA=${DATA:-../shared/data}
BODY=${1:-b15 b16 b17 b18}
HAND=${2:-h27 h28 h29 h30}
[ -x "$P" ] || { echo "partial-frames: $P not built (make)" >&2; exit 2; }
[ -d "$DATA/mh_body_xl" ] || { echo "partial-frames: $DATA/mh_body_xl not found" >&2; exit 2; }
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
out="$T/lines"
: > "$out"
one() { # model set subject pose truth mask
    for fr in world parent; do
        r=$("$P" partial --model "$1" --source "$DATA/$2/templates/$3_rest.ply" \
            --target "$DATA/$2/poses/$3_$4.ply" --mask "$DATA/$2/masks/$6.npy" \
            --reference "$DATA/$2/poses/$3_$5.ply" --report --frame $fr --out "$T/o.ply" 2>&1) || {
            echo "partial-frames: $1 $3 $4 failed: $r" >&2; exit 1; }
        mot=$(echo "$r" | sed -n 's/^locality: mean displacement inside \([0-9.e+-]*\),.*/\1/p')
        ein=$(echo "$r" | sed -n 's/^against the reference: error inside \([0-9.e+-]*\),.*/\1/p')
        eout=$(echo "$r" | sed -n 's/^against the reference: .* outside \([0-9.e+-]*\); border.*/\1/p')
        echo "$1 $3 $4 $6 $fr $ein $mot $eout" | tee -a "$out"
    done
}
for s in $BODY; do
    one body mh_body_xl "$s" fly01 fly01-larmonly larm
    one body mh_body_xl "$s" fight01 fight01-armsonly arms
    one body mh_body_xl "$s" standing05 standing05-rarmonly rarm
    one body mh_body_xl "$s" benchmark benchmark-armsonly arms
    one body mh_body_xl "$s" run01 run01-legsonly legs
    one body mh_body_xl "$s" sit01 sit01-legsonly legs
done
for s in $HAND; do
    for f in index middle ring pinky; do one hand mh_hand_xl "$s" fist "$f-flex" "$f"; done
done
awk '{k = $1 " " $5; s[k] += $6; n[k]++} END {for (k in s) printf "mean error inside, %s: %.4f (%d edits)\n", k, s[k] / n[k], n[k]}' "$out" | sort
