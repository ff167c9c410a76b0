#!/usr/bin/python3
"""tools/make_reference.py — PyTorch reference of the network core; writes tests/data/ref_*.bin.

Usage:  /usr/bin/python3 tools/make_reference.py tests/data      (`make fixtures` runs exactly this)

This is the oracle the C tests compare against (they never run Python).  It implements, in
float64 PyTorch, the layers of reference-spec §3 with the reference's semantics and module names
(upstream DiffusionNet: LearnedTimeDiffusion with the in-place clamp at 1e-8, SpatialGradientFeatures
with A_re/A_im or A, MiniMLP named miniMLP_mlp_layer_XXX, DiffusionNetBlock with cat(x, x_diffuse,
grad_features) and the residual, DiffusionNet with first_lin / block_i / last_lin and outputs at
vertices, faces or the global mass-weighted mean), GroupNorm (torch.nn.GroupNorm), the paper's
spectral aggregation (reference-spec §4.3) and torch.optim.Adam / AdamW.  All values that the C side
reads as inputs are rounded to float32 first, so the float build sees them exactly.

File format (docs/formats.md): magic b"PNREF\\0\\0\\0", u32 version, u32 count, then `count` arrays:
u32 name length, name (UTF-8), u32 dtype (0 = f64, 1 = i32), u32 ndim, u32 dims[ndim], values LE.
"""
import math
import os
import struct
import sys

import numpy as np
import torch
import torch.nn as nn

VERSION = 1
MAGIC = b"PNREF\0\0\0"
torch.set_default_dtype(torch.float64)


def f32(a):
    """Round to float32 and back (inputs the float build then reads exactly)."""
    return np.asarray(a, dtype=np.float32).astype(np.float64)


class Writer:
    def __init__(self):
        self.items = []

    def add(self, name, a, dtype=0):
        a = np.asarray(a.detach().numpy() if torch.is_tensor(a) else a)
        a = a.astype(np.float64 if dtype == 0 else np.int32)
        if a.ndim == 0:
            a = a.reshape(1)
        self.items.append((name, dtype, a))

    def save(self, path):
        with open(path, "wb") as f:
            f.write(MAGIC + struct.pack("<II", VERSION, len(self.items)))
            for name, dtype, a in self.items:
                nb = name.encode()
                f.write(struct.pack("<I", len(nb)) + nb + struct.pack("<II", dtype, a.ndim))
                f.write(struct.pack("<%dI" % a.ndim, *a.shape))
                f.write(a.astype("<f8" if dtype == 0 else "<i4").tobytes())


# ---- a tiny mesh and its operators --------------------------------------------------------------

def icosahedron(rng):
    t = (1 + 5 ** 0.5) / 2
    V = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
                  [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
                  [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], np.int32)
    V = V / np.linalg.norm(V, axis=1, keepdims=True)
    V = V + 0.08 * rng.standard_normal(V.shape)      # break the symmetry (distinct eigenvalues)
    return V, F


def operators(V, F, K, rng):
    nv = len(V)
    L = np.zeros((nv, nv))
    area = np.zeros(len(F))
    for f, (a, b, c) in enumerate(F):
        area[f] = 0.5 * np.linalg.norm(np.cross(V[b] - V[a], V[c] - V[a]))
        for i, j, k in ((a, b, c), (b, c, a), (c, a, b)):      # corner k opposite edge (i, j)
            u, w = V[i] - V[k], V[j] - V[k]
            cot = 0.5 * u.dot(w) / np.linalg.norm(np.cross(u, w))
            L[i, i] += cot; L[j, j] += cot; L[i, j] -= cot; L[j, i] -= cot
    mass = np.zeros(nv)
    for f, tri in enumerate(F):
        mass[tri] += area[f] / 3
    mh = 1 / np.sqrt(mass)
    lam, psi = np.linalg.eigh(mh[:, None] * L * mh[None, :])
    lam, phi = np.maximum(lam[:K], 0), mh[:, None] * psi[:, :K]
    for k in range(K):                                  # sign: largest |entry| positive
        if phi[np.argmax(np.abs(phi[:, k])), k] < 0:
            phi[:, k] = -phi[:, k]
    # gradX / gradY: random values on the 1-ring pattern plus the diagonal (layer semantics do not
    # depend on how the operators were built)
    pattern = (L != 0)
    gx = np.where(pattern, rng.standard_normal((nv, nv)), 0.0)
    gy = np.where(pattern, rng.standard_normal((nv, nv)), 0.0)
    return f32(lam), f32(phi), f32(mass), f32(gx), f32(gy), f32(area)


# ---- the reference layers (reference-spec §3, §4.3, §4.4) ----------------------------------------

class LearnedTimeDiffusion(nn.Module):
    def __init__(self, C):
        super().__init__()
        self.diffusion_time = nn.Parameter(torch.zeros(C))

    def forward(self, x, mass, evals, evecs):
        with torch.no_grad():                           # the reference's in-place clamp
            self.diffusion_time.data = torch.clamp(self.diffusion_time, min=1e-8)
        spec = evecs.transpose(-2, -1) @ (x * mass.unsqueeze(-1))
        coefs = torch.exp(-evals.unsqueeze(-1) * self.diffusion_time.unsqueeze(0))
        return evecs @ (coefs * spec)


