#!/usr/bin/env bash
# Configures and builds the testbed in build/ (Release, ccache when present).
# Usage: tools/build.sh [extra cmake args]   Environment: JOBS (default 2), BUILD_DIR (build)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${BUILD_DIR:-$root/build}
jobs=${JOBS:-2}
# ccache keys on paths relative to the checkout, so a second clone (CI's fresh one) reuses
# the objects another clone on this machine compiled.
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$root}
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$build" -j"$jobs"
