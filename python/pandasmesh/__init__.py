"""pandasmesh — Python bindings of libpandas (PaNDaS in C): learned partial non-rigid deformations
of triangle meshes.  ctypes over the shared library, numpy arrays in and out, no compiled code.

The import name is ``pandasmesh`` (not ``pandas``, which every Python user knows as the data-frame
package: the two must be importable side by side).

    import pandasmesh as pm
    model = pm.Model("hand.safetensors")
    src = model.source(pm.Mesh.read("templates/s01_rest.ply"))      # encoded once
    z = src.code(pm.Mesh.read("poses/s01_fist.ply"))                # float32 (r,)
    m = src.mask_read("masks/s01_index.npy", soft=0.01)             # float64 (nf,)
    V = src.partial(z, alpha=0.5, mask=m)                           # float64 (nv, 3)
    src.write(V, "out.ply", mask=m)

Install: ``pip install --no-build-isolation ./python`` from a checkout (builds libpandas with
``make`` and puts it in the package; docs/python.md).  The library is found through
$PANDASMESH_LIBRARY, else the package folder, else the checkout's build/libpandas.so, else the
install prefixes (sys.prefix/lib, /usr/local/lib), else the dynamic loader (ldconfig,
LD_LIBRARY_PATH): see ``library_path()`` and ``_lib.candidates()``.

Units: geometry (vertices, radii, widths) is in the mesh's own units, which must be the model's
(the shipped models: metres, in their data set's frame; models/README.md); codes are unitless.
Every failure raises PandasError with the library's one-line message (file, element, problem).
Shapes and ownership follow include/pandas.h (docs/api.md); arrays returned are new numpy arrays.
"""
import ctypes as _c
import os as _os

import numpy as _np

from . import _lib

__version__ = "0.1.0"

__all__ = ["PandasError", "Mesh", "Model", "Source", "Field", "Stats", "RESIDUAL", "PLAIN",
           "FRAME_PARENT", "FRAME_WORLD",
           "RULE_ANY", "RULE_ALL", "RULE_MAJORITY", "train", "version", "build_info", "set_threads",
           "library_path"]

RESIDUAL, PLAIN = 0, 1
# masked parts turned with their surroundings (default), or the paper's per-face Jacobians
# (include/pandas.h pandas_field_set_frame; docs/model.md "The parent frame")
FRAME_PARENT, FRAME_WORLD = 0, 1
RULE_ANY, RULE_ALL, RULE_MAJORITY = 0, 1, 2
_SPLITS = {"test": 0, "train": 1, "val": 2, "all": 3}

PandasError = _lib.PandasError
_L = _lib.load()
_check = _lib.check


def version():
    """The loaded library's version string, e.g. "0.1.0" (pandas_version)."""
    return _L.pandas_version().decode()


def build_info():
    """How the loaded library was built, one line (pandas_build_info): version, revision, compile
    flags (no -march: the portable build) and the SIMD variant its vectorised loops run here."""
    return _L.pandas_build_info().decode()


def set_threads(n):
    """Sets the OpenMP and OpenBLAS thread counts of the whole process to n (int; n <= 0:
    unchanged).  Call it once, before the work."""
    _L.pandas_set_threads(int(n))


def library_path():
    """The libpandas file this package loaded (str; docs/python.md "Where the library comes
    from" gives the search order)."""
    return _lib.path()


def _f64(a, shape=None):
    a = _np.ascontiguousarray(a, dtype=_np.float64)
    if shape is not None and a.shape != shape:
        raise ValueError("expected shape %s, got %s" % (shape, a.shape))
    return a


def _f32(a, shape=None):
    a = _np.ascontiguousarray(a, dtype=_np.float32)
    if shape is not None and a.shape != shape:
        raise ValueError("expected shape %s, got %s" % (shape, a.shape))
    return a


def _p(a, ct):
    return None if a is None else a.ctypes.data_as(_c.POINTER(ct))


def _b(s):
    return None if s is None else _os.fsencode(s)


