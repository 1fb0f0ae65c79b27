#!/usr/bin/env bash
# The whole test suite: installs missing packages, builds, runs every test under ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
cd build
ctest --output-on-failure -j "$(nproc)" --timeout 300 "$@"
