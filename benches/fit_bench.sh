#!/usr/bin/env bash
# Benchmark of `mipfit fit`: wall time, peak RSS and texels/s at several map sizes, for each lobe
# model (Blinn-Phong, isotropic GGX, anisotropic GGX), always side by side (same script run,
# interleaved) with mipfit's closed-form Toksvig chain, Filament's closed-form `roughness-prefilter`, and the patent-literal `--reference` fit on a 64x64 crop
# (extrapolated per texel). Every headline number is a ratio of two runs made minutes apart on
# the same machine: absolute seconds on a shared 2-core box are noise, ratios much less so.
#
#   benches/fit_bench.sh                 # sizes 256 1024 2048 4096
#   nice -n 5 benches/fit_bench.sh 256 1024
#
# Environment knobs (all optional):
#   MIPFIT_BENCH_SRC         real normal map (default ../shared/data/ambientcg-simonwadsack/rock/normal.jpg)
#   MIPFIT_BENCH_MAP_SOURCE  auto | pil | magick | procedural   (default auto: first that works)
#   MIPFIT_BENCH_ROUNDS      interleaved rounds per size (default 1); medians are reported
#   MIPFIT_BENCH_BRDFS       the fits timed, in order (default "blinn-phong ggx ggx-aniso":
#                            `fit`, `fit --brdf ggx`, `fit --brdf ggx --lobe aniso`)
#   MIPFIT_BENCH_QUICK_REPS  runs of each closed-form tool per round (default 5; they take ms)
#   MIPFIT_BENCH_REF_CROP    side of the --reference crop (default 64: ~12 min here; 0 = skip)
#   MIPFIT_BENCH_MAX_FIT_S   skip a size whose fits (all of MIPFIT_BENCH_BRDFS, one round),
#                            extrapolated as texels from the previous size, would exceed this
#                            many seconds (default 240; 0 = never skip)
#   MIPFIT_BENCH_KEEP        keep the scratch folder (maps, outputs) when set to 1
#   MIPFIT_BENCH_NO_RESULTS  when 1, print only; do not write benches/results/
#   MIPFIT_BENCH_STREAM_SIZES  sizes for benches/stream_bench.sh, run after the report (e.g.
#                            "8192 16384": fits band by band, wall time and peak RSS beside
#                            Toksvig and Filament; default empty = not run, it takes an hour)
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
cd "$ROOT"

SIZES=("$@")
if [ "${#SIZES[@]}" -eq 0 ]; then SIZES=(256 1024 2048 4096); fi
for s in "${SIZES[@]}"; do
  [[ "$s" =~ ^[0-9]+$ ]] && [ "$s" -ge 2 ] || { echo "fit_bench.sh: bad size '$s' (want integers >= 2)" >&2; exit 2; }
done

SRC="$(realpath -m "${MIPFIT_BENCH_SRC:-$ROOT/../shared/data/ambientcg-simonwadsack/rock/normal.jpg}")"
MAP_SOURCE="${MIPFIT_BENCH_MAP_SOURCE:-auto}"
ROUNDS="${MIPFIT_BENCH_ROUNDS:-1}"
QUICK_REPS="${MIPFIT_BENCH_QUICK_REPS:-5}"
REF_CROP="${MIPFIT_BENCH_REF_CROP:-64}"
MAX_FIT_S="${MIPFIT_BENCH_MAX_FIT_S:-240}"
# shellcheck source=fit_configs.sh
. "$HERE/fit_configs.sh"
read -r -a BRDFS <<< "${MIPFIT_BENCH_BRDFS:-$FIT_CONFIGS}"
for c in "${BRDFS[@]}"; do fit_opts "$c" > /dev/null; done
[ "${#BRDFS[@]}" -gt 0 ] || { echo "fit_bench.sh: MIPFIT_BENCH_BRDFS is empty" >&2; exit 2; }
POWER=64   # mipfit's default constant power when no power/roughness map is given
# Filament's constant roughness matching p: alpha^2 = 2/(p+2), rho = sqrt(alpha).
RHO="$(awk -v p="$POWER" 'BEGIN { printf "%.4f", sqrt(sqrt(2.0 / (p + 2.0))) }')"

