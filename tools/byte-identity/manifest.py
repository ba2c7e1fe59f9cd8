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
    """The decoded pixels (channel names, size, then every channel's f32 values in row order),
    so that scan-line and tiled files, and chunks in any order, of the same image hash alike.
    32-bit float, uncompressed or RLE (what mipfit and the `image` crate write)."""
    pos, attrs = 8, {}
    while data[pos] != 0:
        name_end = data.index(0, pos)
        type_end = data.index(0, name_end + 1)
        (size,) = struct.unpack_from("<i", data, type_end + 1)
        attrs[data[pos:name_end].decode()] = data[type_end + 5:type_end + 5 + size]
        pos = type_end + 5 + size
    compression = attrs["compression"][0]
    if compression not in (0, 1):  # none, RLE
        return data
    chans, c = [], attrs["channels"]
    while c[0] != 0:
        e = c.index(0)
        chans.append(c[:e].decode())
        c = c[e + 1 + 16:]
    x0, y0, x1, y1 = struct.unpack("<iiii", attrs["dataWindow"])
    w, h = x1 - x0 + 1, y1 - y0 + 1
    planes = [[0.0] * (w * h) for _ in chans]
    lines_per_chunk = 1

    def unpack(body, raw_size):
        if compression == 0 or len(body) >= raw_size:
            return body
        t, i = bytearray(), 0  # RLE runs, then the predictor, then the byte interleave
        while i < len(body):
            n = struct.unpack_from("b", body, i)[0]
            if n < 0:
                t += body[i + 1:i + 1 - n]
                i += 1 - n
            else:
                t += bytes([body[i + 1]]) * (n + 1)
                i += 2
        for k in range(1, len(t)):
            t[k] = (t[k - 1] + t[k] - 128) & 0xFF
        half = (len(t) + 1) // 2
        out = bytearray(len(t))
        out[0::2], out[1::2] = t[:half], t[half:]
        return bytes(out)
    offsets, p = [], pos + 1
    while not offsets or p < min(offsets):
        offsets.append(struct.unpack_from("<Q", data, p)[0])
        p += 8
    if "tiles" in attrs:
        tw, th = struct.unpack_from("<II", attrs["tiles"])
        for o in offsets:
            tx, ty, _, _, size = struct.unpack_from("<iiiii", data, o)
            rows = min(th, h - ty * th)
            cols = min(tw, w - tx * tw)
            block, q = unpack(data[o + 20:o + 20 + size], rows * cols * 4 * len(chans)), 0
            for r in range(rows):
                for ch in planes:
                    vals = struct.unpack_from("<%df" % cols, block, q)
                    q += 4 * cols
                    base = (ty * th + r) * w + tx * tw
                    ch[base:base + cols] = vals
    else:
        for o in offsets:
            y, size = struct.unpack_from("<ii", data, o)
            rows = min(lines_per_chunk, y1 + 1 - y)
            block, q = unpack(data[o + 8:o + 8 + size], rows * w * 4 * len(chans)), 0
            for r in range(rows):
                for ch in planes:
                    vals = struct.unpack_from("<%df" % w, block, q)
                    q += 4 * w
                    base = (y - y0 + r) * w
                    ch[base:base + w] = vals
    out = ",".join(chans).encode() + struct.pack("<ii", w, h)
    return out + b"".join(struct.pack("<%df" % len(ch), *ch) for ch in planes)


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
