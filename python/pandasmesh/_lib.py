"""Loading libpandas.so and declaring the C signatures of include/pandas.h for ctypes."""
import ctypes as _c
import ctypes.util as _cu
import os as _os
import sys as _sys

_P, _I, _D, _F, _S = _c.c_void_p, _c.c_int, _c.c_double, _c.c_float, _c.c_char_p
_PD, _PF, _PI = _c.POINTER(_c.c_double), _c.POINTER(_c.c_float), _c.POINTER(_c.c_int32)
_PP = _c.POINTER(_c.c_void_p)


class PandasError(RuntimeError):
    """A libpandas failure: .status (negative pandas_status) and the library's message."""

    def __init__(self, status, message):
        RuntimeError.__init__(self, message)
        self.status = status


class RenderOptions(_c.Structure):
    _fields_ = [("width", _I), ("height", _I), ("azimuth_deg", _D), ("elevation_deg", _D),
                ("up_axis", _I)]


class TrainOptions(_c.Structure):
    _fields_ = [("data_dir", _S), ("out", _S), ("epochs", _c.c_long), ("steps", _c.c_long),
                ("lr", _D), ("batch", _I), ("seed", _c.c_uint64), ("resume", _I),
                ("reference_code", _I), ("width", _I), ("n_block", _I), ("k_eig", _I),
                ("latent", _I), ("dec_width", _I), ("dec_layers", _I), ("cache_dir", _S)]


class TrainResult(_c.Structure):
    _fields_ = [("steps", _c.c_long), ("epochs", _c.c_long), ("seconds", _D), ("first_loss", _D),
                ("last_loss", _D), ("best_val_mse", _D)]


class EvalResult(_c.Structure):
    _fields_ = [("n", _I), ("mse_vertex", _D), ("mse_coord", _D), ("identity_mse_vertex", _D),
                ("identity_mse_coord", _D), ("hausdorff", _D), ("chamfer", _D)]


class AbiRow(_c.Structure):
    """One row of the library's layout table (include/pandas.h pandas_abi_layout)."""
    _fields_ = [("type", _S), ("member", _S), ("offset", _c.c_size_t), ("size", _c.c_size_t)]


# The public structs this package mirrors: C name -> the name of its ctypes class in this module
# (looked up when the library is checked, so that a replaced class is what gets compared).
MIRRORS = {"pandas_render_options": "RenderOptions", "pandas_train_options": "TrainOptions",
           "pandas_train_result": "TrainResult", "pandas_eval_result": "EvalResult"}


class LayoutError(ImportError):
    """The library's struct layouts differ from this package's mirrors (ctypes classes): the
    package and the library are of different versions or builds.  .differences lists them."""

    def __init__(self, path, differences):
        ImportError.__init__(self, "%s: the struct layouts differ from pandasmesh's (a library and "
                             "a package of different versions; reinstall both from one "
                             "checkout): %s" % (path, "; ".join(differences)))
        self.differences = differences


def library_layout(lib):
    """The library's table as {struct: {"size": bytes, "members": {name: (offset, size)}}}."""
    rows, out = lib.pandas_abi_layout(), {}
    i = 0
    while rows[i].type is not None:
        r = rows[i]
        t = out.setdefault(r.type.decode(), {"size": None, "members": {}})
        if r.member is None:
            t["size"] = r.offset
        else:
            t["members"][r.member.decode()] = (r.offset, r.size)
        i += 1
    return out


