"""Batch throughput: the same jobs serially (`mipfit.batch`, jobs=1) and on a Dask
LocalCluster of 1 and 2 worker processes, interleaved round after round, each run on an empty
cache. Prints a Markdown table and the cost of a 10 000-map library, extrapolated from the
measured per-job fit seconds.

Needs a Python with the package, dask[distributed] and Pillow, e.g. the venv the test makes:

    cargo test -p mipfit-cli --test python_package      # builds target/tmp/mipfit-py-venv
    target/tmp/mipfit-py-venv/bin/pip install pillow
    target/tmp/mipfit-py-venv/bin/python benches/dask_throughput.py [--size 256] [--maps 8]

The maps are crops of the real rock normal map (ambientCG Rock058, ../shared/data), each at
another offset so that every job hashes differently.
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import mipfit

ROOT = Path(__file__).resolve().parents[1]
ROCK = ROOT.parent / "shared" / "data" / "ambientcg-simonwadsack" / "rock" / "normal.jpg"


def make_maps(folder, n, size):
    """n crops of size² from the rock map, saved as PNG by Pillow."""
    from PIL import Image

    img = np.asarray(Image.open(ROCK).convert("RGB"))
    h, w, _ = img.shape
    paths = []
    for i in range(n):
        y = (i * 97) % (h - size)
        x = (i * 211) % (w - size)
        p = folder / f"map{i:02}_normal.png"
        Image.fromarray(img[y:y + size, x:x + size]).save(p)
        paths.append(p)
    return paths


def run(kind, source, out, options):
    """One batch run on an empty cache; returns (wall seconds, per-job fit seconds)."""
    t = time.monotonic()
    if kind == "serial":
        rep = mipfit.batch(source, out, jobs=1, options=options)
    else:
        from distributed import Client, LocalCluster

        with LocalCluster(n_workers=kind, processes=True, threads_per_worker=1,
                          host="127.0.0.1", dashboard_address=None) as cluster, \
                Client(cluster) as client:
            client.wait_for_workers(kind)
            t = time.monotonic()  # the cluster's start-up is not the jobs' cost
            rep = mipfit.batch(source, out, options=options, client=client)
    wall = time.monotonic() - t
    assert rep["summary"]["failed"] == 0, rep
    return wall, [j["fit_seconds"] for j in rep["jobs"]]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--maps", type=int, default=8)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--image", action="store_true",
                    help="also the image measure per job (off: the fit alone is timed)")
    a = ap.parse_args()
    options = {"brdf": "ggx", "image": a.image}
    kinds = ["serial", 1, 2]
    walls = {k: [] for k in kinds}
    fits = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = tmp / "maps"
        src.mkdir()
        make_maps(src, a.maps, a.size)
        for r in range(a.rounds):
            for k in kinds:
                out = tmp / f"out-{k}-{r}"
                wall, f = run(k, str(src), str(out), options)
                walls[k].append(wall)
                if k == "serial":
                    fits.extend(f)
                print(f"round {r} {k}: {wall:.2f} s", file=sys.stderr)
    med = {k: statistics.median(v) for k, v in walls.items()}
    per_job = statistics.median(fits)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}; commit {commit}; {a.maps} maps of {a.size}², "
          f"GGX, image measure {'on' if a.image else 'off'}; median of {a.rounds} rounds")
    print()
    print("| run | wall s | maps/min | ÷ serial |")
    print("|---|---|---|---|")
    for k in kinds:
        name = "serial (mipfit.batch, jobs=1)" if k == "serial" else f"LocalCluster, {k} worker(s)"
        print(f"| {name} | {med[k]:.2f} | {60 * a.maps / med[k]:.1f} | "
              f"{med[k] / med['serial']:.2f} |")
    print()
    texels = a.size * a.size
    print(f"median fit per job: {per_job:.3f} s for {a.size}² "
          f"({texels / per_job / 1e3:.1f} ktexel/s on {os.cpu_count()} cores)")
    print()
    print("A 10 000-map library, from that rate (the fit is linear in texels; a 2K map is "
          f"{2048 * 2048 // texels}× this one):")
    print()
    print("| maps | machines like this one | hours |")
    print("|---|---|---|")
    for n in [1, 10, 100]:
        for side in [1024, 2048]:
            s = 10000 * per_job * (side * side / texels) / n
            print(f"| 10 000 × {side}² | {n} | {s / 3600:.1f} |")
    print(json.dumps({"walls": walls, "fit_seconds": fits}), file=sys.stderr)


if __name__ == "__main__":
    main()