class Mesh:
    """A triangle mesh owned by the library: vertices (nv, 3) float64 in the mesh's units,
    faces (nf, 3) int32 (0-based, counter-clockwise = outward).

    Mesh(vertices, faces) copies the two arrays (any array-like; converted to float64 / int32);
    ValueError for other shapes, PandasError for an index outside [0, nv) or a non-finite
    coordinate.  Mesh.read(path) reads a file.
    """

    def __init__(self, vertices, faces):
        V = _f64(vertices)
        F = _np.ascontiguousarray(faces, dtype=_np.int32)
        if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
            raise ValueError("vertices must be (nv, 3) and faces (nf, 3)")
        h = _c.c_void_p()
        _check(_L.pandas_mesh_new(V.shape[0], F.shape[0], _p(V, _c.c_double),
                                  _p(F, _c.c_int32), _c.byref(h)))
        self._h, self._owned = h, True

    @classmethod
    def read(cls, path):
        """Reads a PLY (ASCII or binary) or OBJ file (polygons fan-triangulated) into a new Mesh;
        PandasError naming the file and element for a malformed one."""
        m = cls.__new__(cls)
        h = _c.c_void_p()
        _check(_L.pandas_mesh_read(_b(path), _c.byref(h)))
        m._h, m._owned = h, True
        return m

    @classmethod
    def _view(cls, h, owner):
        m = cls.__new__(cls)
        m._h, m._owned, m._owner = _c.c_void_p(h), False, owner
        return m

    def __del__(self):
        if getattr(self, "_owned", False) and self._h:
            _L.pandas_mesh_free(self._h)
            self._h = None

    @property
    def nv(self):
        """Number of vertices (int)."""
        return _L.pandas_mesh_nv(self._h)

    @property
    def nf(self):
        """Number of triangles (int)."""
        return _L.pandas_mesh_nf(self._h)

    @property
    def vertices(self):
        """A copy of the vertices, (nv, 3) float64, mesh units.  Assigning an (nv, 3) array
        replaces them (ValueError for another shape or for a source's read-only mesh)."""
        p = _L.pandas_mesh_vertices(self._h)
        return _np.ctypeslib.as_array(p, shape=(self.nv, 3)).copy()

    @property
    def faces(self):
        """A copy of the faces, (nf, 3) int32."""
        p = _L.pandas_mesh_faces(self._h)
        return _np.ctypeslib.as_array(p, shape=(self.nf, 3)).copy()

    @vertices.setter
    def vertices(self, V):
        if not self._owned:
            raise ValueError("a source's mesh is read-only")
        V = _f64(V, (self.nv, 3))
        _check(_L.pandas_mesh_set_vertices(self._h, _p(V, _c.c_double)))

    def write(self, path):
        """Writes the mesh as binary PLY (path ending .ply) or OBJ (.obj), atomically (never a
        half file); the colours it was read with, if any, are kept."""
        _check(_L.pandas_mesh_write(self._h, _b(path), None))

    def prepare(self, k_eig, cache=None):
        """Builds this mesh's operators with k_eig eigenpairs (int; a model's ``k_eig``) into
        the operator cache folder cache (str; None = $PANDAS_CACHE or ~/.cache/pandas/ops), as
        `pandas prepare`; seconds for large meshes.  Returns True when they were already
        cached."""
        loaded = _c.c_int()
        _check(_L.pandas_mesh_prepare(self._h, int(k_eig), _b(cache), _c.byref(loaded)))
        return bool(loaded.value)

    # masks on this mesh: (nf,) float64 in [0, 1], 1 = edited
    def mask_read(self, path, vertex=False, rule=RULE_MAJORITY, soft=0.0):
        """A face mask (nf,) float64 in [0, 1] read from a file with the editing commands' rules
        (`pandas partial --mask`, docs/formats.md "Face masks"): .npy per-face 0/1 or weights or
        face indices, a text index list, or a copy of the mesh painted in vertex colours.
        vertex=True reads vertex indices / per-vertex values, turned into faces by rule
        (RULE_ANY, RULE_ALL, RULE_MAJORITY); soft > 0 softens the border over that width (mesh
        units, e.g. 0.01 = 1 cm for the shipped models)."""
        m = _np.empty(self.nf)
        _check(_L.pandas_mask_read(self._h, _b(path), int(bool(vertex)), rule, float(soft),
                                   _p(m, _c.c_double)))
        return m

    def mask_faces(self, faces):
        """A face mask (nf,) float64: 1 on the listed face indices (int array-like, any shape),
        0 elsewhere; PandasError for an index outside [0, nf)."""
        idx = _np.ascontiguousarray(faces, dtype=_np.int32).ravel()
        m = _np.empty(self.nf)
        _check(_L.pandas_mask_from_faces(self._h, idx.size, _p(idx, _c.c_int32),
                                         _p(m, _c.c_double)))
        return m

    def mask_vertices(self, vertices, rule=RULE_MAJORITY):
        """A face mask (nf,) float64 from the listed vertex indices (int array-like, e.g.
        ``numpy.flatnonzero(V[:, 0] > 0.1)``): a face is selected when at least two (RULE_MAJORITY),
        any (RULE_ANY) or all three (RULE_ALL) of its vertices are listed."""
        idx = _np.ascontiguousarray(vertices, dtype=_np.int32).ravel()
        m = _np.empty(self.nf)
        _check(_L.pandas_mask_from_vertices(self._h, idx.size, _p(idx, _c.c_int32), rule,
                                            _p(m, _c.c_double)))
        return m

    def mask_sphere(self, center, radius, rule=RULE_MAJORITY):
        """A face mask (nf,) float64 from the vertices within radius (mesh units) of center
        ((3,) mesh units), by rule as mask_vertices."""
        c = _f64(center, (3,))
        m = _np.empty(self.nf)
        _check(_L.pandas_mask_sphere(self._h, _p(c, _c.c_double), float(radius), rule,
                                     _p(m, _c.c_double)))
        return m

    def mask_soften(self, mask, width):
        """A new (nf,) float64 mask: mask ((nf,) in [0, 1]) softened across its border over
        width > 0 (mesh units; heat diffusion, as --soft)."""
        m = _f64(mask, (self.nf,)).copy()
        _check(_L.pandas_mask_soften(self._h, _p(m, _c.c_double), float(width),
                                     _p(m, _c.c_double)))
        return m

    def mask_write(self, mask, path):
        """Writes mask ((nf,) float64) as .npy: a binary mask as an int64 list of face indices,
        others as float64 per face (the files `pandas mask` writes and mask_read reads)."""
        m = _f64(mask, (self.nf,))
        _check(_L.pandas_mask_write(self._h, _p(m, _c.c_double), _b(path)))


