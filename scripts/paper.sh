#!/usr/bin/env bash
# The main job: installs missing packages, builds, and runs every experiment of the study
# (`sindyrl paper`, with a daemon of its own on a free loopback port). Extra arguments go to
# `sindyrl paper` (e.g. --seeds 10 --out DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build.sh
exec ./build/client/sindyrl paper "$@"