log() { printf '[fit_bench] %s\n' "$*" >&2; }
have_root() { [ "$(id -u)" -eq 0 ]; }

# --- tools -------------------------------------------------------------------------------
if [ ! -x /usr/bin/time ]; then
  if have_root && command -v apt-get >/dev/null; then
    log "installing GNU time (apt-get install -y time)"
    apt-get install -y -qq time >/dev/null 2>&1 || { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq time >/dev/null 2>&1; }
  fi
  [ -x /usr/bin/time ] || { echo "fit_bench.sh: /usr/bin/time (GNU time) is needed: apt-get install time" >&2; exit 1; }
fi

FILAMENT="$(command -v roughness-prefilter || true)"
FILAMENT_NOTE=""
if [ -z "$FILAMENT" ] && have_root && command -v apt-get >/dev/null; then
  log "installing Filament's tools (apt-get install -y libfilament-tools)"
  apt-get install -y -qq libfilament-tools >/dev/null 2>&1 \
    || { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq libfilament-tools >/dev/null 2>&1; } || true
  FILAMENT="$(dpkg -L libfilament-tools 2>/dev/null | grep -i '/bin/roughness-prefilter$' | head -n1 || true)"
fi
if [ -z "$FILAMENT" ] || [ ! -x "$FILAMENT" ]; then
  FILAMENT=""
  FILAMENT_NOTE="Filament's roughness-prefilter unavailable (libfilament-tools not installable here): filament columns are n/a"
  log "$FILAMENT_NOTE"
else
  FILAMENT_NOTE="$FILAMENT ($(dpkg-query -W -f='libfilament-tools ${Version}' libfilament-tools 2>/dev/null || echo 'version unknown')), -r $RHO"
fi

# A Python with Pillow (pyenv's python3 may lack it while Debian's python3-pil serves /usr/bin/python3).
PY=python3
PIL_PY=""
for p in python3 /usr/bin/python3; do
  if command -v "$p" >/dev/null && "$p" -c 'import PIL' 2>/dev/null; then PIL_PY="$p"; break; fi
done
MAGICK=""
if [ -x /usr/bin/convert ] && /usr/bin/convert -version 2>/dev/null | grep -q 'ImageMagick'; then MAGICK=/usr/bin/convert; fi

# --- build -------------------------------------------------------------------------------
log "cargo build --release -p mipfit-cli"
cargo build --release -p mipfit-cli >&2
TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
MIPFIT="$TARGET_DIR/release/mipfit"
[ -x "$MIPFIT" ] || { echo "fit_bench.sh: $MIPFIT not found after the build" >&2; exit 1; }

SCRATCH="$(mktemp -d "${TMPDIR:-/tmp}/mipfit-bench.XXXXXX")"
cleanup() { if [ "${MIPFIT_BENCH_KEEP:-0}" = 1 ]; then log "kept $SCRATCH"; else rm -rf "$SCRATCH"; fi; }
trap cleanup EXIT

# --- maps --------------------------------------------------------------------------------
# make_map SIZE OUT [crop]  -> prints the source description
make_map() {
  local n="$1" out="$2" crop="${3:-}"
  local src_ok=0; [ -f "$SRC" ] && src_ok=1
  case "$MAP_SOURCE" in auto|pil|magick|procedural) ;; *) echo "bad MIPFIT_BENCH_MAP_SOURCE=$MAP_SOURCE" >&2; exit 2 ;; esac
  if [ "$src_ok" = 1 ] && [ -n "$PIL_PY" ] && { [ "$MAP_SOURCE" = auto ] || [ "$MAP_SOURCE" = pil ]; }; then
    "$PIL_PY" "$HERE/make_map.py" "$n" "$out" --src "$SRC" --source pil ${crop:+--crop}
  elif [ "$src_ok" = 1 ] && [ -n "$MAGICK" ] && { [ "$MAP_SOURCE" = auto ] || [ "$MAP_SOURCE" = magick ]; }; then
    local w; w="$("$MAGICK" identify -format '%w' "$SRC" 2>/dev/null || echo 1024)"
    if [ "$n" -le "$w" ]; then
      "$MAGICK" "$SRC" -gravity center -crop "${n}x${n}+0+0" +repage -depth 16 "PNG48:$out"
      echo "real:$SRC (ImageMagick, 8-bit JPEG widened to 16-bit); centre crop ${n}x${n}"
    else
      "$MAGICK" -size "${n}x${n}" "tile:$SRC" -depth 16 "PNG48:$out"
      echo "real:$SRC (ImageMagick, 8-bit JPEG widened to 16-bit); tiled ${n}x${n}"
    fi
  else
    case "$MAP_SOURCE" in pil|magick) echo "fit_bench.sh: map source '$MAP_SOURCE' not available" >&2; exit 1 ;; esac
    "$PY" "$HERE/make_map.py" "$n" "$out" --source procedural --cache "$SCRATCH/procedural-tile.raw" ${crop:+--crop}
  fi
}

