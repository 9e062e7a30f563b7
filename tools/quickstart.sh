#!/usr/bin/env bash
# Quick start, command 1: install the Debian packages, build, and run the main job.
# The main job generates a small BOP dataset of the tabletop_basic preset and says where
# it went and what it holds, then runs the closed loop (generate, render, detect, score,
# report) with the gt-perturbed reference detector (ground truth plus known noise: it
# calibrates the scoring; the papers' pipelines join as they land).
# Usage: bash tools/quickstart.sh [OUT_DIR]   (default out/quickstart)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:-$root/out/quickstart}
bash "$root/tools/install_deps.sh"
bash "$root/tools/build.sh"
tb="${BUILD_DIR:-$root/build}/bin/testbed"
"$tb" generate --preset tabletop_basic --scenes 4 --seed 1 --out "$out"
echo
echo "dataset: $out"
echo "  camera.json, models/ ($(ls "$out/models" | grep -c '\.ply$') PLY models in mm, models_info.json)"
for s in "$out"/test/*/; do
  n=$(ls "$s/rgb" | wc -l)
  echo "  $(basename "$(dirname "$s")")/$(basename "$s"): $n frames (rgb, depth, mask, mask_visib, scene_gt*.json)"
done
echo "  one frame: $out/test/000000/rgb/000000.png"
echo
"$tb" bench --preset tabletop_basic --detector gt-perturbed \
  --params "$root/assets/detectors/gt_perturbed_noisy.json" --scenes 4 --seed 1 --out "$out/bench"
echo
# A real pipeline in the same loop: paper 003's TOD learns the four grocery boxes from
# fiducial-posed Kinect views (about a minute on 2 cores the first time; the modelbase is
# cached), then detects them on its validation set-up.
"$tb" bench --preset tod_validation --detector tod --scenes 6 --seed 1 --out "$out/bench_tod"
echo
# One of the thesis' experiments, shrunk for a first look (the full one: 21 scenes, 20 runs).
"$tb" experiment tod_validation --runs 3 --scenes 6 --out "$out/experiment_tod"
