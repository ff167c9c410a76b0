"""Headless test of the Blender add-on (make test-blender): installs build/pandas_addon.zip,
builds a scene from the shipped hand template and held-out poses of mh_hand_xl, paints vertex
groups from a mask file, runs every operation and compares the written shape keys with
`pandas partial|deform|mix|transfer|stats` on the same inputs (1e-6 after the axis conversion);
then alpha = 0, the live preview, a mesh the model cannot read (a report, nothing changed), a
missing model, and undo.

    blender -b --factory-startup --python-exit-code 1 --python tests/blender/test_addon.py

PN_BUILD: the build folder (default build); the data: ../shared/data/mh_hand_xl beside the
repository (PN_HAND_DATA overrides); skipped, saying so, when it is absent."""
import os
import shutil
import subprocess
import sys
import tempfile

import bpy
import numpy as np

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
BUILD = os.path.join(ROOT, os.environ.get("PN_BUILD", "build"))
DATA = os.environ.get("PN_HAND_DATA") or os.path.join(ROOT, "..", "shared", "data", "mh_hand_xl")
MODEL = os.path.join(ROOT, "models", "hand.safetensors")
TEMPLATE = os.path.join(ROOT, "models", "hand_template.ply")
TOL = 1e-6
failures = []


def check(cond, what):
    print(("ok    " if cond else "FAIL  ") + what)
    if not cond:
        failures.append(what)


def finish():
    shutil.rmtree(TMP, ignore_errors=True)
    print("blender add-on: %d failed" % len(failures))
    sys.exit(1 if failures else 0)


if not os.path.isdir(DATA):
    print("SKIP: %s is absent (the mh_hand_xl data set; PN_HAND_DATA)" % DATA)
    sys.exit(0)

TMP = tempfile.mkdtemp(prefix="pandas-blender-")
CACHE = os.path.join(TMP, "ops")

# ---- install and enable the add-on from the zip ----------------------------------------------
bpy.ops.preferences.addon_install(filepath=os.path.join(BUILD, "pandas_addon.zip"), overwrite=True)
bpy.ops.preferences.addon_enable(module="pandas_addon")
import pandas_addon  # noqa: E402
from pandas_addon import core  # noqa: E402

prefs = bpy.context.preferences.addons["pandas_addon"].preferences
prefs.cache_dir = CACHE
prefs.threads = 2
check(os.path.dirname(core.__file__).startswith(os.environ.get("BLENDER_USER_SCRIPTS", "")),
      "the add-on is the installed copy: %s" % core.__file__)
pm = core.pandasmesh(prefs)
check(core.library_file(prefs).endswith("lib/libpandas.so.0"), "the bundled library is loaded")

# ---- the scene ---------------------------------------------------------------------------------
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
scene, ctx = bpy.context.scene, bpy.context
S = scene.pandas


def add_object(name, V, F):
    me = bpy.data.meshes.new(name)
    me.from_pydata(np.asarray(V).tolist(), [], np.asarray(F).tolist())
    me.update()
    o = bpy.data.objects.new(name, me)
    scene.collection.objects.link(o)
    return o


def add_ply(path, name=None, axes="LOCAL"):
    m = pm.Mesh.read(path)
    return add_object(name or os.path.splitext(os.path.basename(path))[0],
                      core.to_blender(m.vertices, axes), m.faces)


def activate(o):
    ctx.view_layer.objects.active = o


def pose(name):
    return os.path.join(DATA, "poses", name + ".ply")


bpy.ops.pandas.load_template(name="hand")
X = ctx.active_object
check(X is not None and X.name == "hand_template" and len(X.data.vertices) == 800,
      "Add Template: the hand template is the active object")
fist, point = add_ply(pose("h27_fist")), add_ply(pose("h27_point"))
XB = add_ply(os.path.join(DATA, "templates", "h27_rest.ply"))
stats_coll = bpy.data.collections.new("h01_poses")
scene.collection.children.link(stats_coll)
stats_poses = ["h01_fist", "h01_flat", "h01_claw", "h01_hook"]
for n in stats_poses:
    o = add_ply(pose(n))
    scene.collection.objects.unlink(o)
    stats_coll.objects.link(o)
