#!/usr/bin/python3
"""bench/torch_nn.py — the PyTorch side of bench_nn.c: one DiffusionNet (C 128, 4 blocks, K 64,
C_in 6, outputs at vertices), forward (eval, no_grad) and forward + backward (train, dropout on),
on mh_hand and mh_body, in float32 with the reference module of tools/make_reference.py.

Usage: /usr/bin/python3 bench/torch_nn.py --threads N
Prints "RESULT torch:nn/diffnet_fwd/<mesh> <median_ms> <gflop> <peak_mib>" (keys as bench_nn.c).
Operators: random values on the mesh's own sparsity (1-ring + diagonal, as the C side's tangent
gradients), dense random eigenvectors; the cost does not depend on the values.  GFLOP by
reference-spec §9.1, the same formula as pn_diffnet_flops.
"""
import argparse
import os
import resource
import struct
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools"))
import make_reference as ref  # noqa: E402

TYPES = {"char": "b", "uchar": "B", "short": "h", "ushort": "H", "int": "i", "uint": "I",
         "float": "f", "double": "d", "int8": "b", "uint8": "B", "int32": "i", "uint32": "I",
         "float32": "f", "float64": "d"}


def read_ply(path):
    """Binary little-endian PLY: vertex x, y, z (+ other scalar properties) and a face list."""
    with open(path, "rb") as f:
        raw = f.read()
    end = raw.index(b"end_header\n") + len(b"end_header\n")
    lines = raw[:end].decode("ascii").split("\n")
    elems, cur = [], None
    for ln in lines:
        w = ln.split()
        if not w:
            continue
        if w[0] == "format" and w[1] != "binary_little_endian":
            raise SystemExit("%s: only binary_little_endian PLY is read here" % path)
        if w[0] == "element":
            cur = [w[1], int(w[2]), []]
            elems.append(cur)
        elif w[0] == "property":
            cur[2].append(w[1:])
    at, V, F = end, None, None
    for name, n, props in elems:
        if name == "vertex":
            fmt = "<" + "".join(TYPES[p[0]] for p in props)
            rec = np.frombuffer(raw, dtype=np.dtype([(p[-1], "<" + TYPES[p[0]]) for p in props]),
                                count=n, offset=at)
            V = np.stack([rec["x"], rec["y"], rec["z"]], axis=1).astype(np.float64)
            at += struct.calcsize(fmt) * n
        elif name == "face":
            lt, it = TYPES[props[0][1]], TYPES[props[0][2]]
            F = np.zeros((n, 3), np.int64)
            for i in range(n):
                (c,) = struct.unpack_from("<" + lt, raw, at); at += struct.calcsize(lt)
                idx = struct.unpack_from("<%d%s" % (c, it), raw, at); at += c * struct.calcsize(it)
                F[i] = idx[:3]
    return V, F


def flops(nv, nnz, K=64, C=128, C_in=6, C_out=64, N=4):
    first, last = 2 * nv * C_in * C, 2 * nv * C * C_out
    spec = N * (4 * nv * K * C + nv * C)
    spmm = N * 4.0 * nnz * C
    gf = N * (8 * nv * C * C + 5 * nv * C)
    mlp = N * (10 * nv * C * C + 2 * nv * C)
    fwd = first + spec + spmm + gf + mlp + last
    bwd = first + spec + spmm + 2 * (gf + mlp + last)
    return fwd * 1e-9, (fwd + bwd) * 1e-9


def median_ms(fn, reps):
    fn()
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter(); fn(); ts.append((time.perf_counter() - t0) * 1e3)
    return float(np.median(ts))


def bench(path, tag):
    V, F = read_ply(path)
    nv, K = len(V), 64
    rng = np.random.default_rng(1)
    rows = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]], F[:, [1, 0]], F[:, [2, 1]],
                           F[:, [0, 2]]])
    rows = np.unique(np.concatenate([rows, np.stack([np.arange(nv)] * 2, 1)]), axis=0)
    nnz = len(rows)
    idx = torch.tensor(rows.T, dtype=torch.long)
    gx = torch.sparse_coo_tensor(idx, torch.tensor(rng.standard_normal(nnz), dtype=torch.float32),
                                 (nv, nv)).coalesce()
    gy = torch.sparse_coo_tensor(idx, torch.tensor(rng.standard_normal(nnz), dtype=torch.float32),
                                 (nv, nv)).coalesce()
    evecs = torch.tensor(rng.standard_normal((nv, K)) / 30, dtype=torch.float32)
    evals = torch.arange(K, dtype=torch.float32)
    mass = torch.full((nv,), 1.0 / nv, dtype=torch.float32)
    x = torch.tensor(np.concatenate([V, rng.standard_normal(V.shape)], 1), dtype=torch.float32)
    torch.manual_seed(0)
    net = ref.DiffusionNet(6, 64, 128, 4, "vertices").float()
    Ft = torch.tensor(F)
    args = (x, mass, evals, evecs, gx, gy, Ft, None)
    gf, gfb = flops(nv, nnz)

    def fwd():
        with torch.no_grad():
            net(*args)

    w = torch.full((nv, 64), 1.0 / (nv * 64))

    def fwdbwd():
        net.zero_grad()
        (net(*args) * w).sum().backward()

    net.eval()
    ms = median_ms(fwd, 15)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print("  torch %-30s %10.3f ms %8.2f GFLOP/s" % ("nn/diffnet_fwd/" + tag, ms, gf / ms * 1e3))
    print("RESULT torch:nn/diffnet_fwd/%s %.6f %.6f %.3f" % (tag, ms, gf, peak))
    net.train()
    ms = median_ms(fwdbwd, 9)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print("  torch %-30s %10.3f ms %8.2f GFLOP/s" % ("nn/diffnet_fwdbwd/" + tag, ms, gfb / ms * 1e3))
    print("RESULT torch:nn/diffnet_fwdbwd/%s %.6f %.6f %.3f" % (tag, ms, gfb, peak))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    data = os.environ.get("PN_SHARED_DATA", os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                         "..", "..", "shared", "data"))
    for rel, tag in (("mh_hand/templates/h01_rest.ply", "hand"), ("mh_body/templates/b01_rest.ply", "body")):
        p = os.path.join(data, rel)
        if not os.path.exists(p):
            print("  torch nn: %s absent, skipped" % p)
            continue
        bench(p, tag)


if __name__ == "__main__":
    main()
