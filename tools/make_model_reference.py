#!/usr/bin/python3
"""tools/make_model_reference.py — PyTorch reference of the whole PaNDaS model; writes
tests/data/ref_model.bin.

Usage:  /usr/bin/python3 tools/make_model_reference.py tests/data    (`make fixtures` runs it)

One training step of the model of docs/model.md in float64 PyTorch, with autograd as the oracle of
the hand-written C backward: F (DiffusionNet, outputs at faces) and Enc_D (spectral aggregation)
from tools/make_reference.py, the feature field [f_t, z_Y - z_X], the per-face decoder
(Linear -> GroupNorm -> ReLU)^2 -> Linear(9), J = I + o, the Poisson solve of reference-spec §5
(one pinned vertex, dense solve, centred output), the per-vertex MSE on centred shapes and the
normal loss of §5.9, averaged over two registered targets.  Every input the C side reads is
float32-representable.  Format: the PNREF tables of make_reference.py (docs/formats.md).
"""
import importlib.util
import os
import sys

import numpy as np
import torch
import torch.nn as nn

HERE = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location("make_reference", os.path.join(HERE, "make_reference.py"))
ref = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ref)
f32, Writer, DiffusionNet = ref.f32, ref.Writer, ref.DiffusionNet
torch.set_default_dtype(torch.float64)

CFG = dict(C_in=6, width=8, blocks=1, latent=4, s=2, K=6, dec_width=8, dec_layers=2, groups=2,
           normal_loss=0.05)


def vertex_normals(V, F):
    """reference-spec §2.2: unweighted sum of unit face normals c/(|c| + 1e-6), normalised."""
    n = np.zeros_like(V)
    for a, b, c in F:
        cr = np.cross(V[b] - V[a], V[c] - V[a])
        cr = cr / (np.linalg.norm(cr) + 1e-6)
        n[[a, b, c]] += cr
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-10)


def face_grad(V, F):
    """Hat-function gradients per face (nf x 3 corners x 3) and 2A_f (reference-spec §5.1)."""
    g = np.zeros((len(F), 3, 3))
    dbl = np.zeros(len(F))
    for f, (a, b, c) in enumerate(F):
        N = np.cross(V[b] - V[a], V[c] - V[a])
        dbl[f] = np.linalg.norm(N)
        n = N / dbl[f]
        g[f, 0] = np.cross(n, V[c] - V[b]) / dbl[f]
        g[f, 1] = np.cross(n, V[a] - V[c]) / dbl[f]
        g[f, 2] = np.cross(n, V[b] - V[a]) / dbl[f]
    return g, dbl


def local_basis(V, F):
    """igl.local_basis: b1 = (x_b - x_a)/|.|, b3 = unit normal, b2 = b3 x b1."""
    B = np.zeros((len(F), 3, 3))
    for f, (a, b, c) in enumerate(F):
        b1 = V[b] - V[a]; b1 /= np.linalg.norm(b1)
        b3 = np.cross(V[b] - V[a], V[c] - V[a]); b3 /= np.linalg.norm(b3)
        B[f] = [b1, np.cross(b3, b1), b3]
    return B


def poisson(J, g, dbl, F, nv):
    """Centred U minimising sum_f 2A_f |grad_f U - J_f|^2, vertex 0 pinned (connected mesh)."""
    A = torch.zeros(nv, nv)
    rhs = torch.zeros(nv, 3)
    gt = torch.tensor(g)
    for f, tri in enumerate(F):
        for p in range(3):
            for q in range(3):
                A[tri[p], tri[q]] += dbl[f] * float(g[f, p] @ g[f, q])
            rhs[tri[p]] = rhs[tri[p]] + dbl[f] * (J[f] @ gt[f, p])
    U = torch.zeros(nv, 3)
    U = torch.cat([torch.zeros(1, 3), torch.linalg.solve(A[1:, 1:], rhs[1:])], dim=0)
    return U - U.mean(dim=0, keepdim=True)


