#!/usr/bin/env bash
# Installs the Debian packages sindyrl needs to build, test and run its experiments.
# Safe to run again: it installs only what is missing. Needs root (or sudo).
set -euo pipefail

packages=(
  build-essential cmake pkg-config git ca-certificates
  libeigen3-dev libcpp-httplib-dev nlohmann-json3-dev libspdlog-dev catch2
  libcli11-dev libbenchmark-dev
  libsimdjson-dev  # POST .../transitions on the hot path (server/codec/fast_transitions.cpp)
  libsleef-dev  # the rollout kernel's vector atan2, sin/cos, hypot, log (common/planner)
  gnuplot-nox python3-numpy curl jq
  nginx-light  # tests/deploy runs docker/nginx.conf in front of three daemons
  python3-venv python3-wheel python3-wheel-whl  # client/python: the offline venv install test
  clang-14 libclang-rt-14-dev  # scripts/fuzz.sh: clang with libFuzzer, ASan, UBSan runtimes
  chromium  # tests/browser: the dashboard in headless Chromium (over the DevTools pipe)
  nodejs    # tests/ui: the page's scripts under node --test
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
