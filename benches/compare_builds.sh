#!/usr/bin/env bash
# Before/after benchmark of one speed lever: two `mipfit` binaries (an older build and the
# working tree's) fit the same map with the same options, interleaved run by run in one script,
# with Filament's closed-form `roughness-prefilter` on that map beside them. Reports the median
# wall time of each, new ÷ old, new ÷ Filament and peak RSS, per lobe model, and whether the two
# chains are byte-identical.
#
#   benches/compare_builds.sh OLD_MIPFIT [SIZE ...]        # default size 1024
#   benches/compare_builds.sh none 4096                     # the new build and Filament only
#
# OLD_MIPFIT is a release binary of the revision to compare against, e.g.
#   git worktree add /tmp/old REV && cargo build --release -p mipfit-cli \
#     --manifest-path /tmp/old/Cargo.toml --target-dir /tmp/old-target
#   benches/compare_builds.sh /tmp/old-target/release/mipfit 512 1024
#
# Knobs: MIPFIT_BENCH_ROUNDS (default 1), MIPFIT_BENCH_CONFIGS (default
# "blinn-phong ggx ggx-aniso"), MIPFIT_BENCH_SRC (the real map, as fit_bench.sh).
# Needs GNU time, Pillow for the map (see benches/README.md), and Filament's tools for the
# Filament column (installed with apt-get when root; `n/a` otherwise).
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
[ $# -ge 1 ] || { echo "usage: benches/compare_builds.sh OLD_MIPFIT [SIZE ...]" >&2; exit 2; }
OLD="$1"; shift
if [ "$OLD" != none ]; then
  OLD="$(realpath "$OLD")"
  [ -x "$OLD" ] || { echo "compare_builds.sh: $OLD is not an executable" >&2; exit 2; }
fi
SIZES=("$@"); [ "${#SIZES[@]}" -gt 0 ] || SIZES=(1024)
ROUNDS="${MIPFIT_BENCH_ROUNDS:-1}"
# shellcheck source=fit_configs.sh
. "$HERE/fit_configs.sh"
read -r -a CONFIGS <<< "${MIPFIT_BENCH_CONFIGS:-$FIT_CONFIGS}"
for c in "${CONFIGS[@]}"; do fit_opts "$c" > /dev/null; done
SRC="$(realpath -m "${MIPFIT_BENCH_SRC:-$ROOT/../shared/data/ambientcg-simonwadsack/rock/normal.jpg}")"
# Filament's constant roughness for mipfit's default power 64 (as fit_bench.sh).
RHO=0.4172

cd "$ROOT"
cargo build --release -p mipfit-cli >&2
NEW="${CARGO_TARGET_DIR:-$ROOT/target}/release/mipfit"
[ -x /usr/bin/time ] || apt-get install -y -qq time >/dev/null 2>&1 || true
FILAMENT="$(command -v roughness-prefilter || true)"
if [ -z "$FILAMENT" ] && [ "$(id -u)" -eq 0 ]; then
  apt-get install -y -qq libfilament-tools >/dev/null 2>&1 || true
  FILAMENT="$(dpkg -L libfilament-tools 2>/dev/null | grep '/bin/roughness-prefilter$' | head -n1 || true)"
fi
PIL_PY=""
for p in python3 /usr/bin/python3; do
  if command -v "$p" >/dev/null && "$p" -c 'import PIL' 2>/dev/null; then PIL_PY="$p"; break; fi
done
[ -n "$PIL_PY" ] || PIL_PY=python3   # make_map.py falls back to a procedural map

S="$(mktemp -d "${TMPDIR:-/tmp}/mipfit-compare.XXXXXX")"
trap 'rm -rf "$S"' EXIT

# run NAME CMD...: prints "wall_s rss_kb"
run() {
  local name="$1"; shift
  local t0 t1
  t0="$EPOCHREALTIME"
  /usr/bin/time -f '%M' -o "$S/$name.time" "$@" > /dev/null 2> "$S/$name.err" \
    || { echo "compare_builds.sh: $name failed: $(tail -n2 "$S/$name.err")" >&2; exit 1; }
  t1="$EPOCHREALTIME"
  awk -v a="$t0" -v b="$t1" -v m="$(tail -n1 "$S/$name.time")" 'BEGIN { printf "%.3f %s\n", b - a, m }'
}
median() { sort -g | awk '{ v[n++] = $1 } END { print (n % 2) ? v[int(n / 2)] : (v[n / 2 - 1] + v[n / 2]) / 2 }'; }

echo "| size | lobe | old s | new s | new ÷ old | Filament s | new ÷ Filament | new RSS MB | same bytes |"
echo "|---|---|---|---|---|---|---|---|---|"
for n in "${SIZES[@]}"; do
  map="$S/map$n.png"
  "$PIL_PY" "$HERE/make_map.py" "$n" "$map" --src "$SRC" > "$S/map$n.src"
  fil="n/a"
  if [ -n "$FILAMENT" ]; then
    for r in $(seq 1 $((ROUNDS * 3))); do
      mkdir -p "$S/fil"; run "fil" "$FILAMENT" -r "$RHO" "$map" "$S/fil/rough.png" | cut -d' ' -f1
    done > "$S/fil.txt"
    fil="$(median < "$S/fil.txt")"
  fi
  for c in "${CONFIGS[@]}"; do
    mapfile -t opts < <(fit_opts "$c")
    : > "$S/old.txt"; : > "$S/new.txt"
    for r in $(seq 1 "$ROUNDS"); do
      [ "$OLD" = none ] || run old "$OLD" --quiet fit "$map" "${opts[@]}" -o "$S/old.ktx2" --force >> "$S/old.txt"
      run new "$NEW" --quiet fit "$map" "${opts[@]}" -o "$S/new.ktx2" --force >> "$S/new.txt"
    done
    o="n/a"; [ "$OLD" = none ] || o="$(cut -d' ' -f1 "$S/old.txt" | median)"
    w="$(cut -d' ' -f1 "$S/new.txt" | median)"
    rss="$(cut -d' ' -f2 "$S/new.txt" | sort -g | tail -n1)"
    same=no; [ "$OLD" = none ] && same=n/a; cmp -s "$S/old.ktx2" "$S/new.ktx2" 2>/dev/null && same=yes
    awk -v n="$n" -v c="$c" -v o="$o" -v w="$w" -v f="$fil" -v r="$rss" -v s="$same" 'BEGIN {
      fr = (f == "n/a") ? "n/a" : sprintf("%.0f×", w / f)
      os = (o == "n/a") ? "n/a" : sprintf("%.2f", o); q = (o == "n/a") ? "n/a" : sprintf("%.2f", w / o)
      printf "| %s² | %s | %s | %.2f | %s | %s | %s | %.0f | %s |\n", n, c, os, w, q, f, fr, r / 1024, s }'
  done
done
echo
echo "machine: $(nproc) × $(lscpu 2>/dev/null | grep 'Model name' | sed 's/.*: *//'), load $(cut -d' ' -f1-3 /proc/loadavg);" \
  "old $OLD, new $(git rev-parse --short HEAD)$( [ -z "$(git status --porcelain --untracked-files=no)" ] || echo '+dirty'); rounds $ROUNDS;" \
  "map $(cat "$S/map${SIZES[0]}.src")"
