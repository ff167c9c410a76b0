#!/usr/bin/python3
"""tools/claims-numbers.py — the paper's qualitative claims (robustness to remeshing, mixing,
statistics) as numbers, with the shipped models on the held-out subjects, through the `pandas`
commands a user runs, each beside the obvious alternative:

  1. remeshing: each held-out subject's template is re-triangulated twice by this script
     (a "remesh" at about 1.25x its vertices and a "decimation" at about 0.5x; see
     `retriangulate`), and the same triangulation is carried to every pose by the same
     barycentric map, so every remeshed vertex has an exact correspondence on the registered
     posed mesh.  For a set of poses Y:
       (a) remeshed source:  `pandas deform --source X' --target Y` against W Y (the true
           pose at the remeshed vertices), beside the registered result resampled on the
           same points (W D(X -> Y)) and the identity (X');
       (b) unregistered target: `pandas deform --source X --target Y'` (Y' = W Y, another
           triangulation) against Y, beside D(X -> Y) and the identity (X);
       (c) both unregistered: `pandas deform --source X' --target Y'` against W Y;
     with, for each, the signs of the first eigenvectors (k = 1..3, those of the spectral code)
     of the meshes the code compares, against the template's, and a diagnostic rerun in which
     every mesh is encoded with the template's signs (its cached operator bundle copied with
     those eigenvectors turned over; not a user path).
  2. mixing: `pandas mix` of part-only poses (and of full poses) on their masks against the
     pose with all those parts: on the hands `three`, `rock`, `point`, which are on disk
     (their fingers take the fist's angles, their thumb the fist's thumb, so they are the mix
     of `*-flex` poses with the fist's thumb); elsewhere the additive truth X + sum_k (P_k - X),
     exact for the data's linear blend skinning when the parts' joint sets are disjoint and
     their parents stay at rest (checked on the hands against the on-disk truths).  Beside
     copying each pose's vertices inside its mask, and the identity (X).
  3. statistics: `pandas stats` mean of a subject's 30 random poses (mean.ply = the decoded
     mean code) against the vertex-wise mean of the true meshes, beside the template X; and
     the mean of {X, Y} against the true half-way frame Y-t050 beside the vertex mean.

    tools/claims-numbers.py [--set hand|body|all] [--data DIR] [--work DIR] [--json OUT]

Errors: reconstructions (1, 3) are per-vertex MSE on shapes centred at their vertex centroid
(m^2, as `pandas eval`), with the un-centred mean vertex distance (m) beside it in the JSON;
mixing (2) is the mean Euclidean vertex distance (m), un-centred, inside the union of the
masks (vertices all of whose faces are in it) and outside (no face in it), as
`pandas partial --report`.  Needs numpy and build/pandas, build/libpandas.so (python/pandasmesh,
for reading and writing meshes only).  Deterministic; writes only under --work (the default
operator cache is only read by this script; the pandas commands on registered meshes use it as
usual)."""
import argparse
import heapq
import json
import math
import os
import shlex
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, ".."))
sys.path.insert(0, os.path.join(ROOT, "python"))
import pandasmesh as pm  # noqa: E402

PANDAS = os.path.join(ROOT, "build", "pandas")

# remeshing poses, mixes (name, [(pose, mask)], truth: a pose name or None = additive), the
# additive check (truth, [(part-only pose, mask)], full pose giving the remaining part, mask)
SETS = {
    "hand": dict(folder="mh_hand_xl", model="hand", subjects=["h27", "h28", "h29", "h30"],
                 remesh_poses=["fist", "rnd000", "rnd001"],
                 mixes=[("three", [("pinky-flex", "pinky"), ("fist", "thumb")], "three"),
                        ("rock", [("middle-flex", "middle"), ("ring-flex", "ring"), ("fist", "thumb")],
                         "rock"),
                        ("point", [("middle-flex", "middle"), ("ring-flex", "ring"),
                                   ("pinky-flex", "pinky"), ("fist", "thumb")], "point"),
                        ("index+pinky", [("index-flex", "index"), ("pinky-flex", "pinky")], None),
                        ("thumb+index", [("thumb-flex", "thumb"), ("index-flex", "index")], None)],
                 sequences=["fist"]),
    "body": dict(folder="mh_body_xl", model="body", subjects=["b15", "b16", "b17", "b18"],
                 remesh_poses=["fly01", "rnd000", "rnd001"],
                 mixes=[("larm+rarm", [("fly01-larmonly", "larm"), ("standing05-rarmonly", "rarm")], None),
                        ("arms+legs", [("fight01-armsonly", "arms"), ("run01-legsonly", "legs")], None),
                        ("arms+legs 2", [("benchmark-armsonly", "arms"), ("sit01-legsonly", "legs")], None),
                        ("larm+rarm, full poses", [("fly01", "larm"), ("standing05", "rarm")],
                         ("fly01-larmonly", "standing05-rarmonly")),
                        ("arms+legs, full poses", [("fight01", "arms"), ("run01", "legs")],
                         ("fight01-armsonly", "run01-legsonly")),
                        ("arms+legs 2, full poses", [("benchmark", "arms"), ("sit01", "legs")],
                         ("benchmark-armsonly", "sit01-legsonly"))],
                 sequences=["fight01", "run01"]),
}
LEVELS = [("remesh", 1.25), ("decimate", 0.5)]
COMMANDS = []   # every pandas command line run, in order
OWN_CACHE = [None]   # this script's operator cache (the re-triangulated meshes)


