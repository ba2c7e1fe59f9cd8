#!/usr/bin/env bash
# The anisotropic GGX fit (`--lobe aniso`) against the isotropic GGX fit of the same map, side
# by side in one script (interleaved rounds).
#
#   benches/aniso_vs_iso.sh [ROUNDS]          # target/release/mipfit
#
# Prints one line per run (map, lobe, seconds) and per map the median ratio aniso ÷ iso (the
# whole `mipfit fit`, reading and writing included). Maps: the brushed aluminium (745²) and
# fabric (1024²) normal maps of ../shared/data, or MIPFIT_BENCH_MAPS (a space-separated list
# of files).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
ROUNDS="${1:-2}"
BIN="${MIPFIT_BIN:-$ROOT/target/release/mipfit}"
DATA="$ROOT/../shared/data"
MAPS="${MIPFIT_BENCH_MAPS:-$DATA/godot-material-testers/aluminium_normal.png $DATA/polyhaven-godot/fabric_pattern_07_nor_gl_1k.jpg}"
[ -x "$BIN" ] || { echo "aniso_vs_iso.sh: no mipfit at $BIN (cargo build --release)" >&2; exit 2; }
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
for r in $(seq 1 "$ROUNDS"); do
  for map in $MAPS; do
    for lobe in iso aniso; do
      s=$(date +%s.%N)
      "$BIN" -q fit "$map" --brdf ggx --lobe "$lobe" -o "$TMP/out.ktx2" --force > /dev/null < /dev/null
      e=$(date +%s.%N)
      echo "run $r $(basename "$map") $lobe $(echo "$e - $s" | bc)"
    done
  done
done | tee "$TMP/runs"
python3 - "$TMP/runs" <<'PY'
import sys, statistics as st
t = {}
for _, r, m, lobe, s in (l.split() for l in open(sys.argv[1])):
    t.setdefault((m, lobe), []).append(float(s))
for m in sorted({k[0] for k in t}):
    i, a = st.median(t[(m, 'iso')]), st.median(t[(m, 'aniso')])
    print(f"{m}: median iso {i:.1f} s, aniso {a:.1f} s, aniso / iso {a / i:.2f}")
PY