class Model:
    """A trained model: Model(path, cache=None) opens a .safetensors file written by
    `pandas train` (or a name such as "hand", found as the commands find --model NAME).
    cache (str): the operator cache folder of the sources and codes made with it (None =
    $PANDAS_CACHE or ~/.cache/pandas/ops, "" = none: operators rebuilt every time).  A model
    deforms meshes in the units and frame it was trained in (models/README.md)."""

    def __init__(self, path, cache=None):
        h = _c.c_void_p()
        _check(_L.pandas_model_open(_b(path), _c.byref(h)))
        self._h = h
        if cache is not None:
            _check(_L.pandas_model_set_cache(self._h, _b(cache)))

    def __del__(self):
        if getattr(self, "_h", None):
            _L.pandas_model_free(self._h)
            self._h = None

    @property
    def latent(self):
        """r, the size of a code (int): codes are (r,) float32."""
        return _L.pandas_model_latent(self._h)

    @property
    def k_eig(self):
        """Eigenpairs of the model's operators (int; the k_eig of Mesh.prepare)."""
        return _L.pandas_model_k_eig(self._h)

    def source(self, mesh):
        """A Source: mesh (a Mesh, nv vertices) encoded once with this model (see Source)."""
        return Source(self, mesh)

    def evaluate(self, data_dir, split="test", poses=None):
        """Reconstructs every target of a data set's split ("test", "train", "val", "all";
        poses: an fnmatch pattern on pose names, None = all) from its subject's template, as
        `pandas eval`.  Returns a dict: n (targets), mse_vertex and mse_coord (per-vertex and
        per-coordinate MSE on centred shapes, squared mesh units), identity_mse_vertex and
        identity_mse_coord (the y = X baseline), hausdorff and chamfer (mesh units)."""
        r = _lib.EvalResult()
        _check(_L.pandas_evaluate(self._h, _b(data_dir), _SPLITS[split], _b(poses), _c.byref(r)))
        return {k: getattr(r, k) for k, _ in r._fields_}


