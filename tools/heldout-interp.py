#!/usr/bin/env python3
"""tools/heldout-interp.py — the shipped models' latent interpolation on held-out subjects
against the ground-truth frames of ../shared/data (every joint slerped from rest at t = 0.25,
0.5, 0.75: `<subject>_<pose>-t025/-t050/-t075`), beside linear vertex interpolation
(1 - t) X + t Y.  Runs `pandas interp --steps 5` (residual decoding) per subject and sequence,
then prints per-vertex MSE on centred shapes, divided by the identity's (y = X).

    tools/heldout-interp.py [--pandas build/pandas] [--data ../shared/data]

Numbers of the shipped models: models/README.md.  Needs numpy and `make` (build/libpandas.so,
read through python/pandasmesh)."""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
import pandasmesh  # noqa: E402  (python/pandasmesh, over build/libpandas.so)

SETS = [("hand", "mh_hand_xl", ["h27", "h28", "h29", "h30"], ["fist"]),
        ("body", "mh_body_xl", ["b15", "b16", "b17", "b18"], ["fight01", "run01"])]


def read_vertices(path):
    """The vertex positions (nv, 3) of a mesh file, through the project's own reader."""
    return pandasmesh.Mesh.read(path).vertices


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
                    X = read_vertices(f"{d}/templates/{s}_rest.ply")
                    Y = read_vertices(f"{d}/poses/{s}_{p}.ply")
                    out = os.path.join(tmp, f"{model}_{s}_{p}")
                    subprocess.run([a.pandas, "interp", "--model", model, "--source",
                                    f"{d}/templates/{s}_rest.ply", "--target",
                                    f"{d}/poses/{s}_{p}.ply", "--steps", "5", "--out", out,
                                    "--quiet"], check=True)
                    for k, t in ((1, "025"), (2, "050"), (3, "075")):
                        G = read_vertices(f"{d}/poses/{s}_{p}-t{t}.ply")
                        V = read_vertices(f"{out}/interp_{k:03d}.ply")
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
