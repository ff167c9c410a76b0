#!/usr/bin/python3
"""tools/heldout-edits.py — what a user gets from a trained model on held-out subjects, against
the truth of ../shared/data and the obvious alternatives, in one command:

  * self: deform of X into X itself (must return X);
  * partial edits against every part-only truth (a region of a full pose, the rest at rest),
    with the full pose of the same subject and with the same pose of another subject (partial
    transfer), beside copying the full pose's vertices inside the mask;
  * transfer: a pose of another identity decoded on the subject, beside reconstructing the
    same pose from the subject's own posed mesh (deform), against the subject's true pose;
  * interpolation against the true in-between frames (<pose>-t025/-t050/-t075), beside linear
    vertex blending (1 - t) X + t Y and the endpoint-keeping path D(t z) + t (Y - D(z)) (Y
    itself at t = 1) (faces: blendshape sequences are linear in the vertices,
    so linear blending is exact there and the row says so);
  * self-intersections (faces: lips and lids): intersecting face pairs of each partial edit,
    beside the truth's.

    tools/heldout-edits.py --model MODEL.safetensors --set hand|body|face [--data DIR]
                           [--subjects h27,h28] [--other h28] [--json OUT.json]

Definitions (the same as `pandas partial --report`): inside = the vertices all of whose faces
are in the mask, outside = the vertices with no face in the mask; errors are mean Euclidean
vertex distances (metres) on the anchored output, not centred; "of motion" divides by the
truth's mean displacement from X inside.  Reconstruction MSEs are per-vertex, on shapes centred
at their centroid, beside the identity's (y = X).  Decoding: residual, the editing commands'
default (equal to plain for a model with the exact zero code); frame: parent.  Needs numpy
(Debian python3-numpy) and build/libpandas.so (python/pandasmesh)."""
import argparse
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "python"))
import pandasmesh as pm  # noqa: E402

# set: folder, template name, pose folder, subjects, other subject per subject,
#      partial edits (full pose, part-only truth, mask), sequences, transfer poses
SETS = {
    "hand": dict(folder="mh_hand_xl", rest="rest", poses="poses",
                 subjects=["h27", "h28", "h29", "h30"],
                 partial=[("fist", "index-flex", "index"), ("fist", "middle-flex", "middle"),
                          ("fist", "ring-flex", "ring"), ("fist", "pinky-flex", "pinky")],
                 sequences=["fist"],
                 transfer=["fist", "claw", "ok", "peace", "point", "spread", "thumbsup"],
                 linear_sequences=False),
    "body": dict(folder="mh_body_xl", rest="rest", poses="poses",
                 subjects=["b15", "b16", "b17", "b18"],
                 partial=[("fly01", "fly01-larmonly", "larm"), ("fight01", "fight01-armsonly", "arms"),
                          ("standing05", "standing05-rarmonly", "rarm"),
                          ("benchmark", "benchmark-armsonly", "arms"),
                          ("run01", "run01-legsonly", "legs"), ("sit01", "sit01-legsonly", "legs")],
                 sequences=["fight01", "run01"],
                 transfer=["fly01", "fight01", "run01", "sit01", "standing05", "tpose"],
                 linear_sequences=False),
    "face": dict(folder="ict_face_xl", rest="neutral", poses="expressions",
                 subjects=["f27", "f28", "f29", "f30"],
                 partial=[("anger", "anger-rightonly", "right"),
                          ("surprise", "surprise-leftonly", "left"),
                          ("frown", "frown-browsonly", "brows"),
                          ("fear", "fear-mouthonly", "mouth"),
                          ("wink-left", "wink-left-eyesonly", "eyes")],
                 sequences=["smile", "anger"],
                 transfer=["anger", "smile", "surprise", "jawopen", "pucker", "blink", "sad"],
                 linear_sequences=True),
}


def centred_mse(a, b):
    """Per-vertex MSE of two (nv, 3) arrays after centring each at its centroid."""
    d = (a - a.mean(0)) - (b - b.mean(0))
    return float((d * d).sum(1).mean())


