#!/usr/bin/python3
"""bench/torch_model.py — the PyTorch side of bench_model.c: the whole PaNDaS model (paper
configuration: C_in 6, C 128, 4 blocks, K 64, l = r = 64, spectral aggregation s = 4, decoder
4 x [Linear 128 -> GroupNorm(4) -> ReLU] -> Linear 9, normal loss) in float32, Poisson in float64.

Usage: /usr/bin/python3 bench/torch_model.py --threads N
Prints "RESULT torch:model/<what>/<mesh> <median_ms> <gflop> <peak_mib>" with the keys of
bench_model.c: one training step (forward + backward, no optimiser update) with 1 and 8 targets of
one subject, one inference from a cached source (Enc_D of the pose + decoder + solve), one decode.
Dropout is off on both sides (eval mode; autograd still on for the step).
The Poisson system is factorised once with a dense Cholesky (torch.linalg.cholesky) and solved
with cholesky_solve (the reference code uses a sparse Cholesky, cholespy; at these sizes the
solve is < 1 % of the step either way).  Operators: random values on the mesh's sparsity, as in
torch_nn.py (the cost does not depend on the values); G and the face areas are the mesh's own.
"""
import argparse
import os
import resource
import sys
import time

import numpy as np
import torch
import torch.nn as nn

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tools"))
sys.path.insert(0, HERE)
import make_reference as ref  # noqa: E402
from torch_nn import read_ply, flops as diffnet_flops, median_ms  # noqa: E402

torch.set_default_dtype(torch.float32)   # make_reference sets float64 for the fixtures

L_LAT, C, N, K, S = 64, 128, 4, 64, 4


def random_ops(V, F, rng):
    nv = len(V)
    rows = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]], F[:, [1, 0]], F[:, [2, 1]],
                           F[:, [0, 2]]])
    rows = np.unique(np.concatenate([rows, np.stack([np.arange(nv)] * 2, 1)]), axis=0)
    idx = torch.tensor(rows.T, dtype=torch.long)
    sp = lambda: torch.sparse_coo_tensor(idx, torch.tensor(rng.standard_normal(len(rows)),
                                         dtype=torch.float32), (nv, nv)).coalesce()
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    mass = np.zeros(nv)
    np.add.at(mass, F.ravel(), np.repeat(area / 3, 3))
    return dict(mass=torch.tensor(mass, dtype=torch.float32), evals=torch.arange(K, dtype=torch.float32),
                evecs=torch.tensor(rng.standard_normal((nv, K)) / 30, dtype=torch.float32),
                gx=sp(), gy=sp(), F=torch.tensor(F), area=torch.tensor(area, dtype=torch.float32),
                nnz=len(rows))


class Poisson:
    """U = centred argmin sum_f 2A_f |grad_f U - J_f|^2 with vertex 0 pinned (float64)."""

    def __init__(self, V, F):
        nv, nf = len(V), len(F)
        e1, e2 = V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]
        Nn = np.cross(e1, e2)
        dbl = np.linalg.norm(Nn, axis=1)
        n = Nn / dbl[:, None]
        g = np.stack([np.cross(n, V[F[:, 2]] - V[F[:, 1]]), np.cross(n, V[F[:, 0]] - V[F[:, 2]]),
                      np.cross(n, V[F[:, 1]] - V[F[:, 0]])], axis=1) / dbl[:, None, None]
        rows = (np.arange(3)[:, None, None] * nf + np.arange(nf)[None, :, None]).repeat(3, 2)
        cols = np.broadcast_to(F[None, :, :], (3, nf, 3))
        vals = g.transpose(2, 0, 1)                        # [d, f, corner]
        self.G = torch.sparse_coo_tensor(torch.tensor(np.stack([rows.ravel(), cols.ravel()])),
                                         torch.tensor(vals.ravel()), (3 * nf, nv)).coalesce()
        self.GT = self.G.t().coalesce()
        self.w = torch.tensor(np.tile(dbl, 3))[:, None]   # M_F
        Gw = torch.sparse_coo_tensor(self.G.indices(), self.G.values() * self.w[self.G.indices()[0], 0],
                                     self.G.shape).coalesce()
        A = torch.sparse.mm(self.GT, Gw).to_dense()    # sparse product; dense nv x nv for Cholesky
        self.Lc = torch.linalg.cholesky(A[1:, 1:])
        del A
        self.nf = nf

    def __call__(self, J):                                # J: nf x 3 x 3 (float32)
        Jb = J.double().permute(2, 0, 1).reshape(3 * self.nf, 3)   # row d*nf+f = column d of J_f
        b = torch.sparse.mm(self.GT, self.w * Jb)
        U = torch.cat([torch.zeros(1, 3, dtype=torch.float64), torch.cholesky_solve(b[1:], self.Lc)])
        return U - U.mean(0, keepdim=True)