def layout_differences(lib):
    """Every difference between the library's table and this module's MIRRORS classes, as
    readable strings ("pandas_train_options.lr: offset 24, 8 bytes in the library; offset 24,
    4 bytes here"); [] when they agree."""
    table, diffs = library_layout(lib), []
    this = _sys.modules[__name__]
    for cname, pyname in sorted(MIRRORS.items()):
        cls = getattr(this, pyname)
        t = table.get(cname)
        if t is None:
            diffs.append("%s: not in the library's table" % cname)
            continue
        if t["size"] != _c.sizeof(cls):
            diffs.append("%s: %s bytes in the library, %d here"
                         % (cname, t["size"], _c.sizeof(cls)))
        here = {name: (getattr(cls, name).offset, getattr(cls, name).size)
                for name, _ in cls._fields_}
        for name in sorted(set(t["members"]) | set(here)):
            a, b = t["members"].get(name), here.get(name)
            if a != b:
                diffs.append("%s.%s: %s in the library; %s here" % (
                    cname, name, "offset %d, %d bytes" % a if a else "absent",
                    "offset %d, %d bytes" % b if b else "absent"))
    return diffs


# name: (restype, argtypes); restype _I for the pandas_status functions
_SIGS = {
    "pandas_version": (_S, []),
    "pandas_abi_layout": (_c.POINTER(AbiRow), []),
    "pandas_build_info": (_S, []),
    "pandas_status_string": (_S, [_I]),
    "pandas_last_error": (_S, []),
    "pandas_set_threads": (None, [_I]),
    "pandas_mesh_read": (_I, [_S, _PP]),
    "pandas_mesh_new": (_I, [_I, _I, _PD, _PI, _PP]),
    "pandas_mesh_free": (None, [_P]),
    "pandas_mesh_nv": (_I, [_P]),
    "pandas_mesh_nf": (_I, [_P]),
    "pandas_mesh_vertices": (_PD, [_P]),
    "pandas_mesh_faces": (_PI, [_P]),
    "pandas_mesh_set_vertices": (_I, [_P, _PD]),
    "pandas_mesh_write": (_I, [_P, _S, _P]),
    "pandas_mesh_prepare": (_I, [_P, _I, _S, _c.POINTER(_I)]),
    "pandas_model_open": (_I, [_S, _PP]),
    "pandas_model_free": (None, [_P]),
    "pandas_model_latent": (_I, [_P]),
    "pandas_model_k_eig": (_I, [_P]),
    "pandas_model_set_cache": (_I, [_P, _S]),
    "pandas_source_new": (_I, [_P, _P, _PP]),
    "pandas_source_free": (None, [_P]),
    "pandas_source_mesh": (_P, [_P]),
    "pandas_code": (_I, [_P, _P, _PF]),
    "pandas_field_new": (_I, [_P, _PP]),
    "pandas_field_free": (None, [_P]),
    "pandas_field_deform": (None, [_P, _PF]),
    "pandas_field_partial": (None, [_P, _PF, _PF, _D, _PD]),
    "pandas_field_mix": (None, [_P, _I, _c.POINTER(_PF), _c.POINTER(_PD)]),
    "pandas_field_transfer": (_I, [_P, _P, _P, _D, _PD]),
    "pandas_field_data": (_PF, [_P]),
    "pandas_field_set_anchor": (None, [_P, _PD]),
    "pandas_field_set_frame": (None, [_P, _c.c_int]),
    "pandas_decode": (_I, [_P, _P, _I, _PD]),
    "pandas_source_write": (_I, [_P, _PD, _PD, _S]),
    "pandas_stats_new": (_I, [_I, _I, _PF, _PP]),
    "pandas_stats_free": (None, [_P]),
    "pandas_stats_modes": (_I, [_P]),
    "pandas_stats_sigma": (_D, [_P, _I]),
    "pandas_stats_sample": (_I, [_P, _I, _D, _PF]),
    "pandas_mask_read": (_I, [_P, _S, _I, _I, _D, _PD]),
    "pandas_mask_from_faces": (_I, [_P, _I, _PI, _PD]),
    "pandas_mask_from_vertices": (_I, [_P, _I, _PI, _I, _PD]),
    "pandas_mask_sphere": (_I, [_P, _PD, _D, _I, _PD]),
    "pandas_mask_soften": (_I, [_P, _PD, _D, _PD]),
    "pandas_mask_count": (_I, [_P, _PD]),
    "pandas_mask_write": (_I, [_P, _PD, _S]),
    "pandas_render_options_default": (None, [_c.POINTER(RenderOptions)]),
    "pandas_render_results": (_I, [_S, _P, _I, _PD, _c.POINTER(_S), _PD,
                                   _c.POINTER(RenderOptions)]),
    "pandas_render_meshes": (_I, [_S, _I, _PP, _c.POINTER(_S), _c.POINTER(RenderOptions)]),
    "pandas_train_options_default": (None, [_c.POINTER(TrainOptions)]),
    "pandas_train": (_I, [_c.POINTER(TrainOptions), _c.POINTER(TrainResult)]),
    "pandas_evaluate": (_I, [_P, _S, _I, _S, _c.POINTER(EvalResult)]),
}

