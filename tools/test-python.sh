#!/bin/sh
# tools/test-python.sh [BUILD] — `make test-python`: the Python package as a user installs it.
#
# In a fresh folder outside the checkout (mktemp under $TMPDIR; removed when everything passed,
# kept and named on a failure): a fresh venv (/usr/bin/python3 -m venv --system-site-packages, numpy from
# Debian's python3-numpy), `pip install --no-build-isolation --no-index ./python` (offline; the
# build runs `make shared` and ships the library in the package), then, from a folder outside the
# checkout: the import loads the package's own library; every public class, method and property
# has a docstring; a bad $PANDASMESH_LIBRARY is an ImportError naming it; a ctypes mirror of a
# public struct that differs from the library's layout (pandas_abi_layout; monkeypatched here)
# is refused at load, naming the member; docs/python.md's
# example (its ```python blocks of "## Example", in order) runs and its PLY holds a local edit;
# a second venv with PANDASMESH_NO_BUILD=1 finds the library of `make install PREFIX=<venv>`;
# `make demo` builds the shared library.  Missing Debian packages: tools/setup-deps.sh python.
# The example needs ../shared/data/mh_hand_xl (linked as the example expects); without it that
# step is skipped and said so.  About 20 s once the library is built.
set -eu
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=$(cd "${1:-$ROOT/build}" && pwd)
T=$(mktemp -d "${TMPDIR:-/tmp}/pandas-test-python.XXXXXX")
PY=/usr/bin/python3
sh "$ROOT/tools/setup-deps.sh" python
mkdir -p "$T/work"
cd "$T/work"
fail() { echo "test-python: FAIL: $* (files kept in $T)"; exit 1; }
# pip as on a machine with no configuration: no index, no extra wheel folders
unset PIP_FIND_LINKS PIP_INDEX_URL PIP_EXTRA_INDEX_URL
export PIP_CONFIG_FILE=/dev/null PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_CACHE_DIR=1
unset PANDASMESH_LIBRARY PANDASMESH_NO_BUILD PYTHONPATH

echo "test-python: venv + pip install ./python (offline)"
"$PY" -m venv --system-site-packages "$T/venv"
"$T/venv/bin/python" -m pip install --no-build-isolation --no-index "$ROOT/python" \
    > "$T/pip.log" 2>&1 || { cat "$T/pip.log"; fail "pip install ./python"; }

echo "test-python: import from $T/work"
"$T/venv/bin/python" - "$ROOT" <<'PYEOF' || fail "the installed package"
import inspect, os, re, sys
root = sys.argv[1]
import pandasmesh as pm
pkg = os.path.dirname(pm.__file__)
assert not pkg.startswith(root + os.sep), "imported from the checkout: " + pkg
assert not any(os.path.abspath(p or ".").startswith(root) for p in sys.path), sys.path
assert pm.library_path() == os.path.join(pkg, "libpandas.so.0"), pm.library_path()
header = open(os.path.join(root, "include", "pandas.h")).read()
want = re.search(r'PANDAS_VERSION_STRING "([^"]+)"', header).group(1)
assert pm.version() == want == pm.__version__, (pm.version(), pm.__version__, want)
missing = []
for name in pm.__all__:
    obj = getattr(pm, name)
    if inspect.isclass(obj):
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        for k, v in vars(obj).items():
            f = v.fget if isinstance(v, property) else getattr(v, "__func__", v)
            if not k.startswith("_") and callable(f) and not (f.__doc__ or "").strip():
                missing.append(name + "." + k)
    elif callable(obj) and not (obj.__doc__ or "").strip():
        missing.append(name)
assert not missing, "no docstring: " + ", ".join(missing)
print("test-python: ok: %s loads %s; every public name documented" % (pkg, pm.library_path()))
PYEOF

echo "test-python: a PANDASMESH_LIBRARY that does not exist"
if PANDASMESH_LIBRARY="$T/nowhere.so" "$T/venv/bin/python" -c "import pandasmesh" > "$T/bad.log" 2>&1; then
    fail "import succeeded with PANDASMESH_LIBRARY=$T/nowhere.so"
fi
grep -q "ImportError: pandasmesh: .*nowhere.so: no such file" "$T/bad.log" ||
    { cat "$T/bad.log"; fail "the ImportError does not name the file"; }

