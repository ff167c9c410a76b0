#!/bin/sh
# docs/figures/make_figures.sh — regenerates the README/docs figures with `pandas render`.
#
#   sh docs/figures/make_figures.sh [BUILD_DIR]      (default build; run from the repository root)
#   ONLY=heldout sh docs/figures/make_figures.sh     only figure 0 (the shipped models)
#
# Needs ../shared/data (the open MakeHuman / ICT-FaceKit sets).  The one input not made by the
# product is the index-finger face mask, computed here with NumPy from the data (faces whose
# vertices move by more than 2 mm between h01_rest and h01_index-flex); everything drawn is
# drawn by `pandas render`.
set -e
B=${1:-build}
P=$B/pandas
D=${PN_SHARED_DATA:-../shared/data}
H=$D/mh_hand
O=docs/figures
TMP=${TMPDIR:-/tmp}/pandas-figures.$$
mkdir -p "$TMP"
trap 'rm -rf "$TMP"' EXIT

# 0. the README's first figure: a SHIPPED model (models/, `--model hand|body`) on a HELD-OUT
#    subject (h27, b15: never trained on): the partial interpolation of one finger / one arm
#    (alpha = 1/3, 2/3, 1, mask in orange) beside the true pose and the error of the last step.
#    The true poses exist in the data: index-flex is fist applied to the index joints only,
#    fly01-larmonly is fly01 applied to the left-arm joints only (shared/data README).
HX=$D/mh_hand_xl
BX=$D/mh_body_xl
if [ -f models/hand.safetensors ] && [ -d "$HX" ]; then
    $P partial --model hand --source $HX/templates/h27_rest.ply --target $HX/poses/h27_fist.ply \
        --mask $HX/masks/index.npy --steps 4 --report --reference $HX/poses/h27_index-flex.ply \
        --out "$TMP/hand" \
        --render $O/heldout_hand_partial_strip.png --quiet
    $P render $HX/templates/h27_rest.ply "$TMP/hand/partial_001.ply" "$TMP/hand/partial_002.ply" \
        "$TMP/hand/partial_003.ply" $HX/poses/h27_index-flex.ply "$TMP/hand/partial_003.ply" \
        --mask $HX/masks/index.npy --mask-panels 2,3,4 --error-to $HX/poses/h27_index-flex.ply \
        --field-panels 6 --colorbar-label "error (m)" --up x --azimuth 50 --elevation -10 \
        --size 200x260 --captions "h27 (held out),1/3,2/3,index: 1,true pose,error" \
        --out $O/heldout_hand_partial.png
fi
if [ -f models/body.safetensors ] && [ -d "$BX" ]; then
    $P partial --model body --source $BX/templates/b15_rest.ply --target $BX/poses/b15_fly01.ply \
        --mask $BX/masks/larm.npy --steps 4 --report --reference $BX/poses/b15_fly01-larmonly.ply \
        --out "$TMP/body" \
        --render $O/heldout_body_partial_strip.png --quiet
    $P render $BX/templates/b15_rest.ply "$TMP/body/partial_001.ply" "$TMP/body/partial_002.ply" \
        "$TMP/body/partial_003.ply" $BX/poses/b15_fly01-larmonly.ply "$TMP/body/partial_003.ply" \
        --mask $BX/masks/larm.npy --mask-panels 2,3,4 --error-to $BX/poses/b15_fly01-larmonly.ply \
        --field-panels 6 --colorbar-label "error (m)" --elevation 5 --size 200x320 \
        --captions "b15 (held out),1/3,2/3,left arm: 1,true pose,error" \
        --out $O/heldout_body_partial.png