_lib = None
_path = None
SONAME = "libpandas.so.0"
ENV = "PANDASMESH_LIBRARY"


def candidates():
    """The paths tried, in order, to load libpandas (the first that loads and has every symbol
    of include/pandas.h wins):

    1. ``$PANDASMESH_LIBRARY`` when set (then nothing else is tried);
    2. the package folder: ``pandasmesh/libpandas.so.0``, put there by ``pip install ./python``;
    3. the build tree of the checkout this package sits in (``python/pandasmesh`` ->
       ``build/libpandas.so``), for ``PYTHONPATH=python`` after ``make``;
    4. the install prefixes: ``sys.prefix/lib`` (``make install PREFIX=$VIRTUAL_ENV``) and
       ``/usr/local/lib`` (``make install``);
    5. the dynamic loader: ``ctypes.util.find_library("pandas")`` (ldconfig's cache), then
       ``libpandas.so.0`` by name (``LD_LIBRARY_PATH``, the system folders).
    """
    env = _os.environ.get(ENV)
    if env:
        return [env]
    here = _os.path.dirname(_os.path.abspath(__file__))
    out = [_os.path.join(here, SONAME),
           _os.path.normpath(_os.path.join(here, "..", "..", "build", "libpandas.so"))]
    for prefix in (_sys.prefix, "/usr/local"):
        p = _os.path.join(prefix, "lib", SONAME)
        if p not in out:
            out.append(p)
    found = _cu.find_library("pandas")
    return out + ([found] if found else []) + [SONAME]


def _open(path):
    lib = _c.CDLL(path)
    for name, (res, args) in _SIGS.items():
        f = getattr(lib, name)  # AttributeError: not a libpandas, or an older one
        f.restype, f.argtypes = res, args
    diffs = layout_differences(lib)
    if diffs:
        raise LayoutError(path, diffs)
    return lib


def load():
    """The loaded library (ctypes.CDLL), loading it on first use from candidates(): the first
    that loads, has every function of _SIGS and the struct layouts of this package's mirrors
    (layout_differences: a library of another version is skipped, and with every candidate
    refused the ImportError lists why, a LayoutError when $PANDASMESH_LIBRARY names one)."""
    global _lib, _path
    if _lib is not None:
        return _lib
    errors = []
    for path in candidates():
        if _os.path.isabs(path) and not _os.path.exists(path):
            errors.append("%s: no such file" % path)
            continue
        try:
            lib = _open(path)
        except LayoutError as e:
            if _os.environ.get(ENV):
                raise
            errors.append(str(e))
            continue
        except (OSError, AttributeError) as e:
            errors.append("%s: %s" % (path, e))
            continue
        _lib, _path = lib, path
        return lib
    raise ImportError("pandasmesh: no usable libpandas (set $%s to its path, `pip install "
                      "./python` from a checkout, or `make install`); tried: %s"
                      % (ENV, "; ".join(errors)))


def path():
    """The file the library was loaded from (as tried: a path or a bare soname)."""
    load()
    return _path


def check(status):
    """Raises PandasError with the library's message for a status < 0; returns the status."""
    if status != 0:
        raise PandasError(status, _lib.pandas_last_error().decode(errors="replace"))
    return status
