#!/usr/bin/python3
"""tools/read_safetensors.py — minimal numpy-only safetensors reader (used by tests/test_ckpt_*.c).

Usage: /usr/bin/python3 tools/read_safetensors.py FILE

Parses the file independently of the C code (8-byte LE header length, JSON header, raw LE data)
and prints one line per metadata entry and per tensor, in the file's header order:
    meta <key> <value>
    tensor <name> <dtype> <d0>x<d1>... <sum as %.17g> <first %.17g> <last %.17g>
Exits non-zero with a message on a malformed file.
"""
import json
import struct
import sys

import numpy as np

DTYPES = {"F32": "<f4", "F64": "<f8", "F16": "<f2", "I32": "<i4", "I64": "<i8"}


def main(path):
    with open(path, "rb") as f:
        raw = f.read()
    if len(raw) < 8:
        sys.exit("%s: shorter than the 8-byte header length" % path)
    (n,) = struct.unpack("<Q", raw[:8])
    if 8 + n > len(raw):
        sys.exit("%s: header length %d beyond the file" % (path, n))
    if (8 + n) % 8 != 0:
        sys.exit("%s: data not 8-byte aligned" % path)
    header = json.loads(raw[8:8 + n].decode("utf-8"))
    data = raw[8 + n:]
    for k, v in header.get("__metadata__", {}).items():
        print("meta", k, v)
    end_max = 0
    for name, e in header.items():
        if name == "__metadata__":
            continue
        b, end = e["data_offsets"]
        a = np.frombuffer(data[b:end], dtype=DTYPES[e["dtype"]]).reshape(e["shape"])
        end_max = max(end_max, end)
        flat = a.reshape(-1).astype(np.float64)
        print("tensor", name, e["dtype"], "x".join(str(d) for d in e["shape"]),
              "%.17g" % flat.sum(), "%.17g" % flat[0], "%.17g" % flat[-1])
    if end_max != len(data):
        sys.exit("%s: %d data bytes, tensors cover %d" % (path, len(data), end_max))


if __name__ == "__main__":
    main(sys.argv[1])