echo "test-python: a struct mirror that differs from the library's layout"
"$T/venv/bin/python" - <<'PYEOF' || fail "the struct layout check"
import ctypes as c, os
import pandasmesh as pm
from pandasmesh import _lib as L
lib = L.load()
assert L.layout_differences(lib) == [], L.layout_differences(lib)
assert "build: " in pm.build_info(), pm.build_info()
good, path = L.TrainOptions, pm.library_path()
class Bad(c.Structure):   # lr declared as a float, as a package of another version might
    _fields_ = [(n, c.c_float if n == "lr" else t) for n, t in good._fields_]
want = ("pandas_train_options.lr: offset %d, 8 bytes in the library; offset %d, 4 bytes here"
        % (good.lr.offset, good.lr.offset))
L.TrainOptions, L._lib = Bad, None
try:   # every candidate refused: the ImportError says why (unless another library matches)
    L.load()
    assert L.path() != path, "the package's library loaded with a wrong pandas_train_options"
except L.LayoutError:
    raise AssertionError("a LayoutError without $PANDASMESH_LIBRARY")
except ImportError as e:
    assert want in str(e), str(e)
L._lib = None
os.environ[L.ENV] = path
try:   # the one library named: a LayoutError listing the differences
    L.load()
    raise AssertionError("the library loaded with a wrong pandas_train_options")
except L.LayoutError as e:
    assert want in str(e) and want in e.differences and "pandas_train_options: " in str(e), str(e)
L.TrainOptions, L._lib = good, None
assert L.load() is not None and L.path() == path
print("test-python: ok: a wrong mirror is refused at load:", want)
PYEOF

echo "test-python: docs/python.md's example"
awk '/^## / {s = ($0 ~ /^## Example/)} s && /^```python/ {c = 1; next}
     c && /^```/ {c = 0; next} c {print}' "$ROOT/docs/python.md" > "$T/example.py"
[ -s "$T/example.py" ] || fail "no python block under '## Example' in docs/python.md"
ln -s "$ROOT/models" "$T/work/models"
if [ -d "$ROOT/../shared/data/mh_hand_xl" ]; then
    ln -s "$(cd "$ROOT/../shared" && pwd)" "$T/shared"
    "$T/venv/bin/python" "$T/example.py" | tee "$T/example.out" || fail "the example"
    "$T/venv/bin/python" - <<'PYEOF' || fail "the example's output"
import numpy as np, pandasmesh as pm
X = pm.Mesh.read("models/hand_template.ply")
Y = pm.Mesh.read("index_half.ply")
assert (Y.nv, Y.nf) == (X.nv, X.nf) and (Y.faces == X.faces).all()
d = np.linalg.norm(Y.vertices - X.vertices, axis=1)
inside = np.zeros(X.nv, bool)
inside[np.flatnonzero((X.vertices[:, 0] > 0.11) & (X.vertices[:, 2] > 0.012))] = True
print("test-python: index_half.ply moved %.4f m inside, %.5f m outside" % (d[inside].mean(), d[~inside].mean()))
assert d[inside].mean() > 0.01 and d[inside].mean() > 20 * d[~inside].mean()
PYEOF
else
    echo "test-python: skipped the example: no ../shared/data/mh_hand_xl beside the checkout"
fi

echo "test-python: PANDASMESH_NO_BUILD=1 + make install PREFIX=<venv>"
"$PY" -m venv --system-site-packages "$T/venv2"
PANDASMESH_NO_BUILD=1 "$T/venv2/bin/python" -m pip install --no-build-isolation --no-index \
    "$ROOT/python" > "$T/pip2.log" 2>&1 || { cat "$T/pip2.log"; fail "pip install (no build)"; }
"$T/venv2/bin/python" -c "import pandasmesh" > /dev/null 2>&1 && [ ! -e /usr/local/lib/libpandas.so.0 ] &&
    fail "a package without a library imported with nothing installed"
eval "make -s -C \"\$ROOT\" BUILD=\"\$BUILD\" PREFIX=\"\$T/venv2\" ${PN_MAKEVARS:-} install" \
    > "$T/install.log" 2>&1 ||
    { cat "$T/install.log"; fail "make install"; }
got=$("$T/venv2/bin/python" -c "import pandasmesh as pm; print(pm.library_path())")
[ "$got" = "$T/venv2/lib/libpandas.so.0" ] || fail "venv2 loaded $got, not the prefix's library"

echo "test-python: make demo builds the shared library"
make -s -n -C "$ROOT" BUILD="$T/demo-plan" demo 2>/dev/null | grep -q -- "-shared .*libpandas.so" ||
    fail "make demo does not build libpandas.so"
rm -rf "$T"
echo "test-python: all passed"