def inside_outside(F, face_in):
    """Vertex masks: inside = every incident face in the mask; outside = no incident face."""
    nv = int(F.max()) + 1
    cnt = np.zeros(nv)
    hit = np.zeros(nv)
    np.add.at(cnt, F.ravel(), 1)
    np.add.at(hit, F.ravel(), np.repeat(face_in.astype(float), 3))
    return (hit == cnt) & (cnt > 0), hit == 0


def _seg_tri(p, q, a, b, c):
    """Whether segments p-q (n, 3) cross triangles abc (n, 3 each), strictly inside both."""
    e1, e2, d = b - a, c - a, q - p
    h = np.cross(d, e2)
    det = (e1 * h).sum(1)
    ok = np.abs(det) > 1e-20
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = p - a
    u = (s * h).sum(1) * inv
    qv = np.cross(s, e1)
    v = (d * qv).sum(1) * inv
    t = (e2 * qv).sum(1) * inv
    eps = 1e-9
    return ok & (u > eps) & (v > eps) & (u + v < 1 - eps) & (t > eps) & (t < 1 - eps)


def self_intersections(V, F, faces=None):
    """Number of pairs of faces (no shared vertex) whose triangles cross: an edge of one passes
    through the other.  faces: restrict the first face of a pair to these (e.g. the mouth)."""
    T = V[F]
    lo, hi = T.min(1), T.max(1)
    rows = np.arange(len(F)) if faces is None else np.asarray(faces)
    pairs = []
    for c0 in range(0, len(rows), 256):
        r = rows[c0:c0 + 256]
        ov = np.all((lo[r, None, :] <= hi[None, :, :]) & (hi[r, None, :] >= lo[None, :, :]), 2)
        i, j = np.nonzero(ov)
        i = r[i]
        keep = i < j if faces is None else i != j
        i, j = i[keep], j[keep]
        share = (F[i][:, :, None] == F[j][:, None, :]).any((1, 2))
        pairs.append(np.stack([i[~share], j[~share]], 1))
    P = np.concatenate(pairs) if pairs else np.zeros((0, 2), int)
    if faces is not None:   # a pair found from both ends once
        P = np.unique(np.sort(P, 1), axis=0)
    if len(P) == 0:
        return 0
    A, B = T[P[:, 0]], T[P[:, 1]]
    hit = np.zeros(len(P), bool)
    for k in range(3):
        p, q = A[:, k], A[:, (k + 1) % 3]
        hit |= _seg_tri(p, q, B[:, 0], B[:, 1], B[:, 2])
        p, q = B[:, k], B[:, (k + 1) % 3]
        hit |= _seg_tri(p, q, A[:, 0], A[:, 1], A[:, 2])
    return int(hit.sum())


class Subject:
    def __init__(self, model, cfg, data, sid, cache):
        self.sid = sid
        d = os.path.join(data, cfg["folder"])
        self.dir = d
        self.poses_dir = os.path.join(d, cfg["poses"])
        self.X = pm.Mesh.read(os.path.join(d, "templates", f"{sid}_{cfg['rest']}.ply"))
        self.X.prepare(model.k_eig, cache)
        self.src = model.source(self.X)
        self.meshes = {}
        self.cache = cache
        self.k = model.k_eig

    def mesh(self, pose):
        if pose not in self.meshes:
            m = pm.Mesh.read(os.path.join(self.poses_dir, f"{self.sid}_{pose}.ply"))
            m.prepare(self.k, self.cache)
            self.meshes[pose] = m
        return self.meshes[pose]

    def has(self, pose):
        return os.path.exists(os.path.join(self.poses_dir, f"{self.sid}_{pose}.ply"))


