#!/usr/bin/env bash
# Before/after check of a refactor: runs a fixed set of commands (generate on seven presets
# and sensors, bench with gt-perturbed and tod, a sweep, an experiment) with the testbed
# binary $1 into folder $2 (its own experiment database inside). Run it with two builds,
# then compare: python3 tools/dev/compare_outputs.py OUT_A OUT_B
# Usage: bash tools/dev/run_fixed_outputs.sh BUILD/bin/testbed OUT [NPM_DIR]
set -u
bin=$1; out=$2
rm -rf "$out"; mkdir -p "$out"
export TESTBED_DB=$out/experiments.sqlite
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
export TESTBED_NPM_DIR=${3:-$root/third_party/npm/node_modules}
run() { echo "+ $*" >> "$out/log.txt"; "$bin" "$@" >> "$out/log.txt" 2>&1; echo "exit $?" >> "$out/log.txt"; }
run generate --preset tabletop_basic --scenes 3 --seed 5 --out $out/gen_basic --threads 2
run generate --preset textured_groceries --scenes 2 --seed 3 --sensor kinect_v1 --out $out/gen_groc --threads 1
run generate --preset tools_textureless --scenes 1 --seed 2 --out $out/gen_tools
run generate --preset tabletop_quarter_sphere --scenes 1 --seed 1 --out $out/gen_qs
run generate --preset shopfloor --scenes 1 --seed 1 --out $out/gen_shop
run generate --preset rococo_objects --scenes 1 --seed 1 --out $out/gen_rococo
run generate --preset tod_ycb --scenes 1 --seed 1 --out $out/gen_ycb
run bench --preset tabletop_basic --detector gt-perturbed --scenes 3 --seed 2 --out $out/bench_gt
run bench --preset tod_validation --detector tod --scenes 3 --seed 4 --out $out/bench_tod
run sweep --preset tiny_test --detector gt-perturbed --vary scene.num_objects=1:2:1 --scenes 2 --seed 1 --out $out/sweep
run experiment tod_validation --runs 1 --scenes 2 --out $out/exp
