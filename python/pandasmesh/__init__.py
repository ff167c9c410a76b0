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

The library is found through $PANDASMESH_LIBRARY, else ../build/libpandas.so next to this
package (a source checkout), else the system's libpandas.so.0 (`make install`).
Every failure raises PandasError with the library's one-line message (file, element, problem).
Shapes and ownership follow include/pandas.h (docs/api.md); arrays returned are new numpy arrays.
"""
import ctypes as _c
import os as _os

import numpy as _np

from . import _lib

__all__ = ["PandasError", "Mesh", "Model", "Source", "Field", "Stats", "RESIDUAL", "PLAIN",
           "FRAME_PARENT", "FRAME_WORLD",
           "RULE_ANY", "RULE_ALL", "RULE_MAJORITY", "train", "version", "set_threads"]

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
    """The linked library's version string."""
    return _L.pandas_version().decode()


def set_threads(n):
    """OpenMP/OpenBLAS threads of the whole process (n <= 0: unchanged)."""
    _L.pandas_set_threads(int(n))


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
    """A triangle mesh: vertices (nv, 3) float64, faces (nf, 3) int32."""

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
        """Reads PLY or OBJ."""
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
        return _L.pandas_mesh_nv(self._h)

    @property
    def nf(self):
        return _L.pandas_mesh_nf(self._h)

    @property
    def vertices(self):
        """A copy of the vertices, (nv, 3) float64."""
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
        """Binary PLY (.ply) or OBJ (.obj), atomically."""
        _check(_L.pandas_mesh_write(self._h, _b(path), None))

    def prepare(self, k_eig, cache=None):
        """Fills the operator cache for this mesh; True when it was already cached."""
        loaded = _c.c_int()
        _check(_L.pandas_mesh_prepare(self._h, int(k_eig), _b(cache), _c.byref(loaded)))
        return bool(loaded.value)

    # masks on this mesh (nf float64)
    def mask_read(self, path, vertex=False, rule=RULE_MAJORITY, soft=0.0):
        """A mask file read with the editing commands' rules (`pandas partial --mask`)."""
        m = _np.empty(self.nf)
        _check(_L.pandas_mask_read(self._h, _b(path), int(bool(vertex)), rule, float(soft),
                                   _p(m, _c.c_double)))
        return m

    def mask_faces(self, faces):
        idx = _np.ascontiguousarray(faces, dtype=_np.int32).ravel()
        m = _np.empty(self.nf)
        _check(_L.pandas_mask_from_faces(self._h, idx.size, _p(idx, _c.c_int32),
                                         _p(m, _c.c_double)))
        return m

    def mask_vertices(self, vertices, rule=RULE_MAJORITY):
        idx = _np.ascontiguousarray(vertices, dtype=_np.int32).ravel()
        m = _np.empty(self.nf)
        _check(_L.pandas_mask_from_vertices(self._h, idx.size, _p(idx, _c.c_int32), rule,
                                            _p(m, _c.c_double)))
        return m

    def mask_sphere(self, center, radius, rule=RULE_MAJORITY):
        c = _f64(center, (3,))
        m = _np.empty(self.nf)
        _check(_L.pandas_mask_sphere(self._h, _p(c, _c.c_double), float(radius), rule,
                                     _p(m, _c.c_double)))
        return m

    def mask_soften(self, mask, width):
        m = _f64(mask, (self.nf,)).copy()
        _check(_L.pandas_mask_soften(self._h, _p(m, _c.c_double), float(width),
                                     _p(m, _c.c_double)))
        return m

    def mask_write(self, mask, path):
        m = _f64(mask, (self.nf,))
        _check(_L.pandas_mask_write(self._h, _p(m, _c.c_double), _b(path)))


class Model:
    """A trained model (.safetensors).  cache: operator cache folder (None = default, "" = none)."""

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
        return _L.pandas_model_latent(self._h)

    @property
    def k_eig(self):
        return _L.pandas_model_k_eig(self._h)

    def source(self, mesh):
        return Source(self, mesh)

    def evaluate(self, data_dir, split="test", poses=None):
        """Means over a dataset split, as `pandas eval`: a dict of the pandas_eval_result fields."""
        r = _lib.EvalResult()
        _check(_L.pandas_evaluate(self._h, _b(data_dir), _SPLITS[split], _b(poses), _c.byref(r)))
        return {k: getattr(r, k) for k, _ in r._fields_}