class SpatialGradientFeatures(nn.Module):
    def __init__(self, C, with_gradient_rotations=True):
        super().__init__()
        self.rot = with_gradient_rotations
        if self.rot:
            self.A_re = nn.Linear(C, C, bias=False)
            self.A_im = nn.Linear(C, C, bias=False)
        else:
            self.A = nn.Linear(C, C, bias=False)

    def forward(self, u, v):
        if self.rot:
            bre = self.A_re(u) - self.A_im(v)
            bim = self.A_re(v) + self.A_im(u)
        else:
            bre, bim = self.A(u), self.A(v)
        return torch.tanh(u * bre + v * bim)


class MiniMLP(nn.Sequential):
    def __init__(self, sizes, dropout=True, name="miniMLP"):
        super().__init__()
        for i in range(len(sizes) - 1):
            if dropout and i > 0:
                self.add_module(name + "_mlp_layer_dropout_%03d" % i, nn.Dropout(p=0.5))
            self.add_module(name + "_mlp_layer_%03d" % i, nn.Linear(sizes[i], sizes[i + 1]))
            if i + 2 != len(sizes):
                self.add_module(name + "_mlp_act_%03d" % i, nn.ReLU())


class DiffusionNetBlock(nn.Module):
    def __init__(self, C, dropout=True, rot=True):
        super().__init__()
        self.diffusion = LearnedTimeDiffusion(C)
        self.gradient_features = SpatialGradientFeatures(C, rot)
        self.mlp = MiniMLP([3 * C, C, C, C], dropout=dropout)

    def forward(self, x, mass, evals, evecs, gx, gy):
        xd = self.diffusion(x, mass, evals, evecs)
        g = self.gradient_features(gx @ xd, gy @ xd)
        return self.mlp(torch.cat((x, xd, g), dim=-1)) + x


class DiffusionNet(nn.Module):
    def __init__(self, C_in, C_out, C, n_block, outputs_at, rot=True, s=4):
        super().__init__()
        self.outputs_at, self.s = outputs_at, s
        self.first_lin = nn.Linear(C_in, C)
        self.last_lin = nn.Linear(C, C_out)
        self.blocks = []
        for b in range(n_block):
            self.blocks.append(DiffusionNetBlock(C, True, rot))
            self.add_module("block_%d" % b, self.blocks[-1])
        if outputs_at == "spectral":
            self.spectral_agg = nn.Linear(s * C_out, C_out)

    def forward(self, x, mass, evals, evecs, gx, gy, F, farea):
        x = self.first_lin(x)
        for b in self.blocks:
            x = b(x, mass, evals, evecs, gx, gy)
        y = self.last_lin(x)
        if self.outputs_at == "vertices":
            return y
        if self.outputs_at == "global_mean":
            return (mass.unsqueeze(-1) * y).sum(0) / mass.sum()
        yf = y[F].mean(dim=1)                            # unweighted mean of the 3 corners
        if self.outputs_at == "faces":
            return yf
        e = math.sqrt(float(mass.sum())) * evecs[:, :self.s]   # (1/Area) sum m e^2 = 1, e^1 = +-1
        ef = e[F].mean(dim=1)                            # nf x s
        P = torch.einsum("f,fc,fk->kc", farea, yf, ef) / farea.sum()
        return self.spectral_agg(P.reshape(-1))


def randomize(module, rng, time_range=(0.0, 0.3)):
    """Float32-representable values; positive diffusion times (so the clamp is inactive)."""
    for name, p in module.named_parameters():
        with torch.no_grad():
            if name.endswith("diffusion_time"):
                p.copy_(torch.tensor(f32(rng.uniform(*time_range, p.shape))))
            else:
                bound = 1 / math.sqrt(p.shape[-1])
                p.copy_(torch.tensor(f32(rng.uniform(-bound, bound, p.shape))))


def add_net(W, tag, net, x, ops, modes, rng):
    lam, phi, mass, gx, gy, area, F = ops
    t = {k: torch.tensor(v) for k, v in dict(lam=lam, phi=phi, mass=mass, gx=gx, gy=gy,
                                             area=area).items()}
    Ft = torch.tensor(F, dtype=torch.long)
    for name, p in net.named_parameters():
        W.add("%s/param/%s" % (tag, name), p)
    for mode in modes:
        net.outputs_at = mode
        xin = torch.tensor(x, requires_grad=True)
        net.zero_grad()
        out = net(xin, t["mass"], t["lam"], t["phi"], t["gx"], t["gy"], Ft, t["area"])
        w = torch.tensor(f32(rng.standard_normal(out.shape)))
        (w * out).sum().backward()
        W.add("%s/%s/out" % (tag, mode), out)
        W.add("%s/%s/w" % (tag, mode), w)
        W.add("%s/%s/dx" % (tag, mode), xin.grad)
        for name, p in net.named_parameters():
            if p.grad is not None:
                W.add("%s/%s/grad/%s" % (tag, mode, name), p.grad)