class Field:
    """A per-face code field (nf, r) float32 on one Source, with the anchor that keeps the
    unedited region in place.  Field(source) starts all zero (decodes to the source mesh in
    RESIDUAL mode).  The builders (deform, partial, mix, transfer) overwrite the whole field and
    return the Field, so they chain: ``src.decode(Field(src).partial(z, 0.5, m))``."""

    def __init__(self, source):
        h = _c.c_void_p()
        _check(_L.pandas_field_new(source._h, _c.byref(h)))
        self._h, self._source = h, source

    def __del__(self):
        if getattr(self, "_h", None):
            _L.pandas_field_free(self._h)
            self._h = None

    def _code(self, z):
        return None if z is None else _f32(z, (self._source.r,))

    def deform(self, z):
        """Full deformation: every face gets the code z ((r,) float32 from Source.code)."""
        z = self._code(z)
        _L.pandas_field_deform(self._h, _p(z, _c.c_float))
        return self

    def partial(self, zB, alpha=1.0, mask=None, zA=None):
        """Interpolation / partial deformation: face t gets zA + alpha mask_t (zB - zA).  zA, zB:
        (r,) float32 codes (zA None = 0, the source itself); alpha: float (0 = zA, 1 = zB; may
        extrapolate); mask: (nf,) float64 in [0, 1] (None = every face)."""
        zB, zA = self._code(zB), self._code(zA)
        m = None if mask is None else _f64(mask, (self._source.nf,))
        _L.pandas_field_partial(self._h, _p(zA, _c.c_float), _p(zB, _c.c_float), float(alpha),
                                _p(m, _c.c_double))
        return self

    def mix(self, codes, masks):
        """Mix of poses part by part: face t gets sum_j masks[j]_t codes[j].  codes: a list of
        (r,) float32; masks: a list of the same length of (nf,) float64 in [0, 1] or None (every
        face); overlaps add up.  Anchored on the region no mask covers."""
        codes = [self._code(z) for z in codes]
        masks = [None if m is None else _f64(m, (self._source.nf,)) for m in masks]
        if len(codes) != len(masks):
            raise ValueError("one mask (or None) per code")
        n = len(codes)
        cz = (_c.POINTER(_c.c_float) * n)(*[_p(z, _c.c_float) for z in codes])
        cm = (_c.POINTER(_c.c_double) * n)(*[_p(m, _c.c_double) if m is not None else None
                                             for m in masks])
        _L.pandas_field_mix(self._h, n, cz, cm)
        return self

    def transfer(self, other_source, pose, alpha=1.0, mask=None):
        """Motion transfer: the code of pose (a Mesh of another identity, coded against
        other_source, a Source of that identity made with the same model) applied to this
        field's source as alpha mask_t z; mask (nf,) float64 of this source or None."""
        m = None if mask is None else _f64(mask, (self._source.nf,))
        _check(_L.pandas_field_transfer(self._h, other_source._h, pose._h, float(alpha),
                                        _p(m, _c.c_double)))
        return self

    @property
    def data(self):
        """A writable numpy view (nf, r) float32 of the field's codes, to read or to build a
        field by hand (valid while the field lives; after editing it by hand, set_frame
        (FRAME_WORLD) unless the last builder's masks still describe it)."""
        p = _L.pandas_field_data(self._h)
        return _np.ctypeslib.as_array(p, shape=(self._source.nf, self._source.r))

    def set_frame(self, frame=FRAME_PARENT):
        """How decode treats the masked parts of the last masked builder: FRAME_PARENT
        (default: each connected part turned with its surroundings) or FRAME_WORLD (the paper's:
        every face keeps the Jacobian its code decodes to); docs/model.md "The parent frame"."""
        if frame not in (FRAME_PARENT, FRAME_WORLD):
            raise ValueError("frame must be FRAME_PARENT or FRAME_WORLD")
        _L.pandas_field_set_frame(self._h, int(frame))
        return self

    def set_anchor(self, w=None):
        """Anchor weights w ((nv,) float64 >= 0; None = the source's centroid): the decoded mesh
        is translated (per connected component) to minimise sum_v w_v |V_v - X_v|^2."""
        w = None if w is None else _f64(w, (self._source.nv,))
        _L.pandas_field_set_anchor(self._h, _p(w, _c.c_double))
        return self


