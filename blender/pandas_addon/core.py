"""The add-on's work without the UI: finding libpandas and pandasmesh, models, Blender meshes as
arrays in the model's frame, the caches of encoded sources and codes, and one edit as vertices.

Every failure the user can cause raises AddonError (or pandasmesh.PandasError) with a one-line
message; the operators turn them into reports.  Shapes: V (nv, 3) float64, F (nf, 3) int32,
masks (nf,) float64, codes (r,) float32 — as pandasmesh (docs/api.md).
"""
import hashlib
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.realpath(__file__))   # a symlinked checkout: its real folder
SHIPPED = ("hand", "body")
PREVIEW_KEY = "PaNDaS preview"


class AddonError(RuntimeError):
    """A problem with the scene or the settings, told to the user as it is."""


_pm = None


def library_file(prefs):
    """The libpandas the add-on loads: the preference, else the one bundled by `make
    blender-addon` (lib/), else None (pandasmesh's own search: $PANDASMESH_LIBRARY, a checkout's
    build/, the system's libpandas.so.0 after `make install`)."""
    if prefs is not None and prefs.library_path:
        return bpy_abspath(prefs.library_path)
    bundled = os.path.join(HERE, "lib", "libpandas.so.0")
    return bundled if os.path.exists(bundled) else None


def bpy_abspath(p):
    try:
        import bpy
        return os.path.abspath(bpy.path.abspath(p))
    except ImportError:
        return os.path.abspath(p)


def pandasmesh(prefs=None):
    """The pandasmesh module, loaded once (a changed library path needs a restart of Blender)."""
    global _pm
    if _pm is not None:
        return _pm
    lib = library_file(prefs)
    if lib:
        if not os.path.exists(lib):
            raise AddonError("PaNDaS library %s does not exist (add-on preferences)" % lib)
        os.environ["PANDASMESH_LIBRARY"] = lib
    try:
        if os.path.isdir(os.path.join(HERE, "pandasmesh")):        # the zip of make blender-addon
            from . import pandasmesh as m
        else:                                                       # a checkout: ../../python
            repo_python = os.path.normpath(os.path.join(HERE, "..", "..", "python"))
            if os.path.isdir(os.path.join(repo_python, "pandasmesh")) and repo_python not in sys.path:
                sys.path.append(repo_python)
            import pandasmesh as m
    except ImportError as e:
        raise AddonError("cannot load PaNDaS: %s" % e) from None
    _pm = m
    if prefs is not None and prefs.threads > 0:
        m.set_threads(prefs.threads)
    return m


# ---- models ---------------------------------------------------------------------------------

def model_dirs(prefs):
    """Folders searched for a shipped model NAME.safetensors, in order."""
    out = []
    if prefs is not None and prefs.models_dir:
        out.append(bpy_abspath(prefs.models_dir))
    if os.environ.get("PANDAS_MODELS"):
        out.append(os.environ["PANDAS_MODELS"])
    out.append(os.path.join(HERE, "models"))                               # bundled
    if prefs is not None and prefs.library_path:                          # PREFIX/lib/... ->
        prefix = os.path.dirname(os.path.dirname(bpy_abspath(prefs.library_path)))
        out.append(os.path.join(prefix, "share", "pandas", "models"))
    out.append("/usr/local/share/pandas/models")
    out.append(os.path.normpath(os.path.join(HERE, "..", "..", "models")))   # a checkout
    return out


def model_path(settings, prefs):
    """The .safetensors file of the settings' model choice."""
    if settings.model == "FILE":
        if not settings.model_file:
            raise AddonError("choose a .safetensors model file")
        p = bpy_abspath(settings.model_file)
        if not os.path.isfile(p):
            raise AddonError("model file %s does not exist" % p)
        return p
    for d in model_dirs(prefs):
        p = os.path.join(d, settings.model + ".safetensors")
        if os.path.isfile(p):
            return p
    raise AddonError("shipped model '%s' not found in %s" % (settings.model,
                                                             ", ".join(model_dirs(prefs))))


def template_path(name, prefs):
    for d in model_dirs(prefs):
        p = os.path.join(d, name + "_template.ply")
        if os.path.isfile(p):
            return p
    raise AddonError("template %s_template.ply not found in %s" % (name, ", ".join(model_dirs(prefs))))