def decoder():
    layers = []
    for i in range(4):
        layers += [nn.Linear(2 * L_LAT if i == 0 else 128, 128), nn.GroupNorm(4, 128), nn.ReLU()]
    layers.append(nn.Linear(128, 9))
    return nn.Sequential(*layers).float()


def subdivide(V, F):
    """Midpoint subdivision: a vertex at every edge midpoint, every triangle split in four (the
    same mesh as pn_subdivide_midpoint, up to the order of the new vertices)."""
    E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    uE, inv = np.unique(E, axis=0, return_inverse=True)
    inv = inv.reshape(3, len(F)) + len(V)
    ab, bc, ca = inv
    V2 = np.concatenate([V, 0.5 * (V[uE[:, 0]] + V[uE[:, 1]])])
    F2 = np.concatenate([np.stack([F[:, 0], ab, ca], 1), np.stack([F[:, 1], bc, ab], 1),
                         np.stack([F[:, 2], ca, bc], 1), np.stack([ab, bc, ca], 1)])
    return V2, F2.astype(F.dtype)


def bench(data, tmpl, poses, tag, subdiv=False):
    V, F = read_ply(os.path.join(data, tmpl))
    Ys = [read_ply(os.path.join(data, p))[0] for p in poses]
    if subdiv:
        F0 = F
        V, F = subdivide(V, F0)
        Ys = [subdivide(Y, F0)[0] for Y in Ys]
    rng = np.random.default_rng(1)
    nv, nf = len(V), len(F)
    oX = random_ops(V, F, rng)
    oY = [random_ops(Y, F, rng) for Y in Ys]
    torch.manual_seed(0)
    enc = ref.DiffusionNet(6, L_LAT, C, N, "faces").float().eval()
    encd = ref.DiffusionNet(6, L_LAT, C, N, "spectral", s=S).float().eval()
    dec = decoder().eval()
    P = Poisson(V, F)
    nrm = lambda M: torch.tensor(np.concatenate([M, rng.standard_normal(M.shape)], 1), dtype=torch.float32)
    xX, xY = nrm(V), [nrm(Y) for Y in Ys]
    Yc = [torch.tensor(Y - Y.mean(0)) for Y in Ys]
    e1 = V[F[:, 1]] - V[F[:, 0]]
    b1 = e1 / np.linalg.norm(e1, axis=1, keepdims=True)
    b3 = np.cross(e1, V[F[:, 2]] - V[F[:, 0]])
    b3 /= np.linalg.norm(b3, axis=1, keepdims=True)
    B1, B2 = torch.tensor(b1, dtype=torch.float32), torch.tensor(np.cross(b3, b1), dtype=torch.float32)

    def unit_normals(M):
        c = np.cross(M[F[:, 1]] - M[F[:, 0]], M[F[:, 2]] - M[F[:, 0]])
        return torch.tensor(c / (np.linalg.norm(c, axis=1, keepdims=True) + 1e-12), dtype=torch.float32)

    nY = [unit_normals(Y) for Y in Ys]

    def normal_loss(J, ny):   # reference-spec §5.9, from the Jacobians before the solve
        c = torch.cross(torch.einsum("fij,fj->fi", J, B1), torch.einsum("fij,fj->fi", J, B2), dim=1)
        return (1 - ((c / (c.norm(dim=1, keepdim=True) + 1e-12)) * ny).sum(1)).mean()

    args = lambda o: (o["mass"], o["evals"], o["evecs"], o["gx"], o["gy"], o["F"], o["area"])
    eye = torch.eye(3)

    def decode(f, z):
        field = torch.cat([f, z.expand(nf, L_LAT)], 1)
        return dec(field).reshape(nf, 3, 3) + eye

    def step(B):
        for m in (enc, encd, dec):
            m.zero_grad()
        f = enc(xX, *args(oX))
        zX = encd(xX, *args(oX))
        loss = 0
        for b in range(B):
            J = decode(f, encd(xY[b], *args(oY[b])) - zX)
            U = P(J)
            loss = loss + (((U - Yc[b]) ** 2).sum() / nv + 1e-5 * normal_loss(J, nY[b])) / B
        loss.backward()

    fenc, fencb = diffnet_flops(nv, oX["nnz"])
    decf = 2 * nf * (2 * L_LAT * 128 + 3 * 128 * 128 + 128 * 9) * 1e-9
    peak = lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    for B in (1, 8) if len(Ys) >= 8 else (1,):
        ms = median_ms(lambda: step(B), 5)
        gf = 2 * fencb + B * (fencb + 3 * decf)
        print("  torch %-36s %10.3f ms %8.2f GFLOP/s" % ("model/train_step_b%d/%s" % (B, tag), ms, gf / ms * 1e3))
        print("RESULT torch:model/train_step_b%d/%s %.6f %.6f %.3f" % (B, tag, ms, gf, peak()))
    if len(Ys) < 8:
        return
    with torch.no_grad():
        f = enc(xX, *args(oX))
        zX = encd(xX, *args(oX))
        ms = median_ms(lambda: P(decode(f, encd(xY[0], *args(oY[0])) - zX)), 9)
        print("  torch %-36s %10.3f ms" % ("model/infer_cached_source/" + tag, ms))
        print("RESULT torch:model/infer_cached_source/%s %.6f %.6f %.3f" % (tag, ms, fenc + decf, peak()))
        z = encd(xY[0], *args(oY[0])) - zX
        ms = median_ms(lambda: P(decode(f, z)), 15)
        print("  torch %-36s %10.3f ms" % ("model/decode/" + tag, ms))
        print("RESULT torch:model/decode/%s %.6f %.6f %.3f" % (tag, ms, decf, peak()))