class Source:
    """A source mesh X (nv vertices, nf faces) encoded once with a model: Source(model, mesh) or
    model.source(mesh) copies the mesh, loads or builds its operators through the model's cache
    and encodes it.  Attributes: mesh (a read-only Mesh view of X), nv, nf, r (the code size).
    Every edit returns new vertices (nv, 3) float64 on X's connectivity, in X's units;
    decoding takes milliseconds."""

    def __init__(self, model, mesh):
        h = _c.c_void_p()
        _check(_L.pandas_source_new(model._h, mesh._h, _c.byref(h)))
        self._h, self._model = h, model
        self.mesh = Mesh._view(_L.pandas_source_mesh(self._h), self)
        self.nv, self.nf, self.r = self.mesh.nv, self.mesh.nf, model.latent
        self._field = None

    def __del__(self):
        self._field = None
        if getattr(self, "_h", None):
            _L.pandas_source_free(self._h)
            self._h = None

    def code(self, pose):
        """The code z = Enc_D(pose) - Enc_D(X), (r,) float32, of pose (a Mesh of any
        connectivity, in the model's units and frame; one with X's vertex count is taken as
        registered to X)."""
        z = _np.empty(self.r, dtype=_np.float32)
        _check(_L.pandas_code(self._h, pose._h, _p(z, _c.c_float)))
        return z

    def field(self):
        """A new all-zero Field on this source."""
        return Field(self)

    def decode(self, field, mode=RESIDUAL):
        """Vertices (nv, 3) float64 of field (a Field of this source), anchored.  mode: RESIDUAL
        (X + D(f, Z) - D(f, 0): a zero field gives X exactly; for edits) or PLAIN (D(f, Z): the
        paper's reconstruction)."""
        V = _np.empty((self.nv, 3))
        _check(_L.pandas_decode(self._h, field._h, mode, _p(V, _c.c_double)))
        return V

    def _scratch(self):
        if self._field is None:
            self._field = Field(self)
        return self._field

    def deform(self, z, mode=PLAIN):
        """X deformed by the code z ((r,) float32) on every face: (nv, 3) float64.  Default
        mode PLAIN, as `pandas deform` (the reconstruction of the pose z was coded from)."""
        return self.decode(self._scratch().deform(z), mode)

    def partial(self, zB, alpha=1.0, mask=None, zA=None, mode=RESIDUAL, frame=FRAME_PARENT):
        """Partial deformation (`pandas partial`): X moved alpha of the way from code zA (None =
        X) towards code zB ((r,) float32) on the faces of mask ((nf,) float64 in [0, 1]; None =
        every face), the rest kept in place.  Returns (nv, 3) float64.  mode as decode, frame as
        Field.set_frame."""
        return self.decode(self._scratch().partial(zB, alpha, mask, zA).set_frame(frame), mode)

    def interp(self, zB, alpha, zA=None, mode=RESIDUAL):
        """Interpolation of the whole mesh from zA (None = X) to zB ((r,) float32) at alpha
        (float): (nv, 3) float64; partial without a mask."""
        return self.partial(zB, alpha, None, zA, mode)

    def mix(self, codes, masks, mode=RESIDUAL, frame=FRAME_PARENT):
        """Mix of poses part by part (`pandas mix`): codes a list of (r,) float32, masks a list
        of (nf,) float64 or None, as Field.mix.  Returns (nv, 3) float64."""
        return self.decode(self._scratch().mix(codes, masks).set_frame(frame), mode)

    def transfer(self, other_source, pose, alpha=1.0, mask=None, mode=RESIDUAL,
                 frame=FRAME_PARENT):
        """Motion transfer (`pandas transfer`): the pose (a Mesh) of the identity of
        other_source (a Source of the same model) applied to X, alpha (float) of the way, on
        mask ((nf,) float64 or None).  Returns (nv, 3) float64."""
        return self.decode(self._scratch().transfer(other_source, pose, alpha, mask)
                           .set_frame(frame), mode)

    def mask_read(self, path, vertex=False, rule=RULE_MAJORITY, soft=0.0):
        """A face mask (nf,) float64 of X read from a file: Mesh.mask_read on the source mesh."""
        return self.mesh.mask_read(path, vertex, rule, soft)

    def write(self, V, path, mask=None):
        """Writes V ((nv, 3), X's connectivity, mesh units) as binary PLY at path, coloured by
        mask ((nf,) float64 or None: grey) as the editing commands do (orange where 1)."""
        V = _f64(V, (self.nv, 3))
        m = None if mask is None else _f64(mask, (self.nf,))
        _check(_L.pandas_source_write(self._h, _p(V, _c.c_double), _p(m, _c.c_double), _b(path)))

    def render(self, path, Vs, captions=None, mask=None, width=260, height=300, azimuth=0.0,
               elevation=10.0, up_axis=1):
        """Writes a strip (PNG; a path ending .gif: an animation) of the source and the results
        Vs ((n, nv, 3) or (nv, 3) float64), with captions (n strings or None) and mask ((nf,)
        or None) in orange; width x height pixels per panel, camera azimuth and elevation in
        degrees around up_axis (0 x, 1 y, 2 z)."""
        V = _f64(Vs)
        V = V.reshape((-1, self.nv, 3))
        caps = None
        if captions is not None:
            keep = [_b(s) for s in captions]
            caps = (_c.c_char_p * len(keep))(*keep)
        m = None if mask is None else _f64(mask, (self.nf,))
        o = _lib.RenderOptions(width, height, azimuth, elevation, up_axis)
        _check(_L.pandas_render_results(_b(path), self._h, V.shape[0], _p(V, _c.c_double), caps,
                                        _p(m, _c.c_double), _c.byref(o)))


