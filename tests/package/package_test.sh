#!/usr/bin/env bash
# The CMake package end to end (ctest package.out_of_tree_detector; python/README.md):
# install this build into a temporary prefix, configure and build tests/package/plugin (a
# detector in "its own repository") against it with find_package(testbed), run it through
# the installed `testbed bench --plugin`, and check that its scores appear.
# Usage: package_test.sh CMAKE BUILD_DIR SOURCE_DIR [PYTHON3]
set -euo pipefail
cmake_bin=$1 build=$2 src=$3 python=${4:-python3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
SECONDS=0
"$cmake_bin" --install "$build" --prefix "$tmp/prefix" --component Unspecified >/dev/null
"$cmake_bin" -S "$src/tests/package/plugin" -B "$tmp/build" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$tmp/prefix" >/dev/null
"$cmake_bin" --build "$tmp/build" --parallel 2 >/dev/null
plugin="$tmp/build/libtiny_detector.so"
test -f "$plugin"
echo "install + configure + build: ${SECONDS} s"

# Without the plug-in the name is unknown; with it, bench runs it and scores it.
unset TESTBED_ASSETS TESTBED_PLUGINS
echo '{"min_height_m": 0.005}' >"$tmp/params.json"
if "$tmp/prefix/bin/testbed" bench --detector tiny-centroid --preset tiny_test --out "$tmp/runs/none" \
     2>"$tmp/err.txt"; then
  echo "FAIL: bench without --plugin accepted tiny-centroid"; exit 1
fi
grep -q "unknown detector 'tiny-centroid'" "$tmp/err.txt" || { cat "$tmp/err.txt"; exit 1; }
"$tmp/prefix/bin/testbed" bench --plugin "$plugin" --detector tiny-centroid --params "$tmp/params.json" \
  --preset tiny_test --scenes 2 --seed 1001 --out "$tmp/runs/run" --no-report --no-vsd >"$tmp/out.txt"
cat "$tmp/out.txt"
"$python" - "$tmp/runs/run" <<'PY'
import json, sys
run = sys.argv[1]
scores = json.load(open(f"{run}/SCORES.json"))
bench = json.load(open(f"{run}/bench.json"))
assert bench["detector"] == "tiny-centroid", bench["detector"]
assert scores["images"] == 2, scores["images"]
assert scores["counts"]["estimates"] > 0, scores["counts"]
for key in ("recall", "precision", "bop19_average_recall"):
    assert key in scores, key
lines = open(f"{run}/results.csv").read().split("\n")
assert lines[0] == "scene_id,im_id,obj_id,score,R,t,time" and len(lines) > 2
print("package test: tiny-centroid scored", scores["counts"]["estimates"], "estimates on", scores["images"], "images")
PY
# A program linking the installed static libraries.
"$tmp/build/tiny_render" tiny_test
# The Python package, when this build has it.
if ls "$build"/python/testbed/_testbed*.so >/dev/null 2>&1; then
  "$cmake_bin" --install "$build" --prefix "$tmp/prefix" --component python >/dev/null
  # It reads the installed assets (not the build's checkout), unless TESTBED_ASSETS says otherwise.
  env -u TESTBED_ASSETS PYTHONPATH="$tmp/prefix/lib/python3/dist-packages" "$python" -c "
import os, sys, testbed
prefix = sys.argv[1]
assert testbed.__file__.startswith(prefix), testbed.__file__
assert os.path.samefile(str(testbed.assets_dir()), prefix + '/share/testbed/assets'), testbed.assets_dir()
assert testbed.load_preset('tiny_test') is not None
print('installed python module:', len(testbed.models()), 'models, assets', testbed.assets_dir())" "$tmp/prefix"
  TESTBED_ASSETS="$src/assets" PYTHONPATH="$tmp/prefix/lib/python3/dist-packages" "$python" -c "
import os, sys, testbed
assert os.path.samefile(str(testbed.assets_dir()), sys.argv[1]), testbed.assets_dir()" "$src/assets"
fi
# TESTBED_PLUGINS loads it for every command.
TESTBED_PLUGINS="$plugin" "$tmp/prefix/bin/testbed" detect --help >/dev/null
if TESTBED_PLUGINS="$tmp/missing.so" "$tmp/prefix/bin/testbed" detect --help >/dev/null 2>"$tmp/err2.txt"; then
  echo "FAIL: a missing plug-in was accepted"; exit 1
fi
grep -q "error: TESTBED_PLUGINS: --plugin $tmp/missing.so: " "$tmp/err2.txt" || { cat "$tmp/err2.txt"; exit 1; }
echo "package test: ok in ${SECONDS} s"