def evaluate(model, cfg, data, subjects, others, cache, masks_dir):
    res = {"self": [], "partial": [], "transfer": [], "interp": []}
    subj = {s: Subject(model, cfg, data, s, cache) for s in set(subjects) | set(others.values())}
    for s in subjects:
        S, O = subj[s], subj[others[s]]
        XV = S.X.vertices
        F = S.X.faces
        # X -> X
        Vs = S.src.deform(S.src.code(S.X))
        res["self"].append({"subject": s, "mse": float(((Vs - XV) ** 2).sum(1).mean())})
        # partial edits
        for full, truth, mname in cfg["partial"]:
            if not (S.has(full) and S.has(truth) and O.has(full)):
                continue
            mpath = os.path.join(masks_dir, f"{mname}.npy")
            m = S.src.mask_read(mpath)
            inside, outside = inside_outside(F, m > 0.5)
            Tv = S.mesh(truth).vertices
            Yv = S.mesh(full).vertices
            motion = float(np.linalg.norm(Tv - XV, axis=1)[inside].mean())
            row = {"subject": s, "pose": full, "truth": truth, "mask": mname, "motion": motion}
            zs = S.src.code(S.mesh(full))
            outs = {
                "same": S.src.partial(zs, 1.0, m),
                "other": S.src.transfer(O.src, O.mesh(full), 1.0, m),
            }
            touch = np.zeros(len(XV), bool)
            touch[F[m > 0.5].ravel()] = True
            copy = XV.copy()
            copy[touch] = Yv[touch]
            outs["copy"] = copy
            for k, V in outs.items():
                e = np.linalg.norm(V - Tv, axis=1)
                row[k + "_in"] = float(e[inside].mean())
                row[k + "_out"] = float(e[outside].mean())
            if cfg is SETS["face"]:
                mouth = np.load(os.path.join(masks_dir, "mouth.npy"))
                eyes = np.load(os.path.join(masks_dir, "eyes.npy"))
                sel = np.concatenate([mouth, eyes])
                row["isect_truth"] = self_intersections(Tv, F, sel)
                row["isect_same"] = self_intersections(outs["same"], F, sel)
                row["isect_other"] = self_intersections(outs["other"], F, sel)
            res["partial"].append(row)
        # transfer against reconstruction
        for p in cfg["transfer"]:
            if not (S.has(p) and O.has(p)):
                continue
            Yv = S.mesh(p).vertices
            Vt = S.src.transfer(O.src, O.mesh(p))
            Vd = S.src.deform(S.src.code(S.mesh(p)))
            trivial = XV + (O.mesh(p).vertices - O.X.vertices)
            res["transfer"].append({"subject": s, "from": others[s], "pose": p,
                                    "transfer": centred_mse(Vt, Yv), "deform": centred_mse(Vd, Yv),
                                    "displacement": centred_mse(trivial, Yv),
                                    "identity": centred_mse(XV, Yv)})
        # interpolation
        for p in cfg["sequences"]:
            if not S.has(p):
                continue
            zs = S.src.code(S.mesh(p))
            Yv = S.mesh(p).vertices
            V1 = S.src.interp(zs, 1.0)   # the decoded endpoint: its error is carried along
            for t in (0.25, 0.5, 0.75):
                fr = f"{p}-t{int(round(t * 100)):03d}"
                if not S.has(fr):
                    continue
                Tv = S.mesh(fr).vertices
                Vi = S.src.interp(zs, t)
                lin = (1 - t) * XV + t * Yv
                keep = Vi + t * (Yv - V1)   # endpoint-keeping: alpha = 1 gives Y itself
                res["interp"].append({"subject": s, "pose": p, "t": t,
                                      "model": centred_mse(Vi, Tv), "linear": centred_mse(lin, Tv),
                                      "keep": centred_mse(keep, Tv),
                                      "identity": centred_mse(XV, Tv)})
    return res


def mean(rows, k):
    v = [r[k] for r in rows if k in r]
    return float(np.mean(v)) if v else float("nan")