# --- timing ------------------------------------------------------------------------------
# timed NAME CMD...: appends "NAME wall_s peak_rss_kb rc" to $MEAS; stdout of CMD to $SCRATCH/NAME.out
MEAS="$SCRATCH/measurements.tsv"
: > "$MEAS"
timed() {
  local name="$1"; shift
  local tf="$SCRATCH/time.$$" t0 t1 rc=0
  t0="$EPOCHREALTIME"
  /usr/bin/time -f '%e %M' -o "$tf" "$@" > "$SCRATCH/$name.out" 2> "$SCRATCH/$name.err" || rc=$?
  t1="$EPOCHREALTIME"
  local rss; rss="$(tail -n1 "$tf" | awk '{print $2}')"
  printf '%s\t%s\t%s\t%s\n' "$name" "$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.4f", b - a }')" "${rss:-0}" "$rc" >> "$MEAS"
  if [ "$rc" -ne 0 ]; then log "$name failed (rc $rc): $(tail -n3 "$SCRATCH/$name.err" | tr '\n' ' ')"; fi
  return 0
}

median_of() { # name-prefix -> median wall of successful runs (or empty)
  awk -F'\t' -v p="$1" '$1 ~ "^"p"(#|$)" && $4 == 0 { v[n++] = $2 } END {
    if (n == 0) exit; for (i = 0; i < n; i++) for (j = i + 1; j < n; j++) if (v[j] < v[i]) { t = v[i]; v[i] = v[j]; v[j] = t }
    printf "%.4f", (n % 2) ? v[int(n / 2)] : (v[n / 2 - 1] + v[n / 2]) / 2 }' "$MEAS"
}

# --- reference crop (once; size-independent) ---------------------------------------------
CROP_SOURCE="not run (MIPFIT_BENCH_REF_CROP=0)"
if [ "$REF_CROP" != 0 ]; then
  log "reference crop ${REF_CROP}x${REF_CROP} (the slow part: about 0.5 s per texel of levels >= 1 on 2 cores)"
  CROP="$SCRATCH/crop${REF_CROP}.png"
  CROP_SOURCE="$(make_map "$REF_CROP" "$CROP" crop)"
  timed "ref" "$MIPFIT" --quiet fit "$CROP" -o "$SCRATCH/ref.ktx2" --force --json --reference
  cp "$SCRATCH/ref.out" "$SCRATCH/ref.json"
  timed "cropfit" "$MIPFIT" --quiet fit "$CROP" -o "$SCRATCH/cropfit.ktx2" --force --json
  cp "$SCRATCH/cropfit.out" "$SCRATCH/cropfit.json"
fi