class Field:
    """A per-face code field (nf, r) on one source, with its anchor."""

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
        z = self._code(z)
        _L.pandas_field_deform(self._h, _p(z, _c.c_float))
        return self

    def partial(self, zB, alpha=1.0, mask=None, zA=None):
        zB, zA = self._code(zB), self._code(zA)
        m = None if mask is None else _f64(mask, (self._source.nf,))
        _L.pandas_field_partial(self._h, _p(zA, _c.c_float), _p(zB, _c.c_float), float(alpha),
                                _p(m, _c.c_double))
        return self

    def mix(self, codes, masks):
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
        m = None if mask is None else _f64(mask, (self._source.nf,))
        _check(_L.pandas_field_transfer(self._h, other_source._h, pose._h, float(alpha),
                                        _p(m, _c.c_double)))
        return self

    @property
    def data(self):
        """A writable view (nf, r) float32 of the field's codes (valid while the field lives)."""
        p = _L.pandas_field_data(self._h)
        return _np.ctypeslib.as_array(p, shape=(self._source.nf, self._source.r))

    def set_frame(self, frame=FRAME_PARENT):
        """FRAME_PARENT (default) or FRAME_WORLD for the masked parts of the last builder."""
        if frame not in (FRAME_PARENT, FRAME_WORLD):
            raise ValueError("frame must be FRAME_PARENT or FRAME_WORLD")
        _L.pandas_field_set_frame(self._h, int(frame))
        return self

    def set_anchor(self, w=None):
        w = None if w is None else _f64(w, (self._source.nv,))
        _L.pandas_field_set_anchor(self._h, _p(w, _c.c_double))
        return self


class Source:
    """A source mesh X encoded once with a model; every edit returns (nv, 3) float64 vertices."""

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
        """z = Enc_D(pose) - Enc_D(X), float32 (r,); pose: a Mesh of any connectivity."""
        z = _np.empty(self.r, dtype=_np.float32)
        _check(_L.pandas_code(self._h, pose._h, _p(z, _c.c_float)))
        return z

    def field(self):
        return Field(self)

    def decode(self, field, mode=RESIDUAL):
        V = _np.empty((self.nv, 3))
        _check(_L.pandas_decode(self._h, field._h, mode, _p(V, _c.c_double)))
        return V

    def _scratch(self):
        if self._field is None:
            self._field = Field(self)
        return self._field

    def deform(self, z, mode=PLAIN):
        return self.decode(self._scratch().deform(z), mode)

    def partial(self, zB, alpha=1.0, mask=None, zA=None, mode=RESIDUAL, frame=FRAME_PARENT):
        return self.decode(self._scratch().partial(zB, alpha, mask, zA).set_frame(frame), mode)

    def interp(self, zB, alpha, zA=None, mode=RESIDUAL):
        return self.partial(zB, alpha, None, zA, mode)

    def mix(self, codes, masks, mode=RESIDUAL, frame=FRAME_PARENT):
        return self.decode(self._scratch().mix(codes, masks).set_frame(frame), mode)

    def transfer(self, other_source, pose, alpha=1.0, mask=None, mode=RESIDUAL,
                 frame=FRAME_PARENT):
        return self.decode(self._scratch().transfer(other_source, pose, alpha, mask)
                           .set_frame(frame), mode)

    def mask_read(self, path, vertex=False, rule=RULE_MAJORITY, soft=0.0):
        return self.mesh.mask_read(path, vertex, rule, soft)

    def write(self, V, path, mask=None):
        """V on X's connectivity as binary PLY, coloured by the mask as the commands do."""
        V = _f64(V, (self.nv, 3))
        m = None if mask is None else _f64(mask, (self.nf,))
        _check(_L.pandas_source_write(self._h, _p(V, _c.c_double), _p(m, _c.c_double), _b(path)))

    def render(self, path, Vs, captions=None, mask=None, width=260, height=300, azimuth=0.0,
               elevation=10.0, up_axis=1):
        """A strip (PNG, or .gif animation) of the source and the results Vs (n, nv, 3)."""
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
    """Mean and principal modes of codes (n, r)."""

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
        return _L.pandas_stats_modes(self._h)

    def sigma(self, k):
        return _L.pandas_stats_sigma(self._h, int(k))

    def sample(self, k=-1, c=0.0):
        """mean + c sigma_k u_k as a float32 code (k < 0: the mean)."""
        z = _np.empty(self.r, dtype=_np.float32)
        _check(_L.pandas_stats_sample(self._h, int(k), float(c), _p(z, _c.c_float)))
        return z


def train(data_dir, out, **options):
    """Trains a model as `pandas train`; options are the pandas_train_options fields (epochs,
    steps, lr, batch, seed, resume, reference_code, width, n_block, k_eig, latent, dec_width,
    dec_layers, cache_dir).  Returns a dict of the pandas_train_result fields."""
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
