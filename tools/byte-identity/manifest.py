#!/usr/bin/env python3
"""Prints `sha256  path` for every output under DIR, normalized so that two runs that differ
only in timings (or in the order an EXR writer emitted its chunks) hash the same."""
import hashlib, json, os, re, struct, sys

TIME_KEY = re.compile(r"(seconds|_ms|secs|timings?|adapter|elapsed|texels_per_second)$")
NUM_UNIT = re.compile(r"\d+(\.\d+)?(e-?\d+)? ?(s|ms|texels/s)\b")
LAST_TD = re.compile(r'<td class="num">[^<]*</td>(\s*</tr>)')


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if not TIME_KEY.search(k)}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


def text(data):
    out, timing_table = [], False
    for line in data.decode(errors="replace").splitlines():
        if "texels/s" in line:
            timing_table = True  # the fit report: its last column is a speed
        elif not line.strip():
            timing_table = False
        elif timing_table:
            line = line.rsplit(None, 1)[0]
        out.append(NUM_UNIT.sub("<t>", line))
    return "\n".join(out).encode()


def exr(data):
    """Header bytes, then the chunks sorted by their coordinates (offset table dropped)."""
    pos = 8
    attrs = {}
    while data[pos] != 0:
        name_end = data.index(0, pos)
        type_end = data.index(0, name_end + 1)
        (size,) = struct.unpack_from("<i", data, type_end + 1)
        name = data[pos:name_end].decode()
        attrs[name] = data[type_end + 5:type_end + 5 + size]
        pos = type_end + 5 + size
    header = data[:pos + 1]
    table = pos + 1
    offsets, p = [], table
    while not offsets or p < min(offsets):
        offsets.append(struct.unpack_from("<Q", data, p)[0])
        p += 8
    tiled = "tiles" in attrs
    chunks = []
    for o in offsets:
        if tiled:
            coords = struct.unpack_from("<iiii", data, o)
            (size,) = struct.unpack_from("<i", data, o + 16)
            body = data[o + 20:o + 20 + size]
        else:
            coords = struct.unpack_from("<i", data, o)
            (size,) = struct.unpack_from("<i", data, o + 4)
            body = data[o + 8:o + 8 + size]
        chunks.append((coords, body))
    chunks.sort()
    return header + b"".join(struct.pack("<%di" % len(c), *c) + b for c, b in chunks)


def normalized(path, data):
    if path.endswith((".json", ".out")):
        try:
            return json.dumps(strip(json.loads(data)), sort_keys=True).encode()
        except ValueError:
            return text(data)
    if path.endswith(".txt"):
        return text(data)
    if path.endswith(".html"):
        return text(LAST_TD.sub(r"<td>t</td>\1", data.decode(errors="replace")).encode())
    if path.endswith(".exr"):
        return exr(data)
    return data


root = sys.argv[1]
lines = []
for d, _, files in os.walk(root):
    for f in files:
        p = os.path.join(d, f)
        if p.endswith(".err") or f == "MANIFEST":
            continue
        data = open(p, "rb").read()
        lines.append((os.path.relpath(p, root), hashlib.sha256(normalized(p, data)).hexdigest()))
for p, h in sorted(lines):
    print(f"{h}  {p}")
