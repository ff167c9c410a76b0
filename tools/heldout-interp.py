#!/usr/bin/env python3
"""tools/heldout-interp.py — the shipped models' latent interpolation on held-out subjects
against the ground-truth frames of ../shared/data (every joint slerped from rest at t = 0.25,
0.5, 0.75: `<subject>_<pose>-t025/-t050/-t075`), beside linear vertex interpolation
(1 - t) X + t Y.  Runs `pandas interp --steps 5` (residual decoding) per subject and sequence,
then prints per-vertex MSE on centred shapes, divided by the identity's (y = X).

    tools/heldout-interp.py [--pandas build/pandas] [--data ../shared/data]

Numbers of the shipped models: models/README.md.  Needs numpy."""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

SETS = [("hand", "mh_hand_xl", ["h27", "h28", "h29", "h30"], ["fist"]),
        ("body", "mh_body_xl", ["b15", "b16", "b17", "b18"], ["fight01", "run01"])]
TYPES = {"float": "<f4", "float32": "<f4", "double": "<f8", "float64": "<f8", "uchar": "u1",
         "uint8": "u1", "int": "<i4", "int32": "<i4"}


def read_ply_vertices(path):
    """The vertex positions (nv, 3) of a binary little-endian PLY."""
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii", "replace")
    if "binary_little_endian" not in header:
        sys.exit(f"heldout-interp: {path}: only binary little-endian PLY is read here")
    nv = int(header.split("element vertex ")[1].split()[0])
    block = header.split("element vertex")[1].split("element")[0]
    props = [(ln.split()[2], TYPES[ln.split()[1]]) for ln in block.splitlines()
             if ln.startswith("property")]
    v = np.frombuffer(data, dtype=np.dtype(props), count=nv, offset=end)
    return np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64)


def mse_centred(a, b):
    return float((np.linalg.norm((a - a.mean(0)) - (b - b.mean(0)), axis=1) ** 2).mean())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pandas", default="build/pandas")
    ap.add_argument("--data", default="../shared/data")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for model, dset, subjects, poses in SETS:
            d = os.path.join(a.data, dset)
            ours, lin, ident = [], [], []
            for s in subjects:
                for p in poses:
                    X = read_ply_vertices(f"{d}/templates/{s}_rest.ply")
                    Y = read_ply_vertices(f"{d}/poses/{s}_{p}.ply")
                    out = os.path.join(tmp, f"{model}_{s}_{p}")
                    subprocess.run([a.pandas, "interp", "--model", model, "--source",
                                    f"{d}/templates/{s}_rest.ply", "--target",
                                    f"{d}/poses/{s}_{p}.ply", "--steps", "5", "--out", out,
                                    "--quiet"], check=True)
                    for k, t in ((1, "025"), (2, "050"), (3, "075")):
                        G = read_ply_vertices(f"{d}/poses/{s}_{p}-t{t}.ply")
                        V = read_ply_vertices(f"{out}/interp_{k:03d}.ply")
                        alpha = k / 4
                        ours.append(mse_centred(V, G))
                        lin.append(mse_centred((1 - alpha) * X + alpha * Y, G))
                        ident.append(mse_centred(X, G))
            i = np.mean(ident)
            print(f"{model}: {len(ours)} frames ({', '.join(subjects)}; {', '.join(poses)}): "
                  f"ours {np.mean(ours) / i:.3f}x identity, linear {np.mean(lin) / i:.3f}x "
                  f"(identity MSE {i:.3e})")


if __name__ == "__main__":
    main()
