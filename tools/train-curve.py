#!/usr/bin/env python3
"""tools/train-curve.py — the validation curve of a training log, as a table (and an SVG plot).

usage: tools/train-curve.py MODEL.log.jsonl [more logs...] [--svg OUT.svg] [--every N]

Reads the JSONL log written by `pandas train` (docs/model.md "Training"): the validation lines
{"epoch", "step", "val_mse_vertex", "seconds"} and the step lines {"step", "loss", "lr",
"grad_norm", ...}.  Prints, per validation: epoch, step, training seconds, the validation
per-vertex MSE, the best so far, and the mean training loss and the lr of the steps since the
previous validation.  With --svg, writes a plot of validation MSE (log scale) against steps, one
line per log.  Standard library only.
"""
import json
import math
import sys


def read(path):
    vals, steps = [], []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            try:
                o = json.loads(line)
            except json.JSONDecodeError as e:
                sys.exit(f"{path}:{n}: not JSON ({e})")
            (vals if "val_mse_vertex" in o else steps).append(o)
    return vals, steps


def table(path, vals, steps, every):
    print(f"# {path}")
    print(f"{'epoch':>6} {'step':>7} {'seconds':>9} {'val MSE/vertex':>15} {'best':>12} "
          f"{'train loss':>12} {'lr':>9}")
    best, k = math.inf, 0
    for i, v in enumerate(vals):
        seg = []
        while k < len(steps) and steps[k]["step"] <= v["step"]:
            seg.append(steps[k])
            k += 1
        best = min(best, v["val_mse_vertex"])
        if i % every and i != len(vals) - 1:
            continue
        loss = sum(s["loss"] for s in seg) / len(seg) if seg else float("nan")
        lr = seg[-1].get("lr", float("nan")) if seg else float("nan")
        print(f"{v['epoch']:>6} {v['step']:>7} {v.get('seconds', float('nan')):>9.1f} "
              f"{v['val_mse_vertex']:>15.6g} {best:>12.6g} {loss:>12.6g} {lr:>9.3g}")
    if not vals:
        print("(no validation in this log)")


def svg(out, curves):
    W, H, L, B = 640, 400, 70, 40
    pts = [(s, v) for _, c in curves for s, v in c if v > 0]
    if not pts:
        sys.exit("--svg: no validation points")
    x1 = max(s for s, _ in pts) or 1
    y0, y1 = math.log10(min(v for _, v in pts)), math.log10(max(v for _, v in pts))
    if y1 - y0 < 1e-9:
        y1 = y0 + 1
    X = lambda s: L + (W - L - 20) * s / x1
    Y = lambda v: 20 + (H - 20 - B) * (y1 - math.log10(v)) / (y1 - y0)
    colors = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]
    o = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
         f'font-family="sans-serif" font-size="12">',
         f'<rect width="{W}" height="{H}" fill="white"/>',
         f'<line x1="{L}" y1="{H-B}" x2="{W-20}" y2="{H-B}" stroke="black"/>',
         f'<line x1="{L}" y1="20" x2="{L}" y2="{H-B}" stroke="black"/>',
         f'<text x="{(W+L)//2}" y="{H-8}" text-anchor="middle">training steps</text>',
         f'<text x="14" y="{H//2}" transform="rotate(-90 14 {H//2})" text-anchor="middle">'
         f'validation MSE / vertex (log)</text>']
    for e in range(math.floor(y0), math.ceil(y1) + 1):
        for m in (1, 2, 5):
            v = m * 10 ** e
            if y0 - 1e-9 <= math.log10(v) <= y1 + 1e-9:
                o.append(f'<text x="{L-4}" y="{Y(v)+4:.1f}" text-anchor="end">{v:.0e}</text>')
    for t in range(0, 6):
        s = x1 * t / 5
        o.append(f'<text x="{X(s):.1f}" y="{H-B+14}" text-anchor="middle">{s:.0f}</text>')
    for i, (name, c) in enumerate(curves):
        col = colors[i % len(colors)]
        d = " ".join(f"{X(s):.1f},{Y(v):.1f}" for s, v in c if v > 0)
        o.append(f'<polyline fill="none" stroke="{col}" stroke-width="2" points="{d}"/>')
        o.append(f'<text x="{W-24}" y="{34+16*i}" text-anchor="end" fill="{col}">{name}</text>')
    o.append("</svg>")
    with open(out, "w") as f:
        f.write("\n".join(o) + "\n")


def main(argv):
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if argv else 2
    out, every, logs = None, 1, []
    it = iter(argv)
    for a in it:
        if a == "--svg":
            out = next(it, None)
        elif a == "--every":
            every = max(1, int(next(it, "1")))
        else:
            logs.append(a)
    curves = []
    for p in logs:
        vals, steps = read(p)
        table(p, vals, steps, every)
        curves.append((p.rsplit("/", 1)[-1].replace(".log.jsonl", ""),
                       [(v["step"], v["val_mse_vertex"]) for v in vals]))
    if out:
        svg(out, curves)
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