def run(args):
    """Runs `pandas ARGS` (quiet where the command has --quiet); exits with its stderr when it
    fails."""
    cmd = [PANDAS] + args + ([] if args[0] == "info" else ["--quiet"])
    COMMANDS.append(cmd)
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"claims-numbers: command failed ({p.returncode}): {shlex.join(cmd)}\n{p.stderr}")
    return p.stdout


def read(path):
    m = pm.Mesh.read(path)
    return m.vertices, m.faces


def write(path, V, F):
    pm.Mesh(V, F).write(path)


def centred_mse(a, b):
    """Per-vertex MSE of two (n, 3) arrays after centring each at its vertex centroid."""
    d = (a - a.mean(0)) - (b - b.mean(0))
    return float((d * d).sum(1).mean())


def mean_dist(a, b):
    return float(np.linalg.norm(a - b, axis=1).mean())


# ---------------------------------------------------------------- re-triangulation
def _edges(F):
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), 1)
    return np.unique(E, axis=0)


def _subdivide(V, F, rng):
    """1-to-4 split with each edge cut at t ~ U(0.3, 0.7): vertices, faces, and the map
    W (rows: two original vertex indices and their weights) of every new vertex."""
    E = _edges(F)
    t = rng.uniform(0.3, 0.7, len(E))
    nv = len(V)
    key = {(int(a), int(b)): nv + i for i, (a, b) in enumerate(E)}
    Vn = np.concatenate([V, (1 - t)[:, None] * V[E[:, 0]] + t[:, None] * V[E[:, 1]]])
    wi = np.concatenate([np.stack([np.arange(nv)] * 2, 1), E])
    ww = np.concatenate([np.stack([np.ones(nv), np.zeros(nv)], 1), np.stack([1 - t, t], 1)])
    mid = lambda a, b: key[(min(a, b), max(a, b))]  # noqa: E731
    Fn = []
    for i, j, k in F.tolist():
        a, b, c = mid(i, j), mid(j, k), mid(k, i)
        Fn += [(i, a, c), (j, b, a), (k, c, b), (a, b, c)]
    return Vn, np.array(Fn, np.int64), wi, ww


def _min_angle(P):
    """Smallest angle (radians) of the triangles P (n, 3, 3)."""
    out = np.full(len(P), np.pi)
    for k in range(3):
        u = P[:, (k + 1) % 3] - P[:, k]
        v = P[:, (k + 2) % 3] - P[:, k]
        c = (u * v).sum(1) / np.maximum(np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1), 1e-300)
        out = np.minimum(out, np.arccos(np.clip(c, -1, 1)))
    return out


COS40 = math.cos(math.radians(40))


def _sub(p, q):
    return (p[0] - q[0], p[1] - q[1], p[2] - q[2])


def _tri_normal(a, b, c):
    u, v = _sub(b, a), _sub(c, a)
    n = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    ln = math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) or 1e-300
    return (n[0] / ln, n[1] / ln, n[2] / ln)


def _tri_min_angle(a, b, c):
    """Smallest angle (radians) of one triangle (three 3-tuples); 0 when degenerate."""
    out = math.pi
    for p, q, r in ((a, b, c), (b, c, a), (c, a, b)):
        u, v = _sub(q, p), _sub(r, p)
        lu = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
        lv = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if lu * lv == 0:
            return 0.0
        cs = (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) / (lu * lv)
        out = min(out, math.acos(max(-1.0, min(1.0, cs))))
    return out