def normal_loss(J, B, Y, F):
    b1, b2 = torch.tensor(B[:, 0]), torch.tensor(B[:, 1])
    a = torch.einsum("fij,fj->fi", J, b1)
    b = torch.einsum("fij,fj->fi", J, b2)
    c = torch.cross(a, b, dim=1)
    n = c / (c.norm(dim=1, keepdim=True) + 1e-12)
    Yt = torch.tensor(Y)
    cy = torch.cross(Yt[F[:, 1]] - Yt[F[:, 0]], Yt[F[:, 2]] - Yt[F[:, 0]], dim=1)
    ny = cy / (cy.norm(dim=1, keepdim=True) + 1e-12)
    return (1 - (n * ny).sum(dim=1)).mean()


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "tests/data"
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(777)
    V, F = ref.icosahedron(rng)
    V = f32(V)
    nv, nf, K, l, s = len(V), len(F), CFG["K"], CFG["latent"], CFG["s"]
    Ys = []
    for b in range(2):                       # registered targets: bend + stretch
        a = 0.4 + 0.3 * b
        Y = V.copy()
        Y[:, 0] = np.cos(a * V[:, 1]) * V[:, 0] - np.sin(a * V[:, 1]) * V[:, 2]
        Y[:, 2] = np.sin(a * V[:, 1]) * V[:, 0] + np.cos(a * V[:, 1]) * V[:, 2]
        Y[:, 1] = (1 + 0.2 * b) * V[:, 1]
        Ys.append(f32(Y))
    W = Writer()
    W.add("config", [CFG[k] for k in ("C_in", "width", "blocks", "latent", "s", "K", "dec_width",
                                      "dec_layers", "groups")], dtype=1)
    W.add("config_normal_loss", [CFG["normal_loss"]])
    W.add("mesh/faces", F, dtype=1)
    meshes = [("X", V)] + [("Y%d" % b, Y) for b, Y in enumerate(Ys)]
    ops = {}
    for tag, M in meshes:
        lam, phi, mass, gx, gy, area = ref.operators(M, F, K, rng)
        nrm = f32(vertex_normals(M, F))
        ops[tag] = dict(lam=lam, phi=phi, mass=mass, gx=gx, gy=gy, area=area, nrm=nrm)
    for tag, M in meshes[1:]:                # align target eigenvector signs with X (every k)
        for k in range(K):
            if np.sum(ops["X"]["mass"] * ops[tag]["phi"][:, k] * ops["X"]["phi"][:, k]) < 0:
                ops[tag]["phi"][:, k] *= -1
    for tag, M in meshes:
        o = ops[tag]
        W.add(tag + "/V", M)
        for k in ("lam", "phi", "mass", "gx", "gy", "area", "nrm"):
            W.add("%s/%s" % (tag, k), o[k])

    torch.manual_seed(0)
    enc = DiffusionNet(6, l, CFG["width"], CFG["blocks"], "faces").eval()
    enc_def = DiffusionNet(6, l, CFG["width"], CFG["blocks"], "spectral", s=s).eval()
    layers = []
    dims = [2 * l] + [CFG["dec_width"]] * CFG["dec_layers"] + [9]
    for i in range(CFG["dec_layers"]):
        layers += [nn.Linear(dims[i], dims[i + 1]), nn.GroupNorm(CFG["groups"], dims[i + 1]), nn.ReLU()]
    layers.append(nn.Linear(dims[-2], 9))
    dec = nn.Sequential(*layers)
    ref.randomize(enc, rng, (0.05, 0.3))
    ref.randomize(enc_def, rng, (0.05, 0.3))
    for name, p in dec.named_parameters():    # non-zero last layer, so every path has gradient
        with torch.no_grad():
            if ".weight" in name and p.dim() == 1:
                p.copy_(torch.tensor(f32(rng.uniform(0.5, 1.5, p.shape))))
            else:
                bound = 1 / np.sqrt(p.shape[-1])
                p.copy_(torch.tensor(f32(rng.uniform(-bound, bound, p.shape) * (0.5 if p.shape[0] == 9 else 1))))
    params = [("encoder." + n, p) for n, p in enc.named_parameters()] + \
             [("encoder_def." + n, p) for n, p in enc_def.named_parameters()] + \
             [("decoder." + n, p) for n, p in dec.named_parameters()]
    for name, p in params:
        W.add("model/param/" + name, p)

    def net_in(tag, M):
        o = ops[tag]
        t = {k: torch.tensor(v) for k, v in o.items()}
        x = torch.tensor(np.concatenate([M, o["nrm"]], axis=1))
        return x, (t["mass"], t["lam"], t["phi"], t["gx"], t["gy"], torch.tensor(F, dtype=torch.long), t["area"])

    xX, oX = net_in("X", V)
    f = enc(xX, *oX)
    zX = enc_def(xX, *oX)
    g, dbl = face_grad(V, F)
    B = local_basis(V, F)
    total = 0
    rec_sum = nrm_sum = 0
    for b, Y in enumerate(Ys):
        xY, oY = net_in("Y%d" % b, Y)
        z = enc_def(xY, *oY) - zX
        field = torch.cat([f, z.unsqueeze(0).expand(nf, l)], dim=1)
        J = dec(field).reshape(nf, 3, 3) + torch.eye(3)
        U = poisson(J, g, dbl, F, nv)
        Yc = torch.tensor(Y) - torch.tensor(Y).mean(dim=0, keepdim=True)
        rec = ((U - Yc) ** 2).sum() / nv
        ln = normal_loss(J, B, Y, F)
        total = total + (rec + CFG["normal_loss"] * ln) / 2
        rec_sum += float(rec) / 2
        nrm_sum += float(ln) / 2
        W.add("model/U%d" % b, U)
    total.backward()
    W.add("model/loss_total", [float(total)])
    W.add("model/loss_rec", [rec_sum])
    W.add("model/loss_normal", [nrm_sum])
    for name, p in params:
        W.add("model/grad/" + name, p.grad)
    path = os.path.join(out, "ref_model.bin")
    W.save(path)
    print("wrote %s (%d bytes)" % (path, os.path.getsize(path)))


if __name__ == "__main__":
    main()