# --- sizes -------------------------------------------------------------------------------
SIZE_ROWS="$SCRATCH/sizes.tsv"   # size  map_source  status
: > "$SIZE_ROWS"
prev_n=""; prev_fit=""
for n in "${SIZES[@]}"; do
  if [ -n "$prev_fit" ] && [ "$MAX_FIT_S" != 0 ]; then
    pred="$(awk -v t="$prev_fit" -v a="$prev_n" -v b="$n" 'BEGIN { printf "%.0f", t * (b / a) * (b / a) }')"
    if [ "$pred" -gt "$MAX_FIT_S" ]; then
      log "skip ${n}: fit predicted ${pred} s from ${prev_n} (> MIPFIT_BENCH_MAX_FIT_S=$MAX_FIT_S)"
      printf '%s\t%s\tskipped: predicted %s s from %s^2 (limit %s s)\n' "$n" "-" "$pred" "$prev_n" "$MAX_FIT_S" >> "$SIZE_ROWS"
      continue
    fi
  fi
  map="$SCRATCH/map$n.png"
  log "map ${n}x${n}"
  msrc="$(make_map "$n" "$map")"
  for r in $(seq 1 "$ROUNDS"); do
    for c in "${BRDFS[@]}"; do
      mapfile -t opts < <(fit_opts "$c")
      log "size $n round $r: mipfit fit ($c)"
      timed "fit-$c-$n#$r" "$MIPFIT" --quiet fit "$map" "${opts[@]}" -o "$SCRATCH/fit-$c-$n.ktx2" --force --json
      cp "$SCRATCH/fit-$c-$n#$r.out" "$SCRATCH/fit-$c-$n.$r.json"
    done
    for q in $(seq 1 "$QUICK_REPS"); do
      timed "toksvig$n#$r.$q" "$MIPFIT" --quiet fit "$map" -o "$SCRATCH/toksvig$n.ktx2" --force --method toksvig
      if [ -n "$FILAMENT" ]; then
        rm -rf "$SCRATCH/fil$n"; mkdir -p "$SCRATCH/fil$n"
        timed "filament$n#$r.$q" "$FILAMENT" -r "$RHO" "$map" "$SCRATCH/fil$n/rough.png"
      fi
    done
  done
  printf '%s\t%s\tran\n' "$n" "$msrc" >> "$SIZE_ROWS"
  prev_n="$n"; prev_fit=0
  for c in "${BRDFS[@]}"; do
    m="$(median_of "fit-$c-$n")"
    prev_fit="$(awk -v a="$prev_fit" -v b="${m:-0}" 'BEGIN { print a + b }')"
  done
done

# --- report ------------------------------------------------------------------------------
HOST="$(hostname 2>/dev/null || cat /etc/hostname 2>/dev/null || echo host)"
STAMP="$(date -u +%Y-%m-%dT%H%MZ)"
COMMIT="$(git rev-parse HEAD 2>/dev/null || echo unknown)"
DIRTY="$(git status --porcelain --untracked-files=no 2>/dev/null | wc -l | tr -d ' ')"
export BENCH_HOST="$HOST" BENCH_STAMP="$STAMP" BENCH_COMMIT="$COMMIT" BENCH_DIRTY="$DIRTY" \
  BENCH_NPROC="$(nproc)" BENCH_CPU="$(lscpu 2>/dev/null | grep 'Model name' | head -n1 | sed 's/.*: *//')" \
  BENCH_LOAD="$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo '?')" \
  BENCH_NICE="$(nice)" BENCH_ROUNDS="$ROUNDS" BENCH_QUICK_REPS="$QUICK_REPS" BENCH_REF_CROP="$REF_CROP" \
  BENCH_CROP_SOURCE="$CROP_SOURCE" BENCH_FILAMENT="$FILAMENT" BENCH_FILAMENT_NOTE="$FILAMENT_NOTE" BENCH_RHO="$RHO" \
  BENCH_MIPFIT_VERSION="$("$MIPFIT" --version 2>/dev/null || echo '?')" BENCH_RUSTC="$(rustc --version 2>/dev/null || echo '?')" \
  BENCH_ARGS="${SIZES[*]}" BENCH_BRDFS="${BRDFS[*]}" BENCH_MEAS="$MEAS" BENCH_SIZES="$SIZE_ROWS" BENCH_SCRATCH="$SCRATCH"
OUT_BASE=""
if [ "${MIPFIT_BENCH_NO_RESULTS:-0}" != 1 ]; then
  mkdir -p "$HERE/results"
  OUT_BASE="$HERE/results/$HOST-$STAMP"
fi
"$PY" "$HERE/fit_bench_report.py" "$OUT_BASE"

if [ -n "${MIPFIT_BENCH_STREAM_SIZES:-}" ]; then
  read -r -a STREAM_SIZES <<< "$MIPFIT_BENCH_STREAM_SIZES"
  log "bounded memory: benches/stream_bench.sh ${STREAM_SIZES[*]}"
  "$HERE/stream_bench.sh" "${STREAM_SIZES[@]}"
fi
