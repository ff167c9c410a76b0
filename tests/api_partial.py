"""tests/api_partial.py DIR — the Python package (python/pandasmesh) on the fixture of
tests/test_api.c: a partial edit (soft mask) at alpha 0.5 and 1 -> DIR/py_1.ply, DIR/py_2.ply,
a reconstruction of another connectivity -> DIR/py_rec.ply (compared with the CLI by the C test),
plus checks that need no CLI (a numpy-built mask equals the file's, errors raise).  Prints
"python: ok" when every check passed."""
import os
import sys

import numpy as np

import pandasmesh as pm

d = sys.argv[1]
model = pm.Model(os.path.join(d, "m.safetensors"), cache=os.path.join(d, "cache"))
X = pm.Mesh.read(os.path.join(d, "x.ply"))
src = model.source(X)
z = src.code(pm.Mesh.read(os.path.join(d, "y.ply")))
assert z.dtype == np.float32 and z.shape == (model.latent,), z
m = src.mask_read(os.path.join(d, "top.npy"), soft=0.3)
for k, alpha in ((1, 0.5), (2, 1.0)):
    V = src.partial(z, alpha=alpha, mask=m)
    assert V.shape == (X.nv, 3) and V.dtype == np.float64
    src.write(V, os.path.join(d, "py_%d.ply" % k), mask=m)
# the frame of the masked part: the world frame (the paper's) through the helper and through a
# field set by hand agree bit for bit; the parent frame (default) is the other decode
W = src.partial(z, alpha=1.0, mask=m, frame=pm.FRAME_WORLD)
F = pm.Field(src).partial(z, 1.0, m).set_frame(pm.FRAME_WORLD)
assert np.array_equal(src.decode(F), W), "world frame: helper and field differ"
assert np.array_equal(src.decode(F.set_frame(pm.FRAME_PARENT)), V), "parent frame is the default"
try:
    F.set_frame(7)
    raise AssertionError("frame 7 accepted")
except ValueError:
    pass
# the mask built in numpy from the file's per-face flags equals the file read with the rules
flags = np.load(os.path.join(d, "top.npy"))
hard = src.mesh.mask_faces(np.nonzero(flags)[0])
assert np.array_equal(hard, src.mask_read(os.path.join(d, "top.npy"))), "mask_faces"
assert np.allclose(src.mesh.mask_soften(hard, 0.3), m, rtol=0, atol=1e-15), "soften"
# residual decoding of a zero field is X exactly; another connectivity reconstructs plainly
assert np.array_equal(src.partial(z, alpha=0.0, mask=m), X.vertices), "alpha 0 is not X"
rec = src.deform(src.code(pm.Mesh.read(os.path.join(d, "y1.ply"))))
src.write(rec, os.path.join(d, "py_rec.ply"))
# stats of codes: the mean of one code is that code
st = pm.Stats(np.stack([z, z]))
assert st.modes == 1 and np.allclose(st.sample(-1), z, atol=1e-7), "stats"
# errors raise with the library's message
try:
    src.partial(z, 1.0, mask=np.ones(X.nf + 1))
    raise AssertionError("a wrong-size mask was accepted")
except ValueError:
    pass
try:
    pm.Model(os.path.join(d, "nope.safetensors"))
    raise AssertionError("a missing model was accepted")
except pm.PandasError as e:
    assert "nope.safetensors" in str(e), e
print("python: ok", pm.version())