# ---- axes -----------------------------------------------------------------------------------
# AXES "LOCAL": the mesh's local coordinates are the model's frame (PLY import of Blender 3.4,
# OBJ import with Blender's default axes: both keep the file's coordinates in the mesh and put the
# Y-up -> Z-up turn into the object's rotation).  "Z_UP": the local coordinates are Blender's
# Z-up, -Y forward (the file's Y-up turned by +90 degrees about X, e.g. after Apply > Rotation):
# model = (x, z, -y), and back blender = (x, -z, y).  Both are exact in floating point.
Z_UP_TO_MODEL = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def to_model(V, axes):
    return V @ Z_UP_TO_MODEL.T if axes == "Z_UP" else V


def to_blender(V, axes):
    return V @ Z_UP_TO_MODEL if axes == "Z_UP" else V


# ---- meshes ---------------------------------------------------------------------------------

def mesh_faces(me):
    """(nf, 3) int32: the polygons when all are triangles (their order and winding), else the
    loop triangles of Blender's triangulation."""
    n = len(me.polygons)
    if n == 0:
        raise AddonError("mesh %s has no faces" % me.name)
    totals = np.empty(n, np.int32)
    me.polygons.foreach_get("loop_total", totals)
    if np.all(totals == 3):
        starts = np.empty(n, np.int32)
        me.polygons.foreach_get("loop_start", starts)
        loops = np.empty(len(me.loops), np.int32)
        me.loops.foreach_get("vertex_index", loops)
        return loops[starts[:, None] + np.arange(3)].astype(np.int32)
    me.calc_loop_triangles()
    F = np.empty(len(me.loop_triangles) * 3, np.int32)
    me.loop_triangles.foreach_get("vertices", F)
    return F.reshape(-1, 3)


def mesh_vertices(obj, key=""):
    """(nv, 3) float64 local coordinates: shape key `key`, else the basis (the reference key when
    the mesh has shape keys, so that a preview or a result key never feeds back)."""
    me = obj.data
    V = np.empty(len(me.vertices) * 3, np.float32)
    keys = me.shape_keys
    if key:
        if keys is None or key not in keys.key_blocks:
            raise AddonError("object %s has no shape key '%s'" % (obj.name, key))
        keys.key_blocks[key].data.foreach_get("co", V)
    elif keys is not None:
        keys.reference_key.data.foreach_get("co", V)
    else:
        me.vertices.foreach_get("co", V)
    return V.reshape(-1, 3).astype(np.float64)


def digest(*arrays):
    h = hashlib.sha1()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def pose_label(pose, source):
    if pose.object is None:
        return "?"
    if pose.shape_key:
        return pose.shape_key if pose.object == source else "%s:%s" % (pose.object.name,
                                                                        pose.shape_key)
    return pose.object.name


# ---- caches ---------------------------------------------------------------------------------

