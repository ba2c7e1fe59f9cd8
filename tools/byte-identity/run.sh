#!/usr/bin/env bash
# Runs a fixed set of mipfit commands with one binary and writes every output, plus a manifest
# of their SHA-256 sums, into OUT. Two binaries (before and after a change) that must give the
# same bytes give the same manifest; `compare.sh` builds both and diffs them.
#
#   tools/byte-identity/run.sh BIN OUT [--no-gpu]
#
# Covered: chains (`fit` with every method, both error integrals, --fit-ks, every init, every
# power source, 8- and 16-bit, NPOT and non-square inputs, previews), `eval`, `info`, `demo`,
# CPU renders of every mode on every built-in mesh and on OBJ/glTF/PLY files, with the options
# that change the frame (aniso, level rule, culling, orbit, pan, lights, kd, ks, spp), GPU renders
# of every mode (when an adapter exists), and `compare`. JSON and text outputs are normalized
# (timings removed) before hashing; images and chains are hashed as written. Renders name
# `--level-rule bound` (the default before texel-feedback) so that both binaries render alike.
set -uo pipefail
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
BIN=$(realpath "$1")
OUT=$2
GPU=1
[ "${3:-}" = "--no-gpu" ] && GPU=0
D=${MIPFIT_DATA:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)/shared/data}
rm -rf "$OUT"
mkdir -p "$OUT"
cd "$OUT"
fails=0
m() { # name, args...: run `mipfit --quiet args`, stdout to name.out
    local name=$1
    shift
    if ! "$BIN" --quiet "$@" >"$name.out" 2>"$name.err"; then
        echo "FAILED ($?): mipfit $*" >&2
        echo "rc=$?" >>"$name.out"
        fails=$((fails + 1))
    fi
}
DEMO_CHAIN=demo/stripes.ktx2
m demo demo --out demo --size 64 --image 48x48
CHEESE=$D/godot-material-testers/texture_cheese_normal.png
ALU=$D/godot-material-testers/aluminium_normal.png
PLANE_N=$D/gltf-sample-models/TwoSidedPlane/glTF/TwoSidedPlane_Normal.png
PLANE_MR=$D/gltf-sample-models/TwoSidedPlane/glTF/TwoSidedPlane_MetallicRoughness.png
BR=$D/ambientcg-renderer-rs/Bricks102_1K-JPG
ROSE=$D/polyhaven-drake/rosewood_veneer1_nor_gl_1k.png
m fit-cheese fit "$CHEESE" -o cheese.ktx2 --json
m fit-alu fit "$ALU" -o alu.ktx2 --error eq3 --fit-ks --power 200 --json
m fit-bricks fit "$BR/Bricks102_1K-JPG_NormalDX.jpg" --normal-y down --roughness-map "$BR/Bricks102_1K-JPG_Roughness.jpg" -o bricks.ktx2 --json
m fit-rose fit "$ROSE" -o rose.ktx2 --power 128 --preview rose-previews --json
for method in linear toksvig vmf clean; do
    m "fit-plane-$method" fit "$PLANE_N" --method "$method" -o "plane-$method.ktx2" --json
done
for init in standard toksvig; do
    m "fit-cheese-$init" fit "$CHEESE" --init "$init" --power 32 -o "cheese-$init.ktx2" --json
done
m fit-plane-rough fit "$PLANE_N" --roughness-map "$PLANE_MR" --map-channel g -o plane-rough.ktx2 --json
m fit-plane-gloss fit "$PLANE_N" --gloss-map "$PLANE_MR" --map-channel g --ks 0.5 -o plane-gloss.ktx2 --json
m fit-plane-pmap fit "$PLANE_N" --power-map "$PLANE_MR" --map-channel b --power-scale 300 -o plane-pmap.ktx2 --json
m eval-cheese eval "$CHEESE" cheese.ktx2 --json
m eval-alu eval "$ALU" alu.ktx2 --power 200 --error eq3 --texels 8
m info-cheese info cheese.ktx2
m info-alu info alu.ktx2

# CPU renders: every mode on every built-in mesh.
for mesh in plane sphere torus bunny; do
    for mode in screen-linear screen-fitted tsl tsl-full reference; do
        m "r-$mesh-$mode" render --mesh "$mesh" --chain "$DEMO_CHAIN" --mode "$mode" --size 80x64 --distance 4 --spp 16 --level-rule bound -o "r-$mesh-$mode.exr" --json
    done
