#!/usr/bin/env bash
# Configures and builds sindyrl into build/ (Release-with-debug-info). Installs missing
# Debian packages first.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build -j "$(nproc)"