class Cache:
    """Models by path; encoded sources by (model, object, coordinates); codes by (source, pose
    object, shape key, coordinates); masks by (source, group, weights, rule, soft)."""

    def __init__(self):
        self.clear()

    def clear(self):
        self.models, self.sources, self.codes, self.masks = {}, {}, {}, {}

    def model(self, pm, path, prefs):
        if path not in self.models:
            cache = prefs.cache_dir if prefs is not None and prefs.cache_dir else None
            self.models[path] = pm.Model(path, cache=bpy_abspath(cache) if cache else None)
        return self.models[path]

    def source(self, pm, model_file, model, obj, axes):
        V = to_model(mesh_vertices(obj), axes)
        F = mesh_faces(obj.data)
        k = (model_file, obj.name, axes, digest(V, F))
        if k not in self.sources:
            if len(self.sources) > 8:
                self.sources.clear()
                self.codes.clear()
                self.masks.clear()
            self.sources[k] = model.source(pm.Mesh(V, F))
        return k, self.sources[k]

    def pose_mesh(self, pm, pose, axes, what):
        if pose.object is None:
            raise AddonError("choose the %s" % what)
        if pose.object.type != "MESH":
            raise AddonError("%s %s is not a mesh" % (what, pose.object.name))
        V = to_model(mesh_vertices(pose.object, pose.shape_key), axes)
        F = mesh_faces(pose.object.data)
        return V, F

    def code(self, pm, skey, src, pose, axes, what):
        V, F = self.pose_mesh(pm, pose, axes, what)
        k = (skey, pose.object.name, pose.shape_key, digest(V, F))
        if k not in self.codes:
            try:
                self.codes[k] = src.code(pm.Mesh(V, F))
            except pm.PandasError as e:
                raise AddonError("%s %s: %s" % (what, pose_label(pose, None), e)) from None
        return self.codes[k]

    def mask(self, pm, skey, src, obj, group, weights, rule, soft):
        """The face mask (nf) of vertex group `group` of obj (its weights per vertex, 0 where a
        vertex is not in it); None for no group (every face).  weights "SOFT": a face's weight is
        the mean of its three vertices' weights (a per-face weight file); "RULE": the library's
        vertex -> face rule (a per-vertex file read with vertex = 1: a vertex with weight >= 0.5
        is in, a face by `rule`).  Both through pandas_mask_read (checks, --soft)."""
        if not group:
            return None
        vg = obj.vertex_groups.get(group)
        if vg is None:
            raise AddonError("object %s has no vertex group '%s'" % (obj.name, group))
        w = np.zeros(len(obj.data.vertices))
        gi = vg.index
        for v in obj.data.vertices:
            for g in v.groups:
                if g.group == gi:
                    w[v.index] = g.weight
        k = (skey, group, weights, rule, soft, digest(w))
        if k not in self.masks:
            fd, tmp = tempfile.mkstemp(suffix=".npy", prefix="pandas-mask-")
            os.close(fd)
            try:
                if weights == "SOFT":
                    np.save(tmp, w[src.mesh.faces].mean(axis=1))
                    self.masks[k] = src.mask_read(tmp, soft=soft)
                else:
                    np.save(tmp, w)
                    self.masks[k] = src.mask_read(tmp, vertex=True, rule=RULES[rule], soft=soft)
            except pm.PandasError as e:
                msg = str(e).replace(tmp, "vertex group '%s'" % group)
                raise AddonError(msg) from None
            finally:
                os.unlink(tmp)
        return self.masks[k]


CACHE = Cache()
RULES = {"MAJORITY": 2, "ANY": 0, "ALL": 1}


# ---- one edit -------------------------------------------------------------------------------

def compute(settings, obj, prefs):
    """The edit the settings describe on source object obj: (V blender-local (nv, 3) float64,
    the shape key name).  Raises AddonError / PandasError; changes nothing in the scene."""
    pm = pandasmesh(prefs)
    if obj is None or obj.type != "MESH":
        raise AddonError("the active object (the source) must be a mesh")
    path = model_path(settings, prefs)
    model = CACHE.model(pm, path, prefs)
    axes = settings.axes
    try:
        skey, src = CACHE.source(pm, path, model, obj, axes)
    except pm.PandasError as e:
        raise AddonError("source %s: %s" % (obj.name, e)) from None
    mode = pm.PLAIN if settings.decode == "PLAIN" else pm.RESIDUAL
    frame = pm.FRAME_WORLD if settings.frame == "WORLD" else pm.FRAME_PARENT
    mask = lambda g: CACHE.mask(pm, skey, src, obj, g, settings.weights, settings.rule,
                                settings.soft)
    code = lambda pose, what: CACHE.code(pm, skey, src, pose, axes, what)
    op, a = settings.operation, settings.alpha
    if op == "DEFORM":
        z = code(settings.target, "target")
        V = src.partial(z, alpha=a, mask=None, mode=mode)
        name = "deform %s a%.2f" % (pose_label(settings.target, obj), a)
    elif op == "PARTIAL":
        z = code(settings.target, "target")
        m = mask(settings.group)
        V = src.partial(z, alpha=a, mask=m, mode=mode, frame=frame)
        name = "partial %s %s a%.2f" % (pose_label(settings.target, obj), settings.group or "all", a)
    elif op == "MIX":
        if len(settings.layers) == 0:
            raise AddonError("add at least one layer (a pose and a vertex group) to mix")
        codes = [code(L.pose, "layer %d pose" % (i + 1)) for i, L in enumerate(settings.layers)]
        masks = [mask(L.group) for L in settings.layers]
        V = src.mix(codes, masks, mode=mode, frame=frame)
        name = "mix " + "+".join("%s@%s" % (pose_label(L.pose, obj), L.group or "all")
                                 for L in settings.layers)
    elif op == "TRANSFER":
        V = transfer(pm, settings, obj, model, path, src, mask(settings.group), mode, frame)
        name = "transfer %s %s a%.2f" % (pose_label(settings.target, obj), settings.group or "all", a)
    elif op == "STATS":
        V, name = stats(pm, settings, obj, src, skey, mask(settings.group), mode, frame)
    else:
        raise AddonError("unknown operation %s" % op)
    return to_blender(V, axes), "PaNDaS " + name


