#!/usr/bin/env python3
"""Test normal maps for benches/fit_bench.sh, as 16-bit RGB PNGs (Filament's tool wants PNG).

    make_map.py SIZE OUT.png [--src normal.jpg] [--crop] [--source auto|pil|procedural]

The real map (a 1024x1024 JPEG) is centre-cropped when SIZE <= its size and tiled (it is
seamless) when larger; --crop forces a centre crop (used for the 64x64 --reference crop).
Without Pillow (or with --source procedural) a periodic procedural field is written instead:
seeded value-noise bumps, 1024x1024 tile, cropped or tiled the same way. Only the standard
library writes the PNG (zlib + struct). Prints the source actually used on stdout.
"""
import argparse
import math
import os
import struct
import sys
import zlib

TILE = 1024


def write_png16(path, width, height, rows):
    """rows: iterable of `height` byte strings, each width*6 bytes (RGB, 16-bit big-endian)."""
    def chunk(tag, data):
        c = struct.pack(">I", len(data)) + tag + data
        return c + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    comp = zlib.compressobj(1)
    parts = []
    n = 0
    for row in rows:
        parts.append(comp.compress(b"\x00" + row))  # filter type 0 per row
        n += 1
    assert n == height, (n, height)
    parts.append(comp.flush())
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 16, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", b"".join(parts)))
        f.write(chunk(b"IEND", b""))
    os.replace(tmp, path)


def to16(row8):
    """8-bit samples -> 16-bit big-endian (v * 257: both bytes equal v)."""
    out = bytearray(2 * len(row8))
    out[0::2] = row8
    out[1::2] = row8
    return bytes(out)


def load_pil(src):
    from PIL import Image  # noqa: raises ImportError when missing

    im = Image.open(src).convert("RGB")
    w, h = im.size
    data = im.tobytes()
    return w, h, [to16(data[y * w * 3:(y + 1) * w * 3]) for y in range(h)]


def procedural_tile(n=TILE, cell=32, seed=7, tilt_deg=25.0):
    """Periodic 3-octave value-noise height field, differentiated -> unit normals (+Y up)."""
    def h(i, j, o):
        x = (i * 73856093) ^ (j * 19349663) ^ (seed + o * 7919) * 83492791
        x &= 0xFFFFFFFF
        x = ((x >> 16) ^ x) * 0x45D9F3B & 0xFFFFFFFF
        x = ((x >> 16) ^ x) * 0x45D9F3B & 0xFFFFFFFF
        return ((x >> 16) ^ x) / 4294967296.0

    octaves = []
    for o in range(3):
        c = cell >> o
        m = n // c  # lattice cells per tile (periodic)
        lat = [[h(i, j, o) for i in range(m)] for j in range(m)]
        octaves.append((c, m, lat, 0.5 ** o))
    s = math.tan(math.radians(tilt_deg)) * cell / 1.5
    # Per-octave 1-D smoothstep tables over one cell.
    tabs = []
    for c, m, lat, amp in octaves:
        f = [((t + 0.5) / c) for t in range(c)]
        sm = [t * t * (3 - 2 * t) for t in f]
        ds = [6 * t * (1 - t) / c for t in f]
        tabs.append((sm, ds))
    rows = []
    for y in range(n):
        row = bytearray(n * 6)
        pre = []
        for (c, m, lat, amp), (sm, ds) in zip(octaves, tabs):
            j = (y // c) % m
            ty = y % c
            pre.append((c, m, lat[j], lat[(j + 1) % m], sm[ty], ds[ty], amp, sm, ds))
        for x in range(n):
            gx = gy = 0.0
            for c, m, r0, r1, sy, dy, amp, sm, ds in pre:
                i = (x // c) % m
                i1 = (i + 1) % m
                tx = x % c
                a, b, cc, d = r0[i], r0[i1], r1[i], r1[i1]
                sx = sm[tx]
                e = a - b - cc + d
                gx += amp * ds[tx] * ((b - a) + e * sy)
                gy += amp * dy * ((cc - a) + e * sx)
            nx, ny, nz = -gx * s, gy * s, 1.0
            inv = 1.0 / math.sqrt(nx * nx + ny * ny + nz * nz)
            struct.pack_into(
                ">HHH", row, x * 6,
                int((nx * inv * 0.5 + 0.5) * 65535 + 0.5),
                int((ny * inv * 0.5 + 0.5) * 65535 + 0.5),
                int((nz * inv * 0.5 + 0.5) * 65535 + 0.5),
            )
        rows.append(bytes(row))
    return n, n, rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("size", type=int)
    ap.add_argument("out")
    ap.add_argument("--src", default=None)
    ap.add_argument("--crop", action="store_true")
    ap.add_argument("--source", default="auto", choices=["auto", "pil", "procedural"])
    ap.add_argument("--cache", default=None, help="procedural tile cache (16-bit rows, raw)")
    a = ap.parse_args()

    used = None
    if a.source in ("auto", "pil") and a.src and os.path.exists(a.src):
        try:
            w, h, rows = load_pil(a.src)
            used = "real:%s (Pillow, 8-bit JPEG widened to 16-bit)" % a.src
        except ImportError:
            if a.source == "pil":
                sys.exit("make_map.py: Pillow is not installed")
    if used is None:
        if a.cache and os.path.exists(a.cache):
            with open(a.cache, "rb") as f:
                raw = f.read()
            w = h = TILE
            rows = [raw[y * w * 6:(y + 1) * w * 6] for y in range(h)]
        else:
            w, h, rows = procedural_tile()
            if a.cache:
                with open(a.cache + ".tmp", "wb") as f:
                    f.write(b"".join(rows))
                os.replace(a.cache + ".tmp", a.cache)
        used = "procedural (periodic value-noise bumps, 3 octaves, 25 deg, 16-bit)"

    n = a.size
    if n <= min(w, h):
        x0, y0 = (w - n) // 2, (h - n) // 2
        out_rows = (rows[y0 + y][x0 * 6:(x0 + n) * 6] for y in range(n))
        how = "centre crop %dx%d of %dx%d" % (n, n, w, h)
    elif a.crop:
        sys.exit("make_map.py: crop %d larger than source %dx%d" % (n, w, h))
    else:
        reps = -(-n // w)
        tiled = [(r * reps)[: n * 6] for r in rows]
        out_rows = (tiled[y % h] for y in range(n))
        how = "tiled %dx%d from %dx%d" % (n, n, w, h)
    write_png16(a.out, n, n, out_rows)
    print("%s; %s" % (used, how))


if __name__ == "__main__":
    main()
