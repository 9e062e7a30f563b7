#!/usr/bin/env bash
# Installs the Debian 12 packages the testbed needs to build, test and run.
# Usage: sudo tools/install_deps.sh   (idempotent; safe to re-run)
set -euo pipefail
PKGS=(
  build-essential cmake pkg-config ccache git time
  lld                                 # fast linker (about 100 test executables)
  libembree-dev libtbb-dev            # ray casting (sim)
  libopencv-dev libopencv-contrib-dev # images, features (sim, detectors)
  libpng-dev                          # PNG decoding with quiet errors (models/image_decode)
  libdeflate-dev zlib1g-dev           # PNG encoding of the BOP writer (sim/png_encode)
  libassimp-dev                       # OBJ/PLY/STL/FBX/DAE loading (models)
  libtinygltf-dev libstb-dev          # glTF 2.0 loading/export (models)
  libosmesa6-dev                      # offscreen GL rasteriser (sim cross-check)
  libeigen3-dev nlohmann-json3-dev libcli11-dev libsqlite3-dev
  libbullet-dev                       # physics settling (scenes)
  libpcl-dev libssl-dev               # point clouds (detectors/tod learning), SHA-1 cache keys
  libgtest-dev libgmock-dev libbenchmark-dev
  pybind11-dev python3-dev python3-numpy python3-pytest  # the Python module (python/), 16 s
  python3-torch                       # on-the-fly PyTorch data (python/testbed/torch_data.py), 46 s
  libpq-dev postgresql                # PostgreSQL experiment database (eval/experiment_db_pg.cc), its test server
  slurm-wlm munge                     # a one-node Slurm cluster for tests/tools/slurm_cluster_cli_test.cc
)
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; fi
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#PKGS[@]} packages present"
else
  echo "install_deps: installing ${#missing[@]} packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  echo "install_deps: done"
fi

# ------------------------------------------------------------------ report tooling
# HTML reports (eval/report.cc) inline Vega / Vega-Lite / vega-embed from npm, and
# tests/tools/report_chromium_test.cc renders them in headless Chromium. Node.js and npm
# come from Debian unless already present (e.g. a NodeSource nodejs, which bundles npm);
# the npm packages are pinned to the versions the report was tested with and go to
# third_party/npm (git-ignored). Re-running is a no-op once the stamp matches.
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
web_missing=()
command -v node >/dev/null 2>&1 || web_missing+=(nodejs)
command -v npm >/dev/null 2>&1 || web_missing+=(npm)
command -v chromium >/dev/null 2>&1 || web_missing+=(chromium)
if [ ${#web_missing[@]} -gt 0 ]; then
  echo "install_deps: installing ${web_missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${web_missing[@]}" >/dev/null
fi
VEGA_PKGS=(vega@5.33.1 vega-lite@5.23.0 vega-embed@6.29.0)
npm_dir="$root/third_party/npm"
if [ "$(cat "$npm_dir/.testbed_stamp" 2>/dev/null)" = "${VEGA_PKGS[*]}" ] &&
   [ -f "$npm_dir/node_modules/vega-embed/build/vega-embed.min.js" ]; then
  echo "install_deps: ${VEGA_PKGS[*]} present in $npm_dir"
else
  echo "install_deps: npm install ${VEGA_PKGS[*]} into $npm_dir"
  mkdir -p "$npm_dir"
  npm install --no-audit --no-fund --prefix "$npm_dir" "${VEGA_PKGS[@]}" >/dev/null
  echo "${VEGA_PKGS[*]}" > "$npm_dir/.testbed_stamp"
fi