def blas_info():
    try:
        from threadpoolctl import threadpool_info
        for p in threadpool_info():
            if p.get("internal_api") == "openblas":
                return "core %s, %s threads, %s build (%s)" % (p.get("architecture"), p.get("num_threads"),
                                                            p.get("threading_layer"), p.get("filepath"))
        return "no OpenBLAS loaded (%s)" % torch.__config__.show().split("\n")[0]
    except ImportError:
        return "threadpoolctl absent"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--only", default="", help="comma-separated mesh tags (hand800, body2000, body7994)")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.mm(torch.ones(64, 64), torch.ones(64, 64))   # load BLAS
    print("  torch openblas: %s (OPENBLAS_CORETYPE=%s)" % (blas_info(), os.environ.get("OPENBLAS_CORETYPE", "(unset)")))
    data = os.environ.get("PN_SHARED_DATA", os.path.join(HERE, "..", "..", "shared", "data"))
    sets = [("mh_hand/templates/h01_rest.ply",
             ["mh_hand/poses/h01_%s.ply" % p for p in "fist point claw hook ok rock peace three".split()],
             "hand800"),
            ("mh_body/templates/b01_rest.ply",
             ["mh_body/poses/b01_%s.ply" % p for p in
              "tpose benchmark fight01 fight02 fly01 gym01 run01 sit01".split()], "body2000"),
            ("mh_body/templates/b01_rest.ply", ["mh_body/poses/b01_benchmark.ply"], "body7994")]
    for tmpl, poses, tag in sets:
        if a.only and tag not in a.only.split(","):
            continue
        if not os.path.exists(os.path.join(data, tmpl)):
            print("  torch model: %s absent, skipped" % tmpl)
            continue
        bench(data, tmpl, poses, tag, subdiv=tag == "body7994")


if __name__ == "__main__":
    main()
