#!/usr/bin/env bash
# Bounded memory: `mipfit fit` on maps too large to hold (issue 11's 8192² and 16384²), its
# wall time and peak RSS side by side (same script run) with mipfit's closed-form Toksvig chain
# and Filament's `roughness-prefilter` on the same file. Maps of these sizes are fitted band by
# band automatically (`fit --stream`, crates/mipfit-core/src/fit/streamed.rs); the RSS column
# is the figure to read, the ratios are the speed figures (fit_bench.sh has the smaller sizes).
#
#   benches/stream_bench.sh               # sizes 8192 16384, configurations blinn-phong
#   benches/stream_bench.sh 4096 8192
#
# Environment knobs (all optional):
#   MIPFIT_BENCH_SRC            real normal map, tiled to each size (default the rock map)
#   MIPFIT_BENCH_STREAM_CONFIGS fits timed (names of fit_configs.sh; default "blinn-phong";
#                               ggx-aniso does not stream)
#   MIPFIT_BENCH_KEEP           keep the scratch folder when set to 1
# Output: one line per run, "name size wall_s peak_rss_MB rc", and the table of ratios.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
cd "$ROOT"
SIZES=("$@")
if [ "${#SIZES[@]}" -eq 0 ]; then SIZES=(8192 16384); fi
SRC="$(realpath -m "${MIPFIT_BENCH_SRC:-$ROOT/../shared/data/ambientcg-simonwadsack/rock/normal.jpg}")"
# shellcheck source=fit_configs.sh
. "$HERE/fit_configs.sh"
read -r -a CONFIGS <<< "${MIPFIT_BENCH_STREAM_CONFIGS:-blinn-phong}"
for c in "${CONFIGS[@]}"; do fit_opts "$c" > /dev/null; done
RHO=0.4172   # mipfit's default power 64 as Filament's perceptual roughness (fit_bench.sh)

PIL_PY=""
for p in python3 /usr/bin/python3; do
  if command -v "$p" >/dev/null && "$p" -c 'import PIL' 2>/dev/null; then PIL_PY="$p"; break; fi
done
[ -n "$PIL_PY" ] || { echo "stream_bench.sh: needs Pillow (apt-get install -y python3-pil)" >&2; exit 1; }
[ -x /usr/bin/time ] || { echo "stream_bench.sh: needs GNU time (apt-get install -y time)" >&2; exit 1; }
FILAMENT="$(command -v roughness-prefilter || true)"

cargo build --release -p mipfit-cli >&2
MIPFIT="${CARGO_TARGET_DIR:-$ROOT/target}/release/mipfit"
SCRATCH="$(mktemp -d "${TMPDIR:-/tmp}/mipfit-stream-bench.XXXXXX")"
cleanup() { if [ "${MIPFIT_BENCH_KEEP:-0}" = 1 ]; then echo "kept $SCRATCH" >&2; else rm -rf "$SCRATCH"; fi; }
trap cleanup EXIT

ROWS="$SCRATCH/rows.tsv"
: > "$ROWS"
timed() { # NAME SIZE CMD... -> a row of $ROWS
  local name="$1" n="$2"; shift 2
  local rc=0
  /usr/bin/time -f '%e %M' -o "$SCRATCH/time" "$@" > "$SCRATCH/$name-$n.out" 2> "$SCRATCH/$name-$n.err" || rc=$?
  read -r wall rss < <(tail -n1 "$SCRATCH/time")
  printf '%s\t%s\t%s\t%s\t%s\n' "$name" "$n" "$wall" "$((rss / 1024))" "$rc" | tee -a "$ROWS"
}

echo "nproc $(nproc); $(lscpu 2>/dev/null | grep 'Model name' | sed 's/ \+/ /g'); commit $(git rev-parse --short HEAD)"
echo "name	size	wall_s	peak_rss_MB	rc"
for n in "${SIZES[@]}"; do
  map="$SCRATCH/map$n.png"
  "$PIL_PY" "$HERE/make_map.py" "$n" "$map" --src "$SRC" --source pil >&2
  timed toksvig "$n" "$MIPFIT" --quiet fit "$map" -o "$SCRATCH/toksvig.ktx2" --force --method toksvig
  rm -f "$SCRATCH/toksvig.ktx2"
  if [ -n "$FILAMENT" ]; then
    mkdir -p "$SCRATCH/fil"
    timed filament "$n" "$FILAMENT" -r "$RHO" "$map" "$SCRATCH/fil/rough.png"
    rm -rf "$SCRATCH/fil"
  fi
  # The fits last: the closed forms' rows stand if a long fit is stopped.
  for c in "${CONFIGS[@]}"; do
    mapfile -t opts < <(fit_opts "$c")
    timed "fit-$c" "$n" "$MIPFIT" --quiet fit "$map" "${opts[@]}" -o "$SCRATCH/fit.ktx2" --force --json
    rm -f "$SCRATCH/fit.ktx2" "$SCRATCH/fit.k.ktx2"
  done
  rm -f "$map"
done
echo
echo "size	name	wall_s	÷ filament	÷ toksvig	peak_rss_MB	within 2 GB"
awk -F'\t' '{ w[$2" "$1] = $3; r[$2" "$1] = $4; rc[$2" "$1] = $5; if (!($2 in seen)) { seen[$2] = 1; order[n++] = $2 } names[$1] = 1 }
  END { for (i = 0; i < n; i++) { s = order[i]; for (k in names) { key = s" "k; if (!(key in w)) continue;
    f = w[s" filament"]; t = w[s" toksvig"];
    printf "%s\t%s\t%s\t%s\t%s\t%s\t%s\n", s, k, w[key], (f > 0 ? sprintf("%.1f", w[key] / f) : "n/a"),
      (t > 0 ? sprintf("%.2f", w[key] / t) : "n/a"), r[key], (rc[key] == 0 ? (r[key] <= 2048 ? "yes" : "NO") : "failed rc " rc[key]) } } }' "$ROWS"