activate(X)

# vertex groups: the index finger from the face-index list (the add-on's operator), the thumb,
# and a soft group (the index mask softened by the library, vertex = max of its faces)
r = bpy.ops.pandas.group_from_mask(filepath=os.path.join(DATA, "masks", "index.npy"), group="index")
check(r == {"FINISHED"} and "index" in X.vertex_groups, "Vertex Group from Mask File: index")
bpy.ops.pandas.group_from_mask(filepath=os.path.join(DATA, "masks", "thumb.npy"), group="thumb")
F0 = core.mesh_faces(X.data)
mX = pm.Mesh(core.mesh_vertices(X), F0)
soft = mX.mask_soften(mX.mask_read(os.path.join(DATA, "masks", "index.npy")), 0.01)
w = np.zeros(800)
for j in range(3):
    np.maximum.at(w, F0[:, j], soft)
vg = X.vertex_groups.new(name="index_soft")
for i in np.flatnonzero(w > 0):
    vg.add([int(i)], float(w[i]), "REPLACE")


def group_weights(obj, name):
    gi, out = obj.vertex_groups[name].index, np.zeros(len(obj.data.vertices))
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group == gi:
                out[v.index] = g.weight
    return out


def weights_file(name):
    """The group's weights per vertex (for --vertex-mask: the add-on's Weights = Rule)."""
    p = os.path.join(TMP, name + ".npy")
    np.save(p, group_weights(X, name))
    return p


def face_weights_file(name):
    """The group as face weights, the mean of each face's vertex weights (Weights = Soft)."""
    p = os.path.join(TMP, name + "_faces.npy")
    np.save(p, group_weights(X, name)[F0].mean(axis=1))
    return p


wi = group_weights(X, "index")
check(set(np.unique(wi)) == {0.0, 1.0} and 50 < wi.sum() < 400, "index group: %d vertices" % wi.sum())
ws = group_weights(X, "index_soft")
check(np.any((ws > 0.05) & (ws < 0.95)), "index_soft group has soft weights")


# ---- the comparisons with the CLI --------------------------------------------------------------
def cli(cmd, *args):
    """Runs `pandas cmd`; returns its --out: a folder for --steps N and stats, else a .ply."""
    folder = cmd == "stats" or "--steps" in args
    out = os.path.join(TMP, "%s_%d%s" % (cmd, len(os.listdir(TMP)), "" if folder else ".ply"))
    argv = [os.path.join(BUILD, "pandas"), cmd, "--model", MODEL, "--source", TEMPLATE,
            "--cache", CACHE, "--quiet", "--no-colors"] + list(args) + ["--out", out]
    if cmd == "stats":
        argv.remove("--no-colors")
    p = subprocess.run(argv, capture_output=True, text=True)
    if p.returncode != 0:
        raise SystemExit("pandas %s failed: %s" % (cmd, p.stderr.strip()))
    return out


def cli_vertices(path):
    return pm.Mesh.read(path).vertices


def key_vertices(obj, kb=None, axes="LOCAL"):
    kb = kb or obj.active_shape_key
    V = np.empty(len(kb.data) * 3, np.float32)
    kb.data.foreach_get("co", V)
    return core.to_model(V.reshape(-1, 3).astype(np.float64), axes)


def write_key(obj=None):
    """Runs the operator as a user would (with an undo step); returns the new key."""
    obj = obj or X
    n = len(obj.data.shape_keys.key_blocks) if obj.data.shape_keys else 0
    r = bpy.ops.pandas.write_shape_key("EXEC_DEFAULT", True)
    keys = obj.data.shape_keys.key_blocks
    check(r == {"FINISHED"} and len(keys) == n + (2 if n == 0 else 1), "Write Shape Key added a key")
    return obj.active_shape_key


def settings(op, **kw):
    S.operation = op
    S.alpha, S.decode, S.frame, S.axes, S.group = 1.0, "RESIDUAL", "PARENT", "LOCAL", ""
    S.weights, S.rule, S.soft = "SOFT", "MAJORITY", 0.0
    S.target.object, S.target.shape_key = None, ""
    for k, v in kw.items():
        setattr(S, k, v)