def make_nn(path):
    rng = np.random.default_rng(20251)
    V, F = icosahedron(rng)
    K = 6
    lam, phi, mass, gx, gy, area = operators(V, F, K, rng)
    W = Writer()
    W.add("ops/evals", lam); W.add("ops/evecs", phi); W.add("ops/mass", mass)
    W.add("ops/gradX", gx); W.add("ops/gradY", gy); W.add("ops/farea", area)
    W.add("ops/faces", F, dtype=1)
    ops = (lam, phi, mass, gx, gy, area, F)
    nv = len(V)
    normals = np.zeros_like(V)                      # xyz + vertex normals: C_in = 6
    for a, b, c in F:
        n = np.cross(V[b] - V[a], V[c] - V[a]); n /= np.linalg.norm(n)
        normals[[a, b, c]] += n
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    x6 = f32(np.concatenate([V, normals], axis=1))
    # A: C_in 6, C 8, C_out 5, 2 blocks, rotations, s = 3, all four output modes (eval mode)
    torch.manual_seed(0)
    netA = DiffusionNet(6, 5, 8, 2, "spectral", rot=True, s=3).eval()
    randomize(netA, rng)
    W.add("A/config", [6, 8, 5, 2, 1, 3], dtype=1)   # C_in C_width C_out n_block rot s
    W.add("A/x", x6)
    add_net(W, "A", netA, x6, ops, ["vertices", "faces", "global_mean", "spectral"], rng)
    # B: C_in 3, without rotations, 1 block, vertices; times partly below the clamp
    netB = DiffusionNet(3, 4, 8, 1, "vertices", rot=False).eval()
    randomize(netB, rng, time_range=(-0.05, 0.3))
    with torch.no_grad():                               # make sure the clamp is exercised
        netB.block_0.diffusion.diffusion_time[0] = -0.02
        netB.block_0.diffusion.diffusion_time[1] = 0.0
    W.add("B/config", [3, 8, 4, 1, 0, 4], dtype=1)
    W.add("B/x", f32(V))
    add_net(W, "B", netB, f32(V), ops, ["vertices"], rng)
    # GroupNorm(4 groups, 16 channels) on 5 rows, random affine
    gn = nn.GroupNorm(4, 16)
    with torch.no_grad():
        gn.weight.copy_(torch.tensor(f32(rng.uniform(0.5, 1.5, 16))))
        gn.bias.copy_(torch.tensor(f32(rng.uniform(-0.5, 0.5, 16))))
    xg = torch.tensor(f32(rng.standard_normal((5, 16)) * 2 + 0.3), requires_grad=True)
    yg = gn(xg)
    wg = torch.tensor(f32(rng.standard_normal(yg.shape)))
    (wg * yg).sum().backward()
    for k, v in dict(x=xg, gamma=gn.weight, beta=gn.bias, y=yg, w=wg, dx=xg.grad,
                     dgamma=gn.weight.grad, dbeta=gn.bias.grad).items():
        W.add("gn/" + k, v)
    W.save(path)


def make_adam(path):
    rng = np.random.default_rng(7)
    W = Writer()
    n, steps = 12, 6
    x0 = f32(rng.standard_normal(n))
    grads = f32(rng.standard_normal((steps, n)))
    W.add("x0", x0); W.add("grads", grads)
    cases = [("adam", torch.optim.Adam, dict(lr=0.01, betas=(0.9, 0.999), eps=1e-8, weight_decay=0)),
             ("adam_wd", torch.optim.Adam, dict(lr=0.01, betas=(0.8, 0.99), eps=1e-6, weight_decay=0.1)),
             ("adamw", torch.optim.AdamW, dict(lr=0.01, betas=(0.9, 0.999), eps=1e-8, weight_decay=0.1))]
    for name, cls, kw in cases:
        W.add(name + "/hyper", [kw["lr"], kw["betas"][0], kw["betas"][1], kw["eps"], kw["weight_decay"]])
        for dt, tag in ((torch.float32, "f32"), (torch.float64, "f64")):
            p = torch.nn.Parameter(torch.tensor(x0, dtype=dt))
            opt = cls([p], **kw)
            traj = []
            for s in range(steps):
                p.grad = torch.tensor(grads[s], dtype=dt)
                opt.step()
                traj.append(p.detach().double().numpy().copy())
            W.add("%s/%s" % (name, tag), np.array(traj))
    W.save(path)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "tests/data"
    os.makedirs(out, exist_ok=True)
    make_nn(os.path.join(out, "ref_nn.bin"))
    make_adam(os.path.join(out, "ref_adam.bin"))
    for f in ("ref_nn.bin", "ref_adam.bin"):
        print("wrote %s (%d bytes)" % (os.path.join(out, f), os.path.getsize(os.path.join(out, f))))


if __name__ == "__main__":
    main()
