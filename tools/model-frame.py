#!/usr/bin/env python3
"""tools/model-frame.py — adds the frame.* metadata (src/model/frame.h, docs/formats.md "Model
frame") to a checkpoint trained before `pandas train` recorded it, from the templates of its
training subjects; the tensors (every byte after the header) are kept byte-identical.

  python3 tools/model-frame.py MODEL.safetensors DATA_NAME TEMPLATE.ply...

Statistics as pn_model_frame_of_meshes computes them: medians over the templates of the
bounding-box diagonal, of each mesh's median edge length (3 per face) and of the per-axis extents
over the diagonal; topology and FNV-1a 64 of the face list (int32 little-endian) when all share
it.  Standard library only; binary little-endian or ASCII PLY with triangle faces."""
import json
import math
import struct
import sys

TYPES = {'char': 'b', 'uchar': 'B', 'short': 'h', 'ushort': 'H', 'int': 'i', 'uint': 'I',
         'float': 'f', 'double': 'd', 'int8': 'b', 'uint8': 'B', 'int16': 'h', 'uint16': 'H',
         'int32': 'i', 'uint32': 'I', 'float32': 'f', 'float64': 'd'}


def read_ply(path):
    """(V, F): V a list of (x, y, z) floats, F a list of (a, b, c) vertex indices."""
    data = open(path, 'rb').read()
    end = data.index(b'end_header\n') + len(b'end_header\n')
    header = data[:end].decode('ascii').split('\n')
    elements, fmt = [], None
    for line in header:
        t = line.split()
        if not t:
            continue
        if t[0] == 'format':
            fmt = t[1]
        elif t[0] == 'element':
            elements.append([t[1], int(t[2]), []])
        elif t[0] == 'property':
            elements[-1][2].append(t[1:])
    if fmt != 'binary_little_endian':
        sys.exit(f'{path}: only binary_little_endian PLY is supported here')
    off, V, F = end, [], []
    for name, n, props in elements:
        for _ in range(n):
            row = []
            for p in props:
                if p[0] == 'list':
                    (c,) = struct.unpack_from('<' + TYPES[p[1]], data, off)
                    off += struct.calcsize(TYPES[p[1]])
                    f = '<' + TYPES[p[2]] * c
                    row.append(struct.unpack_from(f, data, off))
                    off += struct.calcsize(f)
                else:
                    (x,) = struct.unpack_from('<' + TYPES[p[0]], data, off)
                    off += struct.calcsize(TYPES[p[0]])
                    row.append(x)
            if name == 'vertex':
                V.append(tuple(float(x) for x in row[:3]))
            elif name == 'face':
                if len(row[0]) != 3:
                    sys.exit(f'{path}: a face is not a triangle')
                F.append(row[0])
    return V, F


def median(x):
    x = sorted(x)
    n = len(x)
    return x[n // 2] if n % 2 else 0.5 * (x[n // 2 - 1] + x[n // 2])


def face_hash(F):
    h = 1469598103934665603
    for f in F:
        for v in f:
            for b in struct.pack('<i', v):
                h ^= b
                h = (h * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def frame_of(paths):
    diags, edges, ext, topo = [], [], [[], [], []], None
    for p in paths:
        V, F = read_ply(p)
        lo = [min(v[c] for v in V) for c in range(3)]
        hi = [max(v[c] for v in V) for c in range(3)]
        e = [hi[c] - lo[c] for c in range(3)]
        d = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        diags.append(d)
        for c in range(3):
            ext[c].append(e[c] / d)
        ls = []
        for f in F:
            for k in range(3):
                a, b = V[f[k]], V[f[(k + 1) % 3]]
                ls.append(math.sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                                    (a[2] - b[2]) * (a[2] - b[2])))
        edges.append(median(ls))
        t = (len(V), len(F), face_hash(F))
        topo = t if topo is None or topo == t else (0, 0, 0)
    return {'frame.units': 'm', 'frame.up': 'y', 'frame.diagonal': repr(median(diags)),
            'frame.edge': repr(median(edges)),
            'frame.extent': ','.join('%.6f' % median(x) for x in ext),
            'frame.vertices': str(topo[0]), 'frame.faces': str(topo[1]),
            'frame.face_hash': '%016x' % topo[2]}


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__.split('\n\n')[1])
    model, name, paths = sys.argv[1], sys.argv[2], sys.argv[3:]
    blob = open(model, 'rb').read()
    (n,) = struct.unpack_from('<Q', blob, 0)
    header = json.loads(blob[8:8 + n])
    tensors = blob[8 + n:]
    meta = header.setdefault('__metadata__', {})
    meta.update(frame_of(paths))
    meta['data.name'] = name
    text = json.dumps(header, separators=(',', ':')).encode()
    text += b' ' * (-(8 + len(text)) % 8)   # keep the data section 8-byte aligned
    out = struct.pack('<Q', len(text)) + text + tensors
    assert out[8 + len(text):] == tensors
    open(model + '.tmp', 'wb').write(out)
    import os
    os.replace(model + '.tmp', model)
    print(f'{model}: ' + ', '.join(f'{k}={meta[k]}' for k in sorted(meta) if k.startswith('frame.')))


if __name__ == '__main__':
    main()
