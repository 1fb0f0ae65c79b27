#!/usr/bin/env bash
# The whole performance comparison in one command: builds the benchmarks, runs ours and, right
# after, the NumPy peers on the same data, then the HTTP benchmarks against a real daemon on
# loopback, and writes docs/performance.md (the tables, the ratios, date and commit).
#
#   scripts/bench.sh            full run (a few minutes), rewrites docs/performance.md
#   scripts/bench.sh --quick    smoke run; writes $BUILD_DIR/bench-results/performance.md only
#
# BUILD_DIR (default build) is configured as RelWithDebInfo if needed. The machine should be
# otherwise idle: figures are single runs on shared cores. PPO_BUDGET and GRADIENT_BUDGET
# (surrogate steps; default 3,000,000 and 20,000,000) cap the time-to-return runs of the dyna
# trainers and of the PyTorch peer, which are most of a full run's time.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
BUILD_DIR=${BUILD_DIR:-build}
QUICK=0
if [[ "${1:-}" == "--quick" ]]; then QUICK=1; fi

./scripts/install-deps.sh  # only what is missing (libbenchmark-dev, python3-numpy, ...)

PY=/usr/bin/python3
if ! "$PY" -c 'import numpy' 2>/dev/null; then
  echo "bench.sh: $PY has no NumPy (apt-get install python3-numpy)" >&2
  exit 1
fi
# PyTorch only for the policy peer: the benchmarks' own dependency, not the product's or CI's.
if ! dpkg-query -W -f='${Status}' python3-torch 2>/dev/null | grep -q "install ok installed"; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "bench.sh: installing python3-torch (the PyTorch policy peer)"
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends python3-torch
fi

if [[ ! -f "$BUILD_DIR/CMakeCache.txt" ]]; then
  cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
fi
cmake --build "$BUILD_DIR" -j "$(nproc)" --target sindyrl_bench sindyrl_bench_policy \
  sindyrl_bench_fit sindyrl_bench_http sindyrld
if [[ ! -x "$BUILD_DIR/bench/sindyrl_bench" ]]; then
  echo "bench.sh: no benchmarks were built (is libbenchmark-dev installed?)" >&2
  exit 1
fi

OUT="$BUILD_DIR/bench-results"
rm -rf "$OUT"
mkdir -p "$OUT"
if [[ $QUICK == 1 ]]; then
  MIN_TIME=0.05; PEER_TIME=0.2; HTTP_FLAGS=(--quick); DOC="$OUT/performance.md"
  PPO_BUDGET=${PPO_BUDGET:-40000}; GRADIENT_BUDGET=${GRADIENT_BUDGET:-160000}
else
  MIN_TIME=0.5; PEER_TIME=1.0; HTTP_FLAGS=(); DOC="$ROOT/docs/performance.md"
  PPO_BUDGET=${PPO_BUDGET:-3000000}; GRADIENT_BUDGET=${GRADIENT_BUDGET:-20000000}
fi

echo "== ours: fits, planners, scaling (single-threaded)"
"$BUILD_DIR/bench/sindyrl_bench" --export "$OUT/data" --benchmark_min_time="$MIN_TIME" \
  --benchmark_out="$OUT/core.json" --benchmark_out_format=json
echo "== ours: the mechanical systems' refits, mass-matrix form beside explicit degree 3"
"$BUILD_DIR/bench/sindyrl_bench_fit" --benchmark_min_time="$MIN_TIME" \
  --benchmark_out="$OUT/fit.json" --benchmark_out_format=json
echo "== ours, per instruction set (forced with SINDYRL_KERNEL)"
for isa in baseline avx2 avx512; do
  SINDYRL_KERNEL=$isa "$BUILD_DIR/bench/sindyrl_bench" --isa --benchmark_min_time="$MIN_TIME" \
    --benchmark_out="$OUT/isa_$isa.json" --benchmark_out_format=json
done
echo "== NumPy peers on the same data"
"$PY" bench/peers/numpy_peers.py "$OUT/data" --out "$OUT/peers.json" --min-time "$PEER_TIME"
echo "== ours: the dyna policies (act, trainers, time to a return on Pendulum-v1)"
"$BUILD_DIR/bench/sindyrl_bench_policy" --export "$OUT/data" --ppo-budget "$PPO_BUDGET" \
  --gradient-budget "$GRADIENT_BUDGET" --benchmark_min_time="$MIN_TIME" \
  --benchmark_out="$OUT/policy.json" --benchmark_out_format=json
echo "== PyTorch peer of the policy (act, PPO) on the same starts"
"$PY" bench/peers/torch_policy.py "$OUT/data" --out "$OUT/torch.json" --min-time "$PEER_TIME" \
  --ppo-budget "$PPO_BUDGET"
echo "== HTTP against a real daemon"
"$BUILD_DIR/bench/sindyrl_bench_http" --daemon "$BUILD_DIR/server/sindyrld" --out "$OUT/http.json" \
  "${HTTP_FLAGS[@]}"

COMMIT=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
if [[ -n "$(git status --porcelain 2>/dev/null)" ]]; then COMMIT="$COMMIT + uncommitted changes"; fi
FLAGS=$(sed -n 's/^CMAKE_CXX_FLAGS_RELWITHDEBINFO:STRING=//p' "$BUILD_DIR/CMakeCache.txt")
BUILD_TYPE=$(sed -n 's/^CMAKE_BUILD_TYPE:STRING=//p' "$BUILD_DIR/CMakeCache.txt")
echo "== report"
"$PY" bench/report.py --results "$OUT" --template bench/performance_template.md --out "$DOC" \
  --commit "$COMMIT" --flags "$BUILD_TYPE: $FLAGS -std=c++20"
