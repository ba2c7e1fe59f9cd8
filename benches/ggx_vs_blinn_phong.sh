#!/usr/bin/env bash
# GGX fit against the Blinn-Phong fit of the same map, side by side in one script (interleaved
# rounds), and optionally two builds of mipfit against each other (e.g. before/after a change).
#
#   benches/ggx_vs_blinn_phong.sh [ROUNDS]                  # target/release/mipfit
#   MIPFIT_BIN_B=/tmp/mipfit-other benches/ggx_vs_blinn_phong.sh 2
#
# Prints one line per run (binary, model, seconds) and the median ratios GGX ÷ Blinn-Phong (and
# B ÷ A per model when MIPFIT_BIN_B is set). Map: the rock normal map with its roughness map
# (1024², ../shared/data/ambientcg-simonwadsack/rock), or MIPFIT_BENCH_NORMAL / _ROUGHNESS.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
ROUNDS="${1:-2}"
A="${MIPFIT_BIN_A:-$ROOT/target/release/mipfit}"
B="${MIPFIT_BIN_B:-}"
DATA="$ROOT/../shared/data/ambientcg-simonwadsack/rock"
NORMAL="${MIPFIT_BENCH_NORMAL:-$DATA/normal.jpg}"
ROUGH="${MIPFIT_BENCH_ROUGHNESS:-$DATA/roughness.jpg}"
[ -x "$A" ] || { echo "ggx_vs_blinn_phong.sh: no mipfit at $A (cargo build --release)" >&2; exit 2; }
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
bins=("$A"); [ -n "$B" ] && bins+=("$B")
for r in $(seq 1 "$ROUNDS"); do
  for bi in "${!bins[@]}"; do
    for brdf in blinn-phong ggx; do
      s=$(date +%s.%N)
      "${bins[$bi]}" -q fit "$NORMAL" --roughness-map "$ROUGH" --brdf "$brdf" \
        -o "$TMP/out.ktx2" --force > /dev/null < /dev/null
      e=$(date +%s.%N)
      echo "run $r bin $bi $brdf $(echo "$e - $s" | bc)"
    done
  done
done | tee "$TMP/runs"
python3 - "$TMP/runs" "${#bins[@]}" <<'PY'
import sys, statistics as st
runs = [l.split() for l in open(sys.argv[1])]
t = {}
for _, r, _, b, m, s in runs:
    t.setdefault((int(b), m), []).append(float(s))
for b in range(int(sys.argv[2])):
    g, p = st.median(t[(b, 'ggx')]), st.median(t[(b, 'blinn-phong')])
    print(f"bin {b}: median GGX {g:.1f} s, Blinn-Phong {p:.1f} s, GGX / Blinn-Phong {g / p:.2f}")
if int(sys.argv[2]) == 2:
    for m in ('blinn-phong', 'ggx'):
        print(f"{m}: bin 1 / bin 0 {st.median(t[(1, m)]) / st.median(t[(0, m)]):.2f}")
PY
