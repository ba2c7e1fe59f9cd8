#!/usr/bin/env bash
# Benchmark of `mipfit render`: seconds per frame of every mode on the demo scene (the bunny with
# the demo's vertical stripes), run interleaved in one script, with the cost of each frame
# (texels shaded, pixels covered). The frame time is the renderer's own (`seconds` in --json:
# visibility, texture-space pass, screen pass), not process start-up or chain loading.
# The issue's targets are absolute (a 512² screen-linear frame < 1 s, reference at 64 spp
# < 60 s); the ratios to screen-linear are printed too, as this machine is shared.
#
#   benches/render_bench.sh              # 512x512, distance 3, 3 rounds
#   MIPFIT_BENCH_SIZE=1024x1024 MIPFIT_BENCH_ROUNDS=1 benches/render_bench.sh
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
cd "$ROOT"
SIZE="${MIPFIT_BENCH_SIZE:-512x512}"
ROUNDS="${MIPFIT_BENCH_ROUNDS:-3}"
DIST="${MIPFIT_BENCH_DISTANCE:-3}"

cargo build --release --quiet
BIN="$ROOT/target/release/mipfit"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
"$BIN" --quiet demo --out "$WORK/demo" --no-render > /dev/null

MODES=(screen-linear screen-fitted tsl tsl-full reference)
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "scene: bunny, demo stripes chain (256x256), $SIZE, distance $DIST, reference 64 spp"
for r in $(seq "$ROUNDS"); do
  for m in "${MODES[@]}"; do
    "$BIN" --quiet render --mesh bunny --chain "$WORK/demo/stripes.ktx2" --mode "$m" \
      --distance "$DIST" --size "$SIZE" --spp 64 -o "$WORK/$m.png" --force --json \
      | python3 -c "import json,sys; j=json.load(sys.stdin); print('$r', '$m', j['seconds'], j['texels_shaded'], j['pixels_covered'], j['screen_shades'])"
  done
done > "$WORK/runs.txt"
python3 - "$WORK/runs.txt" <<'PY'
import sys, statistics as st
rows = [l.split() for l in open(sys.argv[1])]
modes = []
for r in rows:
    if r[1] not in modes: modes.append(r[1])
med = {m: st.median(float(r[2]) for r in rows if r[1] == m) for m in modes}
print("| mode | median s/frame | ÷ screen-linear | texels shaded | pixels covered | screen BRDF evals |")
print("|---|---|---|---|---|---|")
for m in modes:
    r = next(r for r in rows if r[1] == m)
    print(f"| {m} | {med[m]:.3f} | {med[m]/med['screen-linear']:.1f} | {r[3]} | {r[4]} | {r[5]} |")
PY