class Stats:
    """Mean and principal modes (PCA) of codes: Stats(codes) with codes (n, r) float32, n >= 1
    codes of poses of one identity (from Source.code); min(n - 1, r) modes."""

    def __init__(self, codes):
        C = _f32(codes)
        if C.ndim != 2:
            raise ValueError("codes must be (n, r)")
        h = _c.c_void_p()
        _check(_L.pandas_stats_new(C.shape[0], C.shape[1], _p(C, _c.c_float), _c.byref(h)))
        self._h, self.r = h, C.shape[1]

    def __del__(self):
        if getattr(self, "_h", None):
            _L.pandas_stats_free(self._h)
            self._h = None

    @property
    def modes(self):
        """Number of modes (int)."""
        return _L.pandas_stats_modes(self._h)

    def sigma(self, k):
        """Standard deviation of mode k (float, code units; descending in k; NaN outside
        [0, modes))."""
        return _L.pandas_stats_sigma(self._h, int(k))

    def sample(self, k=-1, c=0.0):
        """The code mean + c sigma_k u_k, (r,) float32 (k < 0: the mean; c in standard
        deviations); PandasError for k >= modes."""
        z = _np.empty(self.r, dtype=_np.float32)
        _check(_L.pandas_stats_sample(self._h, int(k), float(c), _p(z, _c.c_float)))
        return z


def train(data_dir, out, **options):
    """Trains a model as `pandas train`; options are the pandas_train_options fields (epochs,
    steps, lr, batch, seed, resume, reference_code, width, n_block, k_eig, latent, dec_width,
    dec_layers, cache_dir; include/pandas.h gives the defaults).  data_dir: a data set folder;
    out: the model path (*.safetensors).  Returns a dict: steps, epochs, seconds (wall time),
    first_loss, last_loss, best_val_mse (squared mesh units; NaN if none)."""
    o = _lib.TrainOptions()
    _L.pandas_train_options_default(_c.byref(o))
    keep = [_b(data_dir), _b(out)]
    o.data_dir, o.out = keep
    for k, v in options.items():
        if k not in dict(o._fields_) or k in ("data_dir", "out"):
            raise TypeError("unknown training option %r" % k)
        if k == "cache_dir":
            keep.append(_b(v))
            v = keep[-1]
        setattr(o, k, v)
    r = _lib.TrainResult()
    _check(_L.pandas_train(_c.byref(o), _c.byref(r)))
    return {k: getattr(r, k) for k, _ in r._fields_}