class _Collapser:
    """Half-edge collapses u -> v (u removed, v keeps its position), shortest edge first, kept
    only when the link condition holds, the boundary stays the boundary, no face turns by more
    than 40 degrees and no new angle is below min(12 degrees, the smallest angle it replaces)."""

    def __init__(self, V, F):
        self.V, self.F = V, [list(f) for f in F.tolist()]
        self.P = [tuple(p) for p in V.tolist()]
        self.alive_f = [True] * len(F)
        self.alive_v = [True] * len(V)
        self.vf = [set() for _ in range(len(V))]
        for fi, f in enumerate(self.F):
            for v in f:
                self.vf[v].add(fi)
        # boundary vertices stay boundary and interior ones interior under the allowed collapses
        E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), 1)
        ue, cnt = np.unique(E, axis=0, return_counts=True)
        self.bvert = np.zeros(len(V), bool)
        self.bvert[ue[cnt == 1].ravel()] = True

    def nbrs(self, v):
        s = set()
        for fi in self.vf[v]:
            s.update(self.F[fi])
        s.discard(v)
        return s

    def quality(self, u, v):
        """None when u -> v is not allowed, else the smallest angle of the changed faces."""
        ef = self.vf[u] & self.vf[v]
        if not ef:
            return None
        bu, bv = self.bvert[u], self.bvert[v]
        if bu and (not bv or len(ef) != 1):
            return None
        third = set()
        for fi in ef:
            third.update(self.F[fi])
        third -= {u, v}
        if self.nbrs(u) & self.nbrs(v) != third:
            return None
        ch = [fi for fi in self.vf[u] if fi not in ef]
        if not ch:
            return None
        P = self.P
        worst_old, worst_new = math.pi, math.pi
        for fi in ch:
            f = self.F[fi]
            a, b, c = (P[w] for w in f)
            a2, b2, c2 = (P[v] if w == u else P[w] for w in f)
            n0, n1 = _tri_normal(a, b, c), _tri_normal(a2, b2, c2)
            if n0[0] * n1[0] + n0[1] * n1[1] + n0[2] * n1[2] < COS40:
                return None
            worst_old = min(worst_old, _tri_min_angle(a, b, c))
            worst_new = min(worst_new, _tri_min_angle(a2, b2, c2))
        if worst_new < min(math.radians(12), worst_old):
            return None
        return worst_new

    def collapse(self, u, v):
        for fi in list(self.vf[u] & self.vf[v]):
            self.alive_f[fi] = False
            for w in self.F[fi]:
                self.vf[w].discard(fi)
        for fi in list(self.vf[u]):
            self.F[fi] = [v if w == u else w for w in self.F[fi]]
            self.vf[v].add(fi)
        self.vf[u] = set()
        self.alive_v[u] = False

    def run(self, target):
        count = len(self.V)
        for _ in range(4):                 # passes: an edge refused once may pass later
            heap = []
            for fi, f in enumerate(self.F):
                if self.alive_f[fi]:
                    for k in range(3):
                        a, b = sorted((f[k], f[(k + 1) % 3]))
                        heap.append((float(np.linalg.norm(self.V[a] - self.V[b])), a, b))
            heap = sorted(set(heap))
            heapq.heapify(heap)
            done = 0
            while heap and count > target:
                _, a, b = heapq.heappop(heap)
                if not (self.alive_v[a] and self.alive_v[b]):
                    continue
                qs = [(q, u, v) for u, v in ((a, b), (b, a)) if (q := self.quality(u, v)) is not None]
                if not qs:
                    continue
                _, u, v = max(qs)
                fresh = self.nbrs(u) - self.nbrs(v) - {v}
                self.collapse(u, v)
                count -= 1
                done += 1
                for w in fresh:
                    x, y = sorted((v, w))
                    heapq.heappush(heap, (float(np.linalg.norm(self.V[x] - self.V[y])), x, y))
            if count <= target or done == 0:
                break
        keep = np.nonzero(self.alive_v)[0]
        remap = -np.ones(len(self.V), np.int64)
        remap[keep] = np.arange(len(keep))
        F = np.array([self.F[fi] for fi in range(len(self.F)) if self.alive_f[fi]], np.int64)
        return keep, remap[F]


def retriangulate(V, F, factor, seed):
    """Another triangulation of the surface (V, F) with about factor x its vertices: a 1-to-4
    split (edges cut at random t in [0.3, 0.7]), then half-edge collapses down to the count.
    Every vertex that remains is an original vertex or a point on an original edge, so
    W (n', nv) maps any pose of (V, F) to this triangulation exactly: returns the vertices,
    faces, W's (n', 2) indices and (n', 2) weights, and how many vertices are original."""
    rng = np.random.default_rng(seed)
    Vs, Fs, wi, ww = _subdivide(V, F, rng)
    keep, Fk = _Collapser(Vs, Fs).run(int(round(factor * len(V))))
    wi, ww = wi[keep], ww[keep]
    return Vs[keep], Fk, wi, ww, int((keep < len(V)).sum())


def apply_map(wi, ww, Y):
    return ww[:, :1] * Y[wi[:, 0]] + ww[:, 1:] * Y[wi[:, 1]]


def mesh_check(V, F):
    """Counts a user would check: boundary edges, non-manifold edges, Euler characteristic,
    smallest angle (degrees)."""
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), 1)
    _, cnt = np.unique(E, axis=0, return_counts=True)
    return dict(nv=len(V), nf=len(F), boundary_edges=int((cnt == 1).sum()),
                nonmanifold_edges=int((cnt > 2).sum()), euler=int(len(V) - len(cnt) + len(F)),
                min_angle_deg=float(np.degrees(_min_angle(V[F]).min())))