def transfer(pm, settings, obj, model, path, src, m, mode, frame):
    B = settings.identity
    if B is None or B.type != "MESH":
        raise AddonError("choose the other identity's neutral mesh (identity B)")
    try:
        _, srcB = CACHE.source(pm, path, model, B, settings.axes)
    except pm.PandasError as e:
        raise AddonError("identity %s: %s" % (B.name, e)) from None
    V, F = CACHE.pose_mesh(pm, settings.target, settings.axes, "pose of identity B")
    try:
        return src.transfer(srcB, pm.Mesh(V, F), alpha=settings.alpha, mask=m, mode=mode,
                            frame=frame)
    except pm.PandasError as e:
        raise AddonError("pose %s: %s" % (pose_label(settings.target, obj), e)) from None


def stats(pm, settings, obj, src, skey, m, mode, frame):
    coll = settings.poses
    if coll is None:
        raise AddonError("choose a collection of poses for the statistics")
    objs = sorted((o for o in coll.all_objects if o.type == "MESH" and o != obj),
                  key=lambda o: o.name)
    if len(objs) < 2:
        raise AddonError("collection %s holds %d mesh poses; statistics need at least 2"
                         % (coll.name, len(objs)))
    codes = []
    for o in objs:
        pose = _Pose(o)
        codes.append(CACHE.code(pm, skey, src, pose, settings.axes, "pose"))
    st = pm.Stats(np.stack(codes))
    k = settings.stats_mode
    if k > st.modes:
        raise AddonError("mode %d asked, but %d poses give %d modes" % (k, len(objs), st.modes))
    z = st.sample(k - 1, settings.stats_c) if k > 0 else st.sample(-1, 0.0)
    V = src.partial(z, alpha=1.0, mask=m, mode=mode, frame=frame)
    what = "mean" if k == 0 else "mode%d c%+.2f" % (k, settings.stats_c)
    return V, "stats %s %s %s" % (coll.name, what, settings.group or "all")


class _Pose:
    def __init__(self, o):
        self.object, self.shape_key = o, ""


# ---- writing into the scene -----------------------------------------------------------------

def ensure_basis(obj):
    if obj.data.shape_keys is None:
        obj.shape_key_add(name="Basis", from_mix=False)


def write_key(obj, name, V, value=1.0):
    """A new shape key `name` on obj with coordinates V (blender-local); returns it."""
    ensure_basis(obj)
    kb = obj.shape_key_add(name=name, from_mix=False)
    kb.data.foreach_set("co", np.ascontiguousarray(V, dtype=np.float32).ravel())
    kb.value = value
    obj.data.update()
    return kb


def set_preview(obj, V):
    ensure_basis(obj)
    kb = obj.data.shape_keys.key_blocks.get(PREVIEW_KEY)
    if kb is None:
        kb = obj.shape_key_add(name=PREVIEW_KEY, from_mix=False)
    kb.data.foreach_set("co", np.ascontiguousarray(V, dtype=np.float32).ravel())
    kb.value = 1.0
    obj.data.update()


def remove_preview(obj):
    keys = obj.data.shape_keys if obj is not None and obj.type == "MESH" else None
    if keys is not None and PREVIEW_KEY in keys.key_blocks:
        obj.shape_key_remove(keys.key_blocks[PREVIEW_KEY])
        obj.data.update()
