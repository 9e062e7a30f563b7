#!/usr/bin/env bash
# Quick start, command 2: install the Debian packages, build, run the whole test suite.
# Usage: bash tools/run_tests.sh      (ctest arguments may follow, e.g. -R Render)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/tools/install_deps.sh"
bash "$root/tools/build.sh"
cd "${BUILD_DIR:-$root/build}"
ctest --output-on-failure -j2 --timeout 900 "$@"
