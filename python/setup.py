"""python/setup.py — builds libpandas.so with the checkout's Makefile and ships it in the package.

pyproject.toml holds the metadata; this file adds what it cannot say: the version from
include/pandas.h, and a build_py step that runs `make shared` in the repository root (the folder
above this one) and copies BUILD/libpandas.so.VERSION into the package as libpandas.so.0, so
that the installed package works from anywhere.  Environment:
    PANDASMESH_NO_BUILD=1   ship no library (the package then finds an installed one: $PANDASMESH_LIBRARY,
                            the install prefixes, ldconfig; docs/python.md)
    PANDASMESH_LIBRARY=F    ship the file F instead of building
    PANDASMESH_MAKE_JOBS=N  make -jN (default 2)
"""
import os
import re
import shutil
import subprocess
import sys

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.dist import Distribution

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
HEADER = os.path.join(ROOT, "include", "pandas.h")


def version():
    """PANDAS_VERSION_STRING of include/pandas.h (the package's version follows the library's)."""
    try:
        with open(HEADER) as f:
            m = re.search(r'#define PANDAS_VERSION_STRING "([^"]+)"', f.read())
        if m:
            return m.group(1)
    except OSError:
        pass
    init = os.path.join(HERE, "pandasmesh", "__init__.py")
    with open(init) as f:
        return re.search(r'__version__ = "([^"]+)"', f.read()).group(1)


def built_library():
    """The library file to ship: $PANDASMESH_LIBRARY, else the checkout's, built by `make`."""
    given = os.environ.get("PANDASMESH_LIBRARY")
    if given:
        if not os.path.isfile(given):
            sys.exit("pandasmesh: PANDASMESH_LIBRARY=%s: no such file" % given)
        return given
    if not os.path.isfile(os.path.join(ROOT, "Makefile")) or not os.path.isfile(HEADER):
        sys.exit("pandasmesh: %s is not a PaNDaS checkout (no Makefile, include/pandas.h): set "
                 "PANDASMESH_LIBRARY to a libpandas.so, or PANDASMESH_NO_BUILD=1 to use an "
                 "installed one" % ROOT)
    jobs = os.environ.get("PANDASMESH_MAKE_JOBS", "2")
    cmd = ["make", "-C", ROOT, "-j" + jobs, "shared"]
    print("pandasmesh: " + " ".join(cmd), flush=True)
    if subprocess.call(cmd) != 0:
        sys.exit("pandasmesh: `%s` failed (see above); PANDASMESH_NO_BUILD=1 installs the package "
                 "without a library of its own" % " ".join(cmd))
    path = os.path.join(ROOT, "build", "libpandas.so.%s" % version())
    if not os.path.isfile(path):
        sys.exit("pandasmesh: make succeeded but %s is missing" % path)
    return path


class BuildWithLibrary(build_py):
    """build_py, then the shared library copied into the built package as libpandas.so.0."""

    def run(self):
        build_py.run(self)
        if os.environ.get("PANDASMESH_NO_BUILD") == "1":
            print("pandasmesh: PANDASMESH_NO_BUILD=1: no library shipped", flush=True)
            return
        dest = os.path.join(self.build_lib, "pandasmesh", "libpandas.so.0")
        src = built_library()
        # debug info left out (as `make blender-addon` does); a plain copy without binutils
        if shutil.which("strip") is None or subprocess.call(
                ["strip", "--strip-debug", "-o", dest, src]) != 0:
            shutil.copyfile(src, dest)
        os.chmod(dest, 0o755)


class BinaryDistribution(Distribution):
    """A wheel for this platform (it holds a shared library), not a pure-Python one."""

    def has_ext_modules(self):
        return os.environ.get("PANDASMESH_NO_BUILD") != "1"


setup(version=version(), cmdclass={"build_py": BuildWithLibrary}, distclass=BinaryDistribution)
