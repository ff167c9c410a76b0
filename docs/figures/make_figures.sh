#!/bin/sh
# docs/figures/make_figures.sh — regenerates the README/docs figures with `pandas render`.
#
#   sh docs/figures/make_figures.sh [BUILD_DIR]      (default build; run from the repository root)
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