fi
# 0b. the shipped models' latent interpolation on the held-out subjects beside the ground-truth
#     frames of the data set (every joint slerped from rest at t = 0.25, 0.5, 0.75)
if [ -f models/hand.safetensors ] && [ -d "$HX" ]; then
    $P interp --model hand --source $HX/templates/h27_rest.ply --target $HX/poses/h27_fist.ply \
        --steps 5 --out "$TMP/ih" > /dev/null
    $P render "$TMP/ih/interp_001.ply" $HX/poses/h27_fist-t025.ply "$TMP/ih/interp_002.ply" \
        $HX/poses/h27_fist-t050.ply "$TMP/ih/interp_003.ply" $HX/poses/h27_fist-t075.ply \
        --up x --azimuth 50 --elevation -10 --size 200x260 \
        --captions "ours t=0.25,true t=0.25,ours t=0.5,true t=0.5,ours t=0.75,true t=0.75" \
        --out $O/heldout_hand_interp.png
fi
if [ -f models/body.safetensors ] && [ -d "$BX" ]; then
    $P interp --model body --source $BX/templates/b15_rest.ply --target $BX/poses/b15_fight01.ply \
        --steps 5 --out "$TMP/ib" > /dev/null
    $P render "$TMP/ib/interp_001.ply" $BX/poses/b15_fight01-t025.ply "$TMP/ib/interp_002.ply" \
        $BX/poses/b15_fight01-t050.ply "$TMP/ib/interp_003.ply" $BX/poses/b15_fight01-t075.ply \
        --elevation 5 --size 200x320 \
        --captions "ours t=0.25,true t=0.25,ours t=0.5,true t=0.5,ours t=0.75,true t=0.75" \
        --out $O/heldout_body_interp.png
fi
# 0c. the shipped face model on held-out f27: f28's "fear" transferred to f27's mouth region only
#     (pandas transfer --mask), beside the true part-only expression and the error map; and a
#     one-sided smile built by a partial edit (smile restricted to the left half of the face).
#     Faces move by millimetres: the error map's range is fixed to 0..2 mm.
FX=$D/ict_face_xl
if [ -f models/face.safetensors ] && [ -d "$FX" ]; then
    $P transfer --model face --source $FX/templates/f27_neutral.ply \
        --pose-source $FX/templates/f28_neutral.ply --target $FX/expressions/f28_fear.ply \
        --mask $FX/masks/mouth.npy --out "$TMP/face_fear.ply" --quiet
    $P render $FX/templates/f27_neutral.ply $FX/expressions/f28_fear.ply "$TMP/face_fear.ply" \
        $FX/expressions/f27_fear-mouthonly.ply "$TMP/face_fear.ply" \
        --mask $FX/masks/mouth.npy --mask-panels 3 --error-to $FX/expressions/f27_fear-mouthonly.ply \
        --field-panels 5 --range 0:0.002 --colorbar-label "error (m)" --azimuth 15 --elevation 5 \
        --size 220x260 --captions "f27 (held out),f28 fear,f28 fear -> f27 mouth,true,error" \
        --out $O/heldout_face_transfer.png
    $P partial --model face --source $FX/templates/f27_neutral.ply \
        --target $FX/expressions/f27_smile.ply --mask $FX/masks/left.npy --out "$TMP/face_smile.ply" \
        --quiet
    $P render $FX/templates/f27_neutral.ply $FX/expressions/f27_smile.ply "$TMP/face_smile.ply" \
        "$TMP/face_smile.ply" --mask $FX/masks/left.npy --mask-panels 3 \
        --error-to $FX/templates/f27_neutral.ply --field-panels 4 --range 0:0.006 \
        --colorbar-label "moved (m)" --azimuth 15 --elevation 5 --size 220x260 \
        --captions "f27 (held out),smile,smile on the left half,moved" \
        --out $O/heldout_face_smile.png
fi
[ "${ONLY:-}" != heldout ] || exit 0   # ONLY=heldout: just the shipped models' figures

# 1. the four hand templates (palm view, fingers up)
$P render $H/templates/h01_rest.ply $H/templates/h02_rest.ply $H/templates/h03_rest.ply \
    $H/templates/h04_rest.ply --up x --azimuth 90 --elevation 0 --size 240x320 \
    --captions "h01,h02,h03,h04" --out $O/hand_templates.png

