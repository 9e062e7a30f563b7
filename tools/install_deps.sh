#!/usr/bin/env bash
# Installs the Debian 12 packages the testbed needs to build, test and run.
# Usage: sudo tools/install_deps.sh   (idempotent; safe to re-run)
set -euo pipefail
PKGS=(
  build-essential cmake pkg-config ccache git
  libembree-dev libtbb-dev            # ray casting (sim)
  libopencv-dev libopencv-contrib-dev # images, features (sim, detectors)
  libassimp-dev                       # OBJ/PLY/STL/FBX/DAE loading (models)
  libtinygltf-dev libstb-dev          # glTF 2.0 loading/export (models)
  libosmesa6-dev                      # offscreen GL rasteriser (sim cross-check)
  libeigen3-dev nlohmann-json3-dev libcli11-dev libsqlite3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
)
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; fi
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#PKGS[@]} packages present"
  exit 0
fi
echo "install_deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install_deps: done"