def _fnv1a64(b, h=0xcbf29ce484222325):
    for x in b:
        h = ((h ^ x) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


def ops_key(V, F, k_eig, poisson):
    """The operator cache key `pandas` gives a mesh (docs/formats.md, "Operator cache files":
    FNV-1a 64 of the mesh and the default options; poisson = 1 for a source, 0 for a target)."""
    h = _fnv1a64(b"pandas-ops")
    h = _fnv1a64(np.array([1], "<u4").tobytes(), h)
    h = _fnv1a64(np.array([len(V), len(F)], "<i4").tobytes(), h)
    h = _fnv1a64(np.ascontiguousarray(V, "<f8").tobytes(), h)
    h = _fnv1a64(np.ascontiguousarray(F, "<i4").tobytes(), h)
    h = _fnv1a64(np.array([k_eig, 0, poisson], "<i4").tobytes(), h)
    return _fnv1a64(np.array([1e-8, 1e-5, 1e-8], "<f8").tobytes(), h)


def _ops_file(mesh, cache, k_eig, poisson):
    """An operator bundle of MESH as `pandas` caches it, looked up by its key (poisson 1: as a
    source, 0: as a target; the payload does not depend on the flag) in the folder cache (None:
    the default one, only read) and then in this script's own cache, where `pandas info ops`
    builds it when it is in neither.  Returns the bytes and the byte offsets of the mass and the
    eigenvectors (layout: docs/formats.md, "Operator cache files")."""
    V, F = read(mesh)
    default = os.environ.get("PANDAS_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "pandas", "ops")
    found = None
    for d in (cache or default, OWN_CACHE[0]):
        for pz in (poisson, 1 - poisson):
            path = os.path.join(d, f"{ops_key(V, F, k_eig, pz):016x}.pnops")
            if found is None and os.path.isfile(path):
                found = path
    if found is None:
        found = json.loads(run(["info", "ops", mesh, "--k-eig", str(k_eig), "--json", "--cache",
                                OWN_CACHE[0]]))["cache_file"]
    with open(found, "rb") as f:
        b = f.read()
    nv, _, K = (int(v) for v in np.frombuffer(b, "<i4", 3, 40))
    om = 64 + 3 * 8 + 4 * 4 + 8 + 8 + 2 * 8 + nv * 3 * 8 + nv * 9 * 8
    nnz = int(np.frombuffer(b, "<u8", 1, om + nv * 8)[0])
    oe = om + nv * 8 + 8 + (nv + 1) * 8 + nnz * 4 + nnz * 8 + K * 8
    return ops_key(V, F, k_eig, poisson), b, nv, K, om, oe


def spectral_basis(mesh, cache, k_eig, s=4):
    """Mass (nv,) and the first s eigenvectors (nv, s) of MESH's operator bundle."""
    _, b, nv, K, om, oe = _ops_file(mesh, cache, k_eig, 1)
    return np.frombuffer(b, "<f8", nv, om), np.frombuffer(b, "<f8", nv * K, oe).reshape(nv, K)[:, :s]


def sign_agreement(c, mesh, cache, ref, wmap=None):
    """The first eigenvectors k = 1..3 of MESH (its own sign rule, as `pandas` encodes a target
    whose vertex count differs from the source's) against those of the registered template REF:
    <phi_k(MESH), W phi_k(REF)>_M (W = the re-triangulation map, or none for a registered mesh):
    +1 = the same eigenvector with the same sign, -1 = flipped (the spectral code then sees
    another basis), near 0 = another eigenvector."""
    m, P = spectral_basis(mesh, cache, c.k_eig)
    _, Q = spectral_basis(ref, None, c.k_eig)
    if wmap is not None:
        Q = apply_map(wmap[0], wmap[1], Q)
    Q = Q / np.sqrt((m[:, None] * Q * Q).sum(0))
    return [float((m * P[:, k] * Q[:, k]).sum()) for k in (1, 2, 3)]


def oracle_copy(c, mesh, cache, signs, dst, poisson):
    """Diagnostic, not a user path: writes MESH's operator bundle (as a source: poisson 1, as a
    target: 0) into the folder dst with the eigenvectors k = 1..3 whose agreement `signs` with
    the template's is negative turned over (header key, flags and checksum redone), so that
    `pandas --cache dst` encodes MESH with the template's signs (what a correspondence-aware
    sign rule would give).  Returns how many were turned."""
    key, b, nv, K, _, oe = _ops_file(mesh, cache, c.k_eig, poisson)
    flip = [k + 1 for k, v in enumerate(signs) if v < 0]
    E = np.frombuffer(b, "<f8", nv * K, oe).reshape(nv, K).copy()
    E[:, flip] *= -1
    buf = bytearray(b)
    buf[oe:oe + E.nbytes] = E.astype("<f8").tobytes()
    buf[16:24] = key.to_bytes(8, "little")
    buf[52:56] = (int.from_bytes(b[52:56], "little") & ~1 | poisson).to_bytes(4, "little")
    buf[32:40] = _fnv1a64(memoryview(buf)[64:]).to_bytes(8, "little")
    os.makedirs(dst, exist_ok=True)
    with open(os.path.join(dst, f"{key:016x}.pnops"), "wb") as f:
        f.write(buf)
    return len(flip)


# ---------------------------------------------------------------- the three parts
class Ctx:
    def __init__(self, a, name):
        self.cfg = SETS[name]
        self.name = name
        self.d = os.path.join(a.data, self.cfg["folder"])
        self.work = os.path.join(a.work, name)
        self.cache = os.path.join(a.work, "cache")      # operators of the re-triangulated meshes
        OWN_CACHE[0] = self.cache
        os.makedirs(self.work, exist_ok=True)
        self.model = self.cfg["model"]
        self.k_eig = pm.Model(os.path.join(ROOT, "models", self.model + ".safetensors")).k_eig

    def tpl(self, s):
        return os.path.join(self.d, "templates", f"{s}_rest.ply")

    def pose(self, s, p):
        return os.path.join(self.d, "poses", f"{s}_{p}.ply")

    def mask(self, m):
        return os.path.join(self.d, "masks", f"{m}.npy")

    def out(self, *parts):
        p = os.path.join(self.work, *parts)
        os.makedirs(os.path.dirname(p), exist_ok=True)
        return p

    def deform(self, src, tgt, out, cache=None):
        args = ["deform", "--model", self.model, "--source", src, "--target", tgt, "--out", out,
                "--no-colors"]
        if cache:
            args += ["--cache", cache]
        run(args)
        return read(out)[0]


def flips(r, xs):
    """How many of the eigenvectors k = 1..3 differ in sign from the template's (the
    convention the model was trained in: registered targets are aligned to their template) in
    the meshes each code compares: (a) Y and X', (b) Y', (c) X' (Y' is aligned to X' by vertex
    index)."""
    ys, yr = r["signs_y"], r["signs_yr"]
    return dict(flips_a=sum(u < 0 or v < 0 for u, v in zip(ys, xs)), flips_b=sum(u < 0 for u in yr),
                flips_c=sum(u < 0 for u in xs))


def remeshing(c):
    rows, meshes = [], []
    oracle = os.path.join(c.work, "cache-oracle")
    for s in c.cfg["subjects"]:
        X, F = read(c.tpl(s))
        oracle_copy(c, c.tpl(s), None, [1, 1, 1], oracle, 1)      # the source X as it is
        lv = {}
        for li, (lname, factor) in enumerate(LEVELS):
            Vr, Fr, wi, ww, n_orig = retriangulate(X, F, factor, seed=1000 * li + int(s[1:]))
            path = c.out("remesh", s, f"{lname}_rest.ply")
            write(path, Vr, Fr)
            info = json.loads(run(["info", "mesh", path, "--json"]))[0]
            meshes.append(dict(subject=s, level=lname, original_vertices=n_orig,
                               pandas_info={k: info.get(k) for k in ("vertices", "faces", "components", "boundary_loops",
                                                                      "euler", "genus", "manifold", "oriented")},
                               signs=sign_agreement(c, path, c.cache, c.tpl(s), (wi, ww)),
                               **mesh_check(Vr, Fr)))
            oracle_copy(c, path, c.cache, meshes[-1]["signs"], oracle, 1)
            lv[lname] = (path, Fr, wi, ww, meshes[-1]["signs"])
        for p in c.cfg["remesh_poses"]:
            Y = read(c.pose(s, p))[0]
            D = c.deform(c.tpl(s), c.pose(s, p), c.out("remesh", s, f"reg_{p}.ply"))
            ys = sign_agreement(c, c.pose(s, p), None, c.tpl(s))
            oracle_copy(c, c.pose(s, p), c.cache, ys, oracle, 0)
            base = dict(subject=s, pose=p, reg=centred_mse(D, Y), reg_dist=mean_dist(D, Y),
                        identity=centred_mse(X, Y), signs_y=ys)
            for lname, (xr, Fr, wi, ww, xs) in lv.items():
                Yr = apply_map(wi, ww, Y)
                yr = c.out("remesh", s, f"{lname}_{p}.ply")
                write(yr, Yr, Fr)
                o = lambda case: c.out("remesh", s, f"{lname}_{case}_{p}.ply")  # noqa: E731
                r = dict(base, level=lname, reg_on_remesh=centred_mse(apply_map(wi, ww, D), Yr),
                         identity_on_remesh=centred_mse(apply_map(wi, ww, X), Yr))
                r["a"] = centred_mse(c.deform(xr, c.pose(s, p), o("a"), c.cache), Yr)
                r["b"] = centred_mse(Db := c.deform(c.tpl(s), yr, o("b"), c.cache), Y)
                r["b_vs_reg"] = centred_mse(Db, D)
                r["c"] = centred_mse(c.deform(xr, yr, o("c"), c.cache), Yr)
                r["signs_yr"] = sign_agreement(c, yr, c.cache, c.tpl(s), (wi, ww))
                # eigenvector signs unlike the template's, among the meshes each code compares
                r.update(flips(r, xs))
                # the same with every mesh encoded in the template's signs (diagnostic)
                oracle_copy(c, yr, c.cache, r["signs_yr"], oracle, 0)
                r["a_oracle"] = (centred_mse(c.deform(xr, c.pose(s, p), o("a-oracle"), oracle), Yr)
                                 if r["flips_a"] else r["a"])
                r["b_oracle"] = (centred_mse(c.deform(c.tpl(s), yr, o("b-oracle"), oracle), Y)
                                 if r["flips_b"] else r["b"])
                r["c_oracle"] = (centred_mse(c.deform(xr, yr, o("c-oracle"), oracle), Yr)
                                 if r["flips_c"] else r["c"])
                rows.append(r)
    return rows, meshes


def inside_outside(F, face_in):
    nv = int(F.max()) + 1
    cnt = np.zeros(nv)
    hit = np.zeros(nv)
    np.add.at(cnt, F.ravel(), 1)
    np.add.at(hit, F.ravel(), np.repeat(face_in.astype(float), 3))
    return (hit == cnt) & (cnt > 0), hit == 0


def additive_check(c):
    """Hands: the on-disk multi-part poses against the additive construction from part-only
    poses (the fist's thumb part = fist - X - sum of the four *-flex displacements): the
    largest vertex distance, per truth, over the subjects."""
    if c.name != "hand":
        return []
    out = []
    for s in c.cfg["subjects"]:
        X = read(c.tpl(s))[0]
        d = {p: read(c.pose(s, p))[0] - X for p in
             ("fist", "index-flex", "middle-flex", "ring-flex", "pinky-flex", "three", "rock", "point")}
        thumb = d["fist"] - d["index-flex"] - d["middle-flex"] - d["ring-flex"] - d["pinky-flex"]
        for truth, parts in (("three", ["pinky-flex"]), ("rock", ["middle-flex", "ring-flex"]),
                             ("point", ["middle-flex", "ring-flex", "pinky-flex"])):
            built = thumb + sum(d[p] for p in parts)
            out.append(dict(subject=s, truth=truth, max_dist=float(np.linalg.norm(built - d[truth], axis=1).max()),
                            motion=float(np.linalg.norm(d[truth], axis=1).max())))
    return out


def mixing(c):
    rows = []
    for s in c.cfg["subjects"]:
        X, F = read(c.tpl(s))
        for name, parts, truth in c.cfg["mixes"]:
            if isinstance(truth, str):
                T = read(c.pose(s, truth))[0]
                kind = "on disk"
            else:
                src = truth if truth else [p for p, _ in parts]
                T = X + sum(read(c.pose(s, p))[0] - X for p in src)
                kind = "additive"
            args = ["mix", "--model", c.model, "--source", c.tpl(s), "--no-colors"]
            union = np.zeros(len(F), bool)
            copy = X.copy()
            for p, m in parts:
                args += ["--pose", c.pose(s, p), "--mask", c.mask(m)]
                faces = np.load(c.mask(m))
                union[faces] = True
                touch = np.unique(F[faces].ravel())
                copy[touch] = read(c.pose(s, p))[0][touch]
            out = c.out("mix", s, name.replace(" ", "").replace(",", "_") + ".ply")
            run(args + ["--out", out])
            M = read(out)[0]
            inside, outside = inside_outside(F, union)
            row = dict(subject=s, mix=name, truth=kind, parts=[f"{p}[{m}]" for p, m in parts],
                       motion=float(np.linalg.norm(T - X, axis=1)[inside].mean()),
                       motion_out=float(np.linalg.norm(T - X, axis=1)[outside].mean()))
            for k, V in (("mix", M), ("copy", copy), ("identity", X)):
                e = np.linalg.norm(V - T, axis=1)
                row[k + "_in"] = float(e[inside].mean())
                row[k + "_out"] = float(e[outside].mean())
            rows.append(row)
    return rows


def edge_strain(V, X, E):
    """Mean |l / l_X - 1| over the edges E: how far V is from an articulation of X (a posed
    mesh of the data set bends at the joints and keeps most edge lengths)."""
    return float(np.abs(np.linalg.norm(V[E[:, 0]] - V[E[:, 1]], axis=1) /
                        np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1) - 1).mean())


def statistics(c):
    rows = []
    for s in c.cfg["subjects"]:
        X, F = read(c.tpl(s))
        E = _edges(F)
        poses = [c.pose(s, f"rnd{i:03d}") for i in range(30)]
        od = c.out("stats", s, "rnd")
        run(["stats", "--model", c.model, "--source", c.tpl(s), "--out", od, "--modes", "1",
             "--samples", "1"] + poses)
        Mn = read(os.path.join(od, "mean.ply"))[0]
        Ts = [read(p)[0] for p in poses]
        Tm = np.mean(Ts, 0)
        rows.append(dict(subject=s, what="30 random poses", reference="vertex mean of the true meshes",
                         model=centred_mse(Mn, Tm), model_dist=mean_dist(Mn, Tm),
                         identity=centred_mse(X, Tm), identity_dist=mean_dist(X, Tm),
                         strain_model=edge_strain(Mn, X, E), strain_vertex_mean=edge_strain(Tm, X, E),
                         strain_poses=float(np.mean([edge_strain(T, X, E) for T in Ts]))))
        for q in c.cfg["sequences"]:
            od = c.out("stats", s, q)
            run(["stats", "--model", c.model, "--source", c.tpl(s), "--out", od, "--modes", "1",
                 "--samples", "1", c.tpl(s), c.pose(s, q)])
            Mn = read(os.path.join(od, "mean.ply"))[0]
            Y = read(c.pose(s, q))[0]
            H = read(c.pose(s, f"{q}-t050"))[0]
            lin = 0.5 * (X + Y)
            rows.append(dict(subject=s, what=f"{{rest, {q}}}", reference=f"true half-way frame {q}-t050",
                             model=centred_mse(Mn, H), model_dist=mean_dist(Mn, H),
                             identity=centred_mse(X, H), identity_dist=mean_dist(X, H),
                             vertex_mean=centred_mse(lin, H), vertex_mean_dist=mean_dist(lin, H),
                             strain_model=edge_strain(Mn, X, E), strain_vertex_mean=edge_strain(lin, X, E),
                             strain_poses=edge_strain(H, X, E)))
    return rows


# ---------------------------------------------------------------- report
def avg(rows, k):
    return float(np.mean([r[k] for r in rows]))


def report(name, R):
    o = [f"## {name}", ""]
    o.append("### Remeshing (per-vertex MSE on centred shapes, m²; mean over subjects × poses)")
    o.append("")
    o.append("| triangulation | vertices (of which original) | min angle | "
             "(a) remeshed source X'→Y | registered X→Y on the same points | identity X' | (a) ÷ identity | (a) ÷ registered | "
             "(b) X→Y' unregistered target | X→Y | identity X | (b) ÷ identity | (b) ÷ registered | "
             "(c) X'→Y' | (c) ÷ identity | (c) ÷ registered |")
    o.append("|---|---|---|" + "---|" * 13)
    for lname, _ in LEVELS:
        rr = [r for r in R["remesh"] if r["level"] == lname]
        mm = [m for m in R["meshes"] if m["level"] == lname]
        a, ra, ia = avg(rr, "a"), avg(rr, "reg_on_remesh"), avg(rr, "identity_on_remesh")
        b, rb, ib = avg(rr, "b"), avg(rr, "reg"), avg(rr, "identity")
        cc = avg(rr, "c")
        o.append(f"| {lname} | {min(m['nv'] for m in mm)}–{max(m['nv'] for m in mm)} "
                 f"({min(m['original_vertices'] for m in mm)}–{max(m['original_vertices'] for m in mm)}) | "
                 f"{min(m['min_angle_deg'] for m in mm):.1f}° | "
                 f"{a:.2e} | {ra:.2e} | {ia:.2e} | {a / ia:.3f} | **{a / ra:.2f}** | "
                 f"{b:.2e} | {rb:.2e} | {ib:.2e} | {b / ib:.3f} | **{b / rb:.2f}** | "
                 f"{cc:.2e} | {cc / ia:.3f} | **{cc / ra:.2f}** |")
    o.append("")
    o.append("Per pose, ratio to the registered result ((a) / (b) / (c)), over the subjects:")
    o.append("")
    o.append("| pose | " + " | ".join(l for l, _ in LEVELS) + " |")
    o.append("|---|" + "---|" * len(LEVELS))
    poses = sorted({r["pose"] for r in R["remesh"]}, key=[r["pose"] for r in R["remesh"]].index)
    for p in poses:
        cells = []
        for lname, _ in LEVELS:
            rr = [r for r in R["remesh"] if r["level"] == lname and r["pose"] == p]
            cells.append(f"{avg(rr, 'a') / avg(rr, 'reg_on_remesh'):.2f} / "
                         f"{avg(rr, 'b') / avg(rr, 'reg'):.2f} / {avg(rr, 'c') / avg(rr, 'reg_on_remesh'):.2f}")
        o.append(f"| {p} | " + " | ".join(cells) + " |")
    rr = R["remesh"]
    o.append("")
    xs = [v for m in R["meshes"] for v in m["signs"]]
    yss = list({(r["subject"], r["pose"]): r["signs_y"] for r in R["remesh"]}.values())
    o.append(f"By eigenvector signs (k = 1..3, used by the spectral code): a target whose vertex count differs "
             f"from the source's keeps its own sign rule, while the model was trained with every target's signs "
             f"aligned to its template's; a case counts as \"a sign differs\" when a mesh its code compares has "
             f"a sign unlike the template's: (a) Y or X', (b) Y', (c) X' (Y' is aligned to X' by vertex index). "
             f"{sum(v < 0 for v in xs)} of the {len(xs)} signs of the re-triangulated templates X' differ from X's; "
             f"under its own rule, {sum(any(v < 0 for v in ys) for ys in yss)} of the {len(yss)} registered poses Y "
             f"have a sign unlike their template's (what pandas aligns away for a registered target). "
             f"Last column: every mesh encoded with the template's signs (its eigenvectors k = 1..3 turned "
             f"where ⟨φ_k, W φ_k(X)⟩ < 0, written into a separate operator cache: a diagnostic of what a "
             f"correspondence-free sign rule would have to achieve, not a user path).")
    o.append("")
    o.append("| case | triangulation | no sign differs: cases, mean ratio to registered | a sign differs: cases, "
             "mean ratio | all, as run | all, template's signs |")
    o.append("|---|---|---|---|---|---|")
    xsign = {(m["subject"], m["level"]): m["signs"] for m in R["meshes"]}
    for key, den in (("a", "reg_on_remesh"), ("b", "reg"), ("c", "reg_on_remesh")):
        for lname, _ in LEVELS:
            rl = [dict(r, **flips(r, xsign[(r["subject"], lname)])) for r in rr if r["level"] == lname]
            ok = [r[key] / r[den] for r in rl if r["flips_" + key] == 0]
            bad = [r[key] / r[den] for r in rl if r["flips_" + key] > 0]
            fmt = lambda v: f"{len(v)}, {np.mean(v):.2f}" if v else "0, –"  # noqa: E731
            o.append(f"| ({key}) | {lname} | {fmt(ok)} | {fmt(bad)} | {avg(rl, key) / avg(rl, den):.2f} | "
                     f"**{avg(rl, key + '_oracle') / avg(rl, den):.2f}** |")
    worst = max(rr, key=lambda r: max(r["a"] / r["reg_on_remesh"], r["b"] / r["reg"]))
    o.append("")
    o.append(f"Worst single case: {worst['subject']} {worst['pose']} ({worst['level']}): "
             f"(a) {worst['a'] / worst['reg_on_remesh']:.2f}×, (b) {worst['b'] / worst['reg']:.2f}× the registered "
             f"result, (a) {worst['a'] / worst['identity_on_remesh']:.3f}× identity.")
    o.append("")
    o.append("### Mixing (mean vertex distance to the truth, m, un-centred; ÷ = of the truth's mean motion inside)")
    o.append("")
    if R["additive"]:
        worst = max(R["additive"], key=lambda r: r["max_dist"])
        o.append(f"Additivity on disk: `three`, `rock`, `point` equal X + Σ (part-only − X) + the fist's thumb part "
                 f"(fist − X − the four `*-flex` displacements) to at most {worst['max_dist']:.1e} m "
                 f"(largest motion {worst['motion']:.3f} m; {len(R['additive'])} subject × truth pairs).")
        o.append("")
    o.append("| mix (pose[mask] …) | truth | motion in | mix in | ÷ | mix out | copy in | ÷ | copy out | identity in | identity out |")
    o.append("|---|---|---|---|---|---|---|---|---|---|---|")
    names = sorted({r["mix"] for r in R["mix"]}, key=[r["mix"] for r in R["mix"]].index)
    for n in names:
        rr = [r for r in R["mix"] if r["mix"] == n]
        rel = lambda k: float(np.mean([r[k] / r["motion"] for r in rr]))  # noqa: E731
        o.append(f"| {n}: {' '.join(rr[0]['parts'])} | {rr[0]['truth']} | {avg(rr, 'motion'):.4f} | "
                 f"{avg(rr, 'mix_in'):.4f} | **{rel('mix_in'):.3f}** | {avg(rr, 'mix_out'):.5f} | "
                 f"{avg(rr, 'copy_in'):.4f} | {rel('copy_in'):.3f} | {avg(rr, 'copy_out'):.5f} | "
                 f"{avg(rr, 'identity_in'):.4f} | {avg(rr, 'identity_out'):.5f} |")
    o.append("")
    o.append("### Statistics (per-vertex MSE on centred shapes, m²; un-centred mean distance, m, in brackets)")
    o.append("")
    o.append("| poses of each subject | reference | `stats` mean.ply | template X | mean.ply ÷ X | vertex mean of the poses | "
             "edge strain: mean.ply / vertex mean / true poses |")
    o.append("|---|---|---|---|---|---|---|")
    whats = sorted({r["what"] for r in R["stats"]}, key=[r["what"] for r in R["stats"]].index)
    for w in whats:
        rr = [r for r in R["stats"] if r["what"] == w]
        vm = (f"{avg(rr, 'vertex_mean'):.2e} ({avg(rr, 'vertex_mean_dist'):.4f})"
              if "vertex_mean" in rr[0] else "(the reference)")
        o.append(f"| {w} | {rr[0]['reference']} | {avg(rr, 'model'):.2e} ({avg(rr, 'model_dist'):.4f}) | "
                 f"{avg(rr, 'identity'):.2e} ({avg(rr, 'identity_dist'):.4f}) | "
                 f"**{avg(rr, 'model') / avg(rr, 'identity'):.3f}** | {vm} | "
                 f"{avg(rr, 'strain_model'):.3f} / {avg(rr, 'strain_vertex_mean'):.3f} / {avg(rr, 'strain_poses'):.3f} |")
    per = [r for r in R["stats"] if r["what"] == "30 random poses"]
    o.append("")
    o.append("Edge strain = mean |ℓ/ℓ_X − 1| over the edges (the true poses: their mean; "
             "half-way rows: the t050 frame). Random poses per subject, mean.ply ÷ X: " +
             ", ".join(f"{r['subject']} {r['model'] / r['identity']:.3f}" for r in per) + ".")
    return "\n".join(o)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", default="all", choices=["all"] + sorted(SETS))
    ap.add_argument("--data", default=os.path.join(ROOT, "..", "shared", "data"))
    ap.add_argument("--work", default=os.path.join(ROOT, "build", "claims-numbers"),
                    help="folder for the meshes written and the commands' outputs")
    ap.add_argument("--parts", default="remesh,mix,stats",
                    help="which parts to run (a partial run prints its rows as JSON)")
    ap.add_argument("--subjects", default=None, help="comma-separated (default: the test subjects)")
    ap.add_argument("--json", default=None, help="also write every row as JSON")
    ap.add_argument("--from-json", default=None, help="only print the report of an earlier run's JSON")
    a = ap.parse_args()
    if not os.access(PANDAS, os.X_OK):
        sys.exit(f"claims-numbers: {PANDAS}: not built (make)")
    parts = a.parts.split(",")
    if a.from_json:
        with open(a.from_json) as f:
            res = json.load(f)
        for name in (sorted(SETS) if a.set == "all" else [a.set]):
            print(report(f"{name}: model `--model {SETS[name]['model']}`, subjects "
                         f"{','.join(sorted({r['subject'] for r in res[name]['remesh']}))}", res[name]))
            print()
        return
    res = {}
    for name in (sorted(SETS) if a.set == "all" else [a.set]):
        c = Ctx(a, name)
        if a.subjects:
            c.cfg = dict(c.cfg, subjects=a.subjects.split(","))
        if not os.path.isdir(c.d):
            sys.exit(f"claims-numbers: {c.d}: no such data folder")
        R = dict(remesh=[], meshes=[], additive=[], mix=[], stats=[])
        if "remesh" in parts:
            R["remesh"], R["meshes"] = remeshing(c)
        if "mix" in parts:
            R["additive"], R["mix"] = additive_check(c), mixing(c)
        if "stats" in parts:
            R["stats"] = statistics(c)
        res[name] = R
        print(report(f"{name}: model `--model {c.model}`, subjects {','.join(c.cfg['subjects'])}", R)
              if R["remesh"] and R["mix"] and R["stats"] else json.dumps(R, indent=1)[:20000])
        print(flush=True)
    print(f"{len(COMMANDS)} pandas commands; the first of each kind:")
    seen = set()
    for cmd in COMMANDS:
        k = cmd[1] + (" (remeshed)" if "--cache" in cmd else "")
        if k not in seen:
            seen.add(k)
            print("    " + shlex.join(["pandas"] + cmd[1:]).replace(ROOT + "/", ""))
    if a.json:
        res["commands"] = [shlex.join(["pandas"] + c[1:]) for c in COMMANDS]
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