def compare(what, kb, ref, axes="LOCAL", obj=None):
    d = np.abs(key_vertices(obj or X, kb, axes) - cli_vertices(ref)).max()
    check(d <= TOL, "%s: shape key '%s' = CLI within %.1e (max |diff| %.2e)" % (what, kb.name, TOL, d))
    moved = np.abs(key_vertices(obj or X, kb, axes) - core.mesh_vertices(X)).max()
    check(moved > 1e-3, "%s: the edit moves the mesh (max %.3g)" % (what, moved))


S.model = "hand"
settings("PARTIAL", group="index_soft", alpha=0.5)
S.target.object = fist
kb = write_key()
check(kb.name.startswith("PaNDaS partial h27_fist index_soft a0.50"), "key name: %s" % kb.name)
ref = cli("partial", "--target", pose("h27_fist"), "--mask", face_weights_file("index_soft"),
          "--steps", "5")
compare("partial, soft weights, alpha 0.5", kb, os.path.join(ref, "partial_002.ply"))
partial_half = key_vertices(X, kb)

settings("PARTIAL", group="index", weights="RULE", rule="ANY", soft=0.01, alpha=0.75)
S.target.object = fist
ref = cli("partial", "--target", pose("h27_fist"), "--mask", weights_file("index"),
          "--vertex-mask", "--rule", "any", "--soft", "0.01", "--steps", "5")
compare("partial, rule any, soften 0.01, alpha 0.75", write_key(), os.path.join(ref, "partial_003.ply"))

settings("PARTIAL", group="index", frame="WORLD", decode="PLAIN", weights="RULE")
S.target.object = fist
kb = write_key()
compare("partial world plain", kb, cli("partial", "--target", pose("h27_fist"), "--mask",
        weights_file("index"), "--vertex-mask", "--frame", "world", "--plain"))

settings("DEFORM", decode="PLAIN")
S.target.object = fist
n_codes, n_sources = len(core.CACHE.codes), len(core.CACHE.sources)
compare("deform", write_key(), cli("deform", "--target", pose("h27_fist")))
check((len(core.CACHE.codes), len(core.CACHE.sources)) == (n_codes, n_sources) == (1, 1),
      "the source and the target were encoded once (cached: %d code, %d source)" % (n_codes, n_sources))

settings("MIX", weights="RULE")
S.layers.clear()
for p, g in ((fist, "index_soft"), (point, "thumb")):
    bpy.ops.pandas.layer_add()
    S.layers[-1].pose.object, S.layers[-1].group = p, g
kb = write_key()
compare("mix", kb, cli("mix", "--pose", pose("h27_fist"), "--mask", weights_file("index_soft"),
                       "--pose", pose("h27_point"), "--mask", weights_file("thumb"),
                       "--vertex-mask"))

settings("TRANSFER", group="index", identity=XB, weights="RULE")
S.target.object = fist
compare("transfer", write_key(), cli("transfer", "--pose-source",
        os.path.join(DATA, "templates", "h27_rest.ply"), "--target", pose("h27_fist"), "--mask",
        weights_file("index"), "--vertex-mask"))

ref = cli("stats", *[pose(n) for n in stats_poses], "--mask", weights_file("index"),
          "--vertex-mask", "--modes", "1", "--samples", "5", "--sigmas", "2")
settings("STATS", group="index", poses=stats_coll, stats_mode=0, weights="RULE")
compare("stats mean", write_key(), os.path.join(ref, "mean.ply"))
settings("STATS", group="index", poses=stats_coll, stats_mode=1, stats_c=1.0, weights="RULE")
compare("stats mode 1, c = +1", write_key(), os.path.join(ref, "mode_1_03.ply"))

# a shape key of the source as the target pose: the fist copied into a key of X
bpy.ops.object.shape_key_add(from_mix=False)
X.active_shape_key.name = "fist_key"
V = np.empty(800 * 3, np.float32)
fist.data.vertices.foreach_get("co", V)
X.active_shape_key.data.foreach_set("co", V)
settings("PARTIAL", group="index_soft", alpha=0.5)
S.target.object, S.target.shape_key = X, "fist_key"
kb = write_key()
check(kb.name.startswith("PaNDaS partial fist_key"), "shape key target named %s" % kb.name)
d = np.abs(key_vertices(X, kb) - partial_half).max()
check(d <= TOL, "a shape key as the target = the same pose as an object (max %.2e)" % d)

