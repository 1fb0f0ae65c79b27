#!/usr/bin/env bash
# Configures and builds sindyrl into build/ (Release-with-debug-info). Installs missing
# Debian packages first. Uses ccache when it is installed (a developer's machine; CI has none).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" >/dev/null
cmake --build build -j "$(nproc)"