def report(res, cfg, args):
    out = []
    out.append(f"# held-out edits: model {args.model}, set {args.set}, subjects {','.join(args.subjects)}")
    out.append("")
    out.append("deform of X into X: per-vertex MSE " +
               ", ".join(f"{r['subject']} {r['mse']:.2e}" for r in res["self"]) + " m^2")
    P = res["partial"]
    if P:
        out.append("")
        out.append("## partial edits against the part-only truths (mean error, m; / = of the motion inside)")
        out.append("| subject | pose | mask | motion in | same-identity in | out | other-identity in | out | copy inside | out |"
                   + (" isect truth / same / other |" if "isect_truth" in P[0] else ""))
        out.append("|---|---|---|---|---|---|---|---|---|---|" + ("---|" if "isect_truth" in P[0] else ""))
        for r in P:
            line = (f"| {r['subject']} | {r['pose']} | {r['mask']} | {r['motion']:.4f} | "
                    f"{r['same_in']:.4f} ({r['same_in'] / r['motion']:.2f}) | {r['same_out']:.5f} | "
                    f"{r['other_in']:.4f} ({r['other_in'] / r['motion']:.2f}) | {r['other_out']:.5f} | "
                    f"{r['copy_in']:.4f} ({r['copy_in'] / r['motion']:.2f}) | {r['copy_out']:.5f} |")
            if "isect_truth" in r:
                line += f" {r['isect_truth']} / {r['isect_same']} / {r['isect_other']} |"
            out.append(line)
        rel = lambda k: float(np.mean([r[k] / r["motion"] for r in P]))  # noqa: E731
        out.append("")
        out.append(f"mean of (error inside / motion inside): same identity **{rel('same_in'):.3f}**, "
                   f"other identity **{rel('other_in'):.3f}**, copy inside {rel('copy_in'):.3f}; "
                   f"error outside / motion inside: same {float(np.mean([r['same_out'] / r['motion'] for r in P])):.3f}, "
                   f"other {float(np.mean([r['other_out'] / r['motion'] for r in P])):.3f}")
    T = res["transfer"]
    if T:
        out.append("")
        tr, de, di, idn = (mean(T, k) for k in ("transfer", "deform", "displacement", "identity"))
        out.append(f"## transfer ({len(T)} poses): MSE transfer {tr:.3e}, reconstruction from the subject's own "
                   f"pose {de:.3e}, ratio **{tr / de:.2f}**; adding the other identity's displacement "
                   f"{di:.3e}; identity {idn:.3e}")
    I = res["interp"]
    if I:
        out.append("")
        mo, li, idn, ke = (mean(I, k) for k in ("model", "linear", "identity", "keep"))
        note = (" (these sequences are linear in the vertices: linear blending is exact by construction)"
                if cfg["linear_sequences"] else "")
        out.append(f"## interpolation ({len(I)} frames): MSE model {mo:.3e} ({mo / idn:.3f}x identity), "
                   f"linear blending {li:.3e} ({li / idn:.3f}x), model / linear **{mo / li:.2f}**; "
                   f"endpoint-keeping path D(t z) + t (Y - D(z)) {ke:.3e}, / linear **{ke / li:.2f}**" + note)
        per = {}
        for r in I:
            per.setdefault((r["subject"], r["pose"]), []).append(r)
        worse = [k for k, v in per.items() if mean(v, "model") > mean(v, "linear")]
        out.append(f"sequences where the model is worse than linear blending: {len(worse)} of {len(per)}"
                   + (" (" + ", ".join(f"{a} {b}" for a, b in worse) + ")" if worse else ""))
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", required=True, help="a .safetensors model")
    ap.add_argument("--set", required=True, choices=sorted(SETS))
    ap.add_argument("--data", default=os.path.join(HERE, "..", "..", "shared", "data"))
    ap.add_argument("--subjects", default=None, help="comma-separated (default: the test split)")
    ap.add_argument("--other", default=None,
                    help="comma-separated subject per subject for transfer (default: the next)")
    ap.add_argument("--cache", default=None, help="operator cache (default: pandas' default)")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--json", default=None, help="also write the rows as JSON")
    a = ap.parse_args()
    cfg = SETS[a.set]
    a.subjects = a.subjects.split(",") if a.subjects else cfg["subjects"]
    if a.other:
        others = dict(zip(a.subjects, a.other.split(",")))
    else:
        others = {s: a.subjects[(i + 1) % len(a.subjects)] for i, s in enumerate(a.subjects)}
    if not os.path.isfile(a.model):
        sys.exit(f"heldout-edits: {a.model}: no such model file")
    d = os.path.join(a.data, cfg["folder"])
    if not os.path.isdir(d):
        sys.exit(f"heldout-edits: {d}: no such data folder")
    if a.threads:
        pm.set_threads(a.threads)
    model = pm.Model(a.model, a.cache)
    res = evaluate(model, cfg, a.data, a.subjects, others, a.cache, os.path.join(d, "masks"))
    print(report(res, cfg, a))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