# ---- axes: the same edit on a Z-up copy of the scene ------------------------------------------
XZ = add_ply(TEMPLATE, "hand_zup", axes="Z_UP")
fistZ = add_ply(pose("h27_fist"), "fist_zup", axes="Z_UP")
vgz = XZ.vertex_groups.new(name="index_soft")
for i in np.flatnonzero(ws > 0):
    vgz.add([int(i)], float(ws[i]), "REPLACE")
activate(XZ)
settings("PARTIAL", group="index_soft", alpha=0.5, axes="Z_UP")
S.target.object = fistZ
kb = write_key(XZ)
d = np.abs(key_vertices(XZ, kb, "Z_UP") - partial_half).max()
check(d <= TOL, "Z-up axes: the key turned back to the model's frame = the LOCAL edit (%.2e)" % d)
check(np.abs(key_vertices(XZ, kb)[:, 1] + partial_half[:, 2]).max() <= TOL,
      "Z-up axes: Blender y = -model z")
activate(X)

# ---- alpha = 0, live preview ---------------------------------------------------------------------
settings("PARTIAL", group="index", alpha=0.0)
S.target.object = fist
kb = write_key()
d = np.abs(key_vertices(X, kb) - core.mesh_vertices(X)).max()
check(d == 0.0, "alpha 0 (residual): the key equals the source (max |diff| %g)" % d)

settings("PARTIAL", group="index_soft", alpha=0.0)
S.target.object = fist
S.live = True
prev = X.data.shape_keys.key_blocks.get(core.PREVIEW_KEY)
check(prev is not None and np.abs(key_vertices(X, prev) - core.mesh_vertices(X)).max() == 0,
      "live preview at alpha 0: the preview key is the source")
S.alpha = 0.5
d = np.abs(key_vertices(X, prev) - partial_half).max()
check(d <= TOL and S.error == "", "live preview follows the alpha slider (0.5: max |diff| %.2e)" % d)
S.live = False
check(core.PREVIEW_KEY not in X.data.shape_keys.key_blocks, "live preview off removes its key")


# ---- errors: a report with the library's message, nothing changed ------------------------------
def state(obj):
    keys = obj.data.shape_keys
    return (len(keys.key_blocks) if keys else 0, core.mesh_vertices(obj).tobytes())


def expect_error(what, needle):
    before = state(X)
    try:
        bpy.ops.pandas.write_shape_key("EXEC_DEFAULT", True)
        msg = None
    except RuntimeError as e:
        msg = str(e)
    print("      report: %r" % msg)
    check(msg is not None and needle in msg and "Traceback" not in msg and "PaNDaS:" in msg,
          "%s: reported ('%s' in the message)" % (what, needle))
    check(state(X) == before, "%s: the mesh and its shape keys are unchanged" % what)


tet = add_object("tetrahedron", [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]],
                 [[0, 1, 2], [0, 1, 3], [1, 2, 3], [0, 2, 3]])
settings("PARTIAL", group="index")
S.target.object = tet
expect_error("a target the model cannot read (4 vertices)", "4 vertices")
settings("PARTIAL", group="index")
S.target.object, S.model, S.model_file = fist, "FILE", os.path.join(TMP, "missing.safetensors")
expect_error("a missing model file", "missing.safetensors")
S.model = "hand"
empty = X.vertex_groups.new(name="empty")
settings("PARTIAL", group="empty")
S.target.object = fist
expect_error("an empty vertex group", "no face")