done
# Options that change a frame.
m r-aniso render --mesh sphere --chain "$DEMO_CHAIN" --mode tsl --aniso 16 --size 80x64 --distance 6 --level-rule bound -o r-aniso.exr --json
m r-aniso-fitted render --mesh torus --chain "$DEMO_CHAIN" --mode screen-fitted --aniso 8 --size 80x64 --distance 6 --level-rule bound -o r-aniso-fitted.exr --json
m r-feedback render --mesh bunny --chain "$DEMO_CHAIN" --mode tsl --level-rule feedback --size 80x64 --distance 8 -o r-feedback.exr --json
m r-nocull render --mesh torus --chain "$DEMO_CHAIN" --mode tsl --no-cull --size 80x64 --level-rule bound -o r-nocull.exr --json
m r-far render --mesh sphere --chain "$DEMO_CHAIN" --mode tsl --distance 40 --size 80x64 --level-rule bound -o r-far.exr --json
m r-distant render --mesh sphere --chain "$DEMO_CHAIN" --mode tsl --distant-level 1 --distance 12 --size 80x64 --level-rule bound -o r-distant.exr --json
m r-tol render --mesh sphere --chain cheese.ktx2 --mode tsl --distant-tolerance 0.2 --distance 12 --size 80x64 --level-rule bound -o r-tol.exr --json
m r-scene render --mesh torus --chain "$DEMO_CHAIN" --mode tsl --orbit 30,-20 --pan 0.3,0.1 --light 0.3,0.4,1 --light=-1,0,0.5 --light-intensity 2 --kd 0.3 --specular 0.02 --fov 30 --size 80x64 --level-rule bound -o r-scene.exr --json
m r-png render --mesh sphere --chain alu.ktx2 --mode screen-fitted --size 80x64 --level-rule bound -o r-png.png --json
m r-normal render --mesh plane --normal "$PLANE_N" --mode tsl --size 80x64 --level-rule bound -o r-normal.exr --json
m r-obj render --mesh "$D/keenan-crane-spot/spot_triangulated.obj" --chain "$DEMO_CHAIN" --mode tsl --size 80x64 --level-rule bound -o r-obj.exr --json
m r-ply render --mesh "$D/stanford-bunny/bun_zipper_res2.ply" --uv cylindrical --chain "$DEMO_CHAIN" --mode reference --spp 4 --size 80x64 --level-rule bound -o r-ply.exr --json
m r-gltf render --mesh "$D/gltf-sample-models/TwoSidedPlane/glTF/TwoSidedPlane.gltf" --mode tsl --size 80x64 --level-rule bound -o r-gltf.exr --json
m cmp compare --mesh sphere --chain "$DEMO_CHAIN" --size 48x48 --near 3 --far 12 --stops 2 --frames 2 --with-feedback --level-rule bound -o cmp
if [ "$GPU" = 1 ]; then
    for mode in screen-linear screen-fitted tsl tsl-full reference; do
        m "g-sphere-$mode" render --gpu --mesh sphere --chain "$DEMO_CHAIN" --mode "$mode" --size 80x64 --distance 4 --spp 16 --level-rule bound -o "g-sphere-$mode.exr" --json
    done
    m g-aniso render --gpu --mesh torus --chain "$DEMO_CHAIN" --mode tsl --aniso 16 --size 80x64 --distance 6 --level-rule bound -o g-aniso.exr --json
    m g-feedback render --gpu --mesh bunny --chain "$DEMO_CHAIN" --mode tsl --level-rule feedback --size 80x64 --distance 8 -o g-feedback.exr --json
    m g-cmp compare --gpu --mesh torus --chain "$DEMO_CHAIN" --size 48x48 --near 3 --far 12 --stops 2 --frames 2 --level-rule bound -o g-cmp
fi
# Normalize timings out of JSON, text and HTML, EXR chunks into tile order; hash everything.
/usr/bin/env python3 "$HERE/manifest.py" . >MANIFEST
echo "$(wc -l <MANIFEST) outputs hashed in $OUT/MANIFEST; $fails commands failed"
[ "$fails" = 0 ]
