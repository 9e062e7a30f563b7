#!/usr/bin/env bash
# The realism benchmark (issue 17; figures in sim/README_photoreal.md, "Realism benchmark"):
# for a fixed set of generated scenes, a Blender Cycles reference at a high sample count,
# then testbed photoreal (raw and denoised) and Cycles at series of samples per pixel,
# PSNR / SSIM against the reference, wall and CPU time, the targets and a plot of SSIM
# against seconds.
#
#   tools/realism_bench.sh [OUT_DIR]        # default out/realism
#
# Environment: TESTBED (default build/bin/testbed), SCENES (default
# "tabletop_basic:1001:0 textured_groceries:1001:0 tools_textureless:1001:0", preset:seed:index),
# REF_SAMPLES (1024), CYCLES_SAMPLES (1,2,4,8,16,32,64), TESTBED_SPP (1,2,4,8,16,32),
# THREADS (2), RES_SCALE (0.5: the presets' 640x480 cameras at 320x240, same view),
# BLENDER (blender). Debian's blender (3.4) is installed on demand with apt-get
# (as root, or through sudo). Blender runs tools/realism/cycles_render.py, which reads the
# exported glTF and the testbed's lighting extras (sim/scene_gltf.h). Renders are
# interleaved per scene (reference, Cycles series, testbed series) so machine load hits
# both alike; the time axis of the targets is CPU seconds (both renderers use THREADS).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/realism}
TESTBED=${TESTBED:-build/bin/testbed}
SCENES=${SCENES:-"tabletop_basic:1001:0 textured_groceries:1001:0 tools_textureless:1001:0"}
REF_SAMPLES=${REF_SAMPLES:-1024}
CYCLES_SAMPLES=${CYCLES_SAMPLES:-1,2,4,8,16,32,64}
TESTBED_SPP=${TESTBED_SPP:-1,2,4,8,16,32}
THREADS=${THREADS:-2}
RES_SCALE=${RES_SCALE:-0.5}
BLENDER=${BLENDER:-blender}

if ! command -v "$BLENDER" > /dev/null; then
  echo "realism_bench: $BLENDER not found: installing Debian's blender with apt-get" >&2
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends blender
fi
[ -x "$TESTBED" ] || { echo "realism_bench: $TESTBED missing (build first: tools/build.sh)" >&2; exit 1; }

mkdir -p "$OUT/img"
RUNS="$OUT/runs.tsv"
: > "$RUNS"
"$BLENDER" --version | head -1 > "$OUT/versions.txt"
git rev-parse --short HEAD >> "$OUT/versions.txt" 2> /dev/null || true

for s in $SCENES; do
  IFS=: read -r preset seed index <<< "$s"
  label="${preset}_s${seed}_i${index}"
  gltf="$OUT/$label.gltf"
  "$TESTBED" export-scene --preset "$preset" --seed "$seed" --index "$index" --camera 0 \
    --resolution-scale "$RES_SCALE" --out "$gltf"
  blend() {  # renderer samples seed [flags]
    "$BLENDER" -b --factory-startup --python-exit-code 1 --python tools/realism/cycles_render.py -- \
      --gltf "$gltf" --out-dir "$OUT/img" --label "$label" --renderer "$1" --samples "$2" \
      --seed "$3" --threads "$THREADS" --runs "$RUNS" "${@:4}" > "$OUT/blender_${label}_$1.log" 2>&1 ||
      { tail -20 "$OUT/blender_${label}_$1.log" >&2; exit 1; }
    grep "^realism:" "$OUT/blender_${label}_$1.log"
  }
  blend cycles_ref "$REF_SAMPLES" 1000 --no-warmup
  blend cycles "$CYCLES_SAMPLES" 0
  "$TESTBED" realism render --preset "$preset" --seed "$seed" --index "$index" --camera 0 \
    --resolution-scale "$RES_SCALE" \
    --spp "$TESTBED_SPP" --denoise both --threads "$THREADS" --label "$label" \
    --out-dir "$OUT/img" --runs "$RUNS"
done

"$TESTBED" realism score --runs "$RUNS" --out-dir "$OUT" | tee "$OUT/scores.md"