# ---- the body model on meshes imported with Blender's default axes ------------------------------
BODY = os.path.join(ROOT, "..", "shared", "data", "mh_body_xl")
if os.path.isdir(BODY):
    bsrc = os.path.join(ROOT, "models", "body_template.ply")
    bpose = os.path.join(BODY, "poses", "b15_fight01.ply")
    obj_file = os.path.join(TMP, "body_template.obj")
    pm.Mesh.read(bsrc).write(obj_file)
    bpy.ops.wm.obj_import(filepath=obj_file)                 # forward -Z, up Y (the defaults)
    B = ctx.selected_objects[0]
    bpy.ops.import_mesh.ply(filepath=bpose)
    BP = ctx.active_object
    check(abs(B.rotation_euler.x - np.pi / 2) < 1e-6, "OBJ import: the Y-up turn is the object's "
          "rotation (%.4f rad about X)" % B.rotation_euler.x)
    activate(B)
    settings("DEFORM", decode="PLAIN", model="body")
    S.target.object = BP
    kb = write_key(B)
    out = os.path.join(TMP, "body_deform.ply")
    subprocess.run([os.path.join(BUILD, "pandas"), "deform", "--model",
                    os.path.join(ROOT, "models", "body.safetensors"), "--source", bsrc, "--target",
                    bpose, "--cache", CACHE, "--quiet", "--no-colors", "--out", out], check=True)
    d = np.abs(key_vertices(B, kb) - cli_vertices(out)).max()
    check(d <= TOL, "body (OBJ source, PLY target, default axes): key = CLI (max |diff| %.2e)" % d)
    S.model = "hand"
    activate(X)
else:
    print("skip  the body model check: %s is absent" % BODY)

# ---- the panel and the preferences draw every operation (headless Blender draws no UI: a layout
# stand-in that checks each property and operator the panel names) ----------------------------
class Layout:
    def __init__(self):
        self.names = []

    def __getattr__(self, name):          # row, column, box, label...: a layout again
        return lambda *a, **k: self

    def prop(self, data, name, **k):
        check_prop(data, name)
        self.names.append(name)

    def prop_search(self, data, name, search_data, search_name, **k):
        check_prop(data, name)
        check_prop(search_data, search_name)
        self.names.append(name)

    def operator(self, idname, **k):
        mod, op = idname.split(".")
        try:
            getattr(getattr(bpy.ops, mod), op).get_rna_type()
        except (AttributeError, KeyError):
            draw_errors.append(idname)
        return Props()


class Props:
    def __setattr__(self, k, v):
        pass


def check_prop(data, name):
    if name not in data.bl_rna.properties:
        draw_errors.append("%s.%s" % (type(data).__name__, name))


draw_errors = []
panel = pandas_addon.ui.VIEW3D_PT_pandas
for op in ("PARTIAL", "DEFORM", "MIX", "TRANSFER", "STATS"):
    for weights in ("SOFT", "RULE"):
        S.operation, S.weights, S.stats_mode = op, weights, 1
        L = Layout()
        panel.draw(type("P", (), {"layout": L})(), ctx)
        if op != "DEFORM" and ("group" not in L.names or "soft" not in L.names):
            draw_errors.append("%s: no mask settings" % op)


class PrefsProxy:                          # the preferences with a stand-in layout
    layout = Layout()

    def __getattr__(self, name):
        return getattr(prefs, name)


type(prefs).draw(PrefsProxy(), ctx)
if PrefsProxy.layout.names != ["library_path", "models_dir", "cache_dir", "threads"]:
    draw_errors.append("preferences draw %s" % PrefsProxy.layout.names)
check(not draw_errors, "the panel draws every operation with existing properties and operators %s"
      % draw_errors)

# ---- undo ----------------------------------------------------------------------------------------
bpy.ops.ed.undo_push(message="before the last edit")
names_before = [k.name for k in X.data.shape_keys.key_blocks]
basis_before = key_vertices(X, X.data.shape_keys.reference_key)
n_before = len(names_before)
settings("DEFORM")
S.target.object = fist
write_key()
bpy.ops.ed.undo()
X = bpy.data.objects["hand_template"]
check(len(X.data.shape_keys.key_blocks) == n_before, "undo removes the written shape key (%d keys)"
      % len(X.data.shape_keys.key_blocks))
check([k.name for k in X.data.shape_keys.key_blocks] == names_before and
      np.array_equal(key_vertices(X, X.data.shape_keys.reference_key), basis_before),
      "undo restores the shape keys and the mesh")

finish()