# 2. source | target | mask | localized pose | displacement
/usr/bin/python3 - "$H/templates/h01_rest.ply" "$H/poses/h01_index-flex.ply" "$TMP/index.npy" <<'PY'
import sys, numpy as np
def ply(path):
    b = open(path, 'rb').read()
    end = b.index(b'end_header\n') + len(b'end_header\n')
    head = b[:end].decode().split('\n')
    nv = int([l for l in head if l.startswith('element vertex')][0].split()[2])
    nf = int([l for l in head if l.startswith('element face')][0].split()[2])
    V = np.frombuffer(b, '<f4', nv * 3, end).reshape(nv, 3)
    F = np.frombuffer(b, np.dtype([('n', 'u1'), ('i', '<i4', 3)]), nf, end + 12 * nv)['i']
    return V.astype(float), F
V0, F = ply(sys.argv[1]); V1, _ = ply(sys.argv[2])
moved = np.linalg.norm(V1 - V0, axis=1) > 0.002
np.save(sys.argv[3], moved[F].all(axis=1).astype(np.uint8))
PY
$P render $H/templates/h01_rest.ply $H/poses/h01_fist.ply $H/templates/h01_rest.ply \
    $H/poses/h01_index-flex.ply $H/poses/h01_index-flex.ply \
    --mask "$TMP/index.npy" --mask-panels 3,4 --error-to $H/templates/h01_rest.ply --field-panels 5 \
    --colorbar-label "moved (m)" --up x --azimuth 50 --elevation -10 --size 220x290 \
    --captions "source,target: fist,mask: index,partial pose,displacement" \
    --out $O/hand_partial.png

# 3. interpolation strip (ground-truth frames) coloured by the distance to the source, and a GIF
$P render $H/templates/h01_rest.ply $H/poses/h01_fist-t025.ply $H/poses/h01_fist-t050.ply \
    $H/poses/h01_fist-t075.ply $H/poses/h01_fist.ply --error-to $H/templates/h01_rest.ply \
    --colorbar-label "moved (m)" --up x --azimuth 50 --elevation -10 --size 200x260 \
    --captions "t = 0,t = 0.25,t = 0.5,t = 0.75,t = 1" --out $O/hand_fist_strip.png
$P render $H/templates/h01_rest.ply $H/poses/h01_fist-t025.ply $H/poses/h01_fist-t050.ply \
    $H/poses/h01_fist-t075.ply $H/poses/h01_fist.ply $H/poses/h01_fist-t075.ply \
    $H/poses/h01_fist-t050.ply $H/poses/h01_fist-t025.ply --up x --azimuth 50 --elevation -10 \
    --size 160x208 --no-captions --delay 12 --out $O/hand_fist.gif

# 4. a localized face expression and its displacement
F=$D/ict_face
$P render $F/templates/f01_neutral.ply $F/expressions/f01_smile-left.ply \
    $F/expressions/f01_smile-left.ply --error-to $F/templates/f01_neutral.ply --field-panels 3 \
    --colorbar-label "moved (m)" --azimuth 15 --elevation 5 --size 260x300 \
    --captions "neutral,smile-left,displacement" --out $O/face_smile_left.png

# 5. body: rest, a partial pose (arms only) and the full pose, flat-shaded with wireframe
Y=$D/mh_body
$P render $Y/templates/b01_rest.ply $Y/poses/b01_fight01-armsonly.ply $Y/poses/b01_fight01.ply \
    --flat --azimuth 25 --elevation 5 --size 240x360 \
    --captions "rest,fight01 arms only,fight01" --out $O/body_fight.png
# 6. the editor of `pandas serve`, screenshot by the browser test (needs npm and chromium)
if make -s BUILD="$B" test-web > "$TMP/test-web.log" 2>&1; then cp "$B/web-test/editor.png" $O/editor.png
else tail -n 20 "$TMP/test-web.log" >&2; echo "make test-web failed: editor.png not updated" >&2; fi
ls -l $O
