#!/usr/bin/env bash
# Fuzzes the v1 API's request parsing and validation (tests/fuzz) for a bounded time: builds
# the libFuzzer target with clang, ASan and UBSan in build-fuzz/ (only the core, the server's
# parsers and the harness), runs it on a copy of the seed corpus and the recorded findings,
# and prints executions, coverage and findings.
#   FUZZ_SECONDS  how long to fuzz (default 60)
#   FUZZ_JOBS     parallel fuzzing processes (default 1)
#   FUZZ_BUILD    build directory (default build-fuzz)
#   FUZZ_CORPUS   a directory to keep the grown corpus in across runs (default: a temporary copy)
#   FUZZ_ARGS     more libFuzzer flags (e.g. -use_value_profile=1)
#   FUZZ_NO_REGRESSIONS=1  do not seed with tests/fuzz/regressions (to fuzz on while a recorded
#                 finding is not fixed yet: it would be found again at once)
# Exit 0 when nothing was found; 1 on a finding (its input is in $FUZZ_BUILD/findings/; replay
# it with $FUZZ_BUILD/tests/fuzz/fuzz_replay FILE, then add it to tests/fuzz/regressions/).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${FUZZ_SECONDS:-60}
jobs=${FUZZ_JOBS:-1}
build=${FUZZ_BUILD:-build-fuzz}
cxx=$(command -v clang++-14 || command -v clang++ || true)
if [ -z "$cxx" ]; then
  echo "fuzz: no clang++ (scripts/install-deps.sh installs clang-14 and libclang-rt-14-dev)" >&2
  exit 2
fi

launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
start=$(date +%s)
cmake -S . -B "$build" -DSINDYRL_FUZZ=ON -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" >/dev/null
cmake --build "$build" -j "$(nproc)" --target fuzz_api fuzz_replay >/dev/null
built=$(date +%s)
echo "fuzz: built $build/tests/fuzz/fuzz_api in $((built - start)) s"

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
corpus_dir=${FUZZ_CORPUS:-$work/corpus}
rm -rf "$build/findings"
mkdir -p "$corpus_dir" "$build/findings"
cp tests/fuzz/corpus/* "$corpus_dir/"
if [ -z "${FUZZ_NO_REGRESSIONS:-}" ]; then
  find tests/fuzz/regressions -type f ! -name '.*' -exec cp {} "$corpus_dir/" \;
fi
seeds=$(ls "$corpus_dir" | wc -l)

# Leak checks on: a request that leaks is a finding too. A smaller quarantine and no malloc
# fill double the speed (most of the time went to touching fresh pages).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:quarantine_size_mb=16:max_malloc_fill_size=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
args=(-max_total_time="$seconds" -max_len=16384 -timeout=10 -rss_limit_mb=2048
      -dict=tests/fuzz/fuzz_api.dict -artifact_prefix="$build/findings/" -print_final_stats=1
      ${FUZZ_ARGS:-})
set +e
if [ "$jobs" -gt 1 ]; then
  "$build/tests/fuzz/fuzz_api" "${args[@]}" -fork="$jobs" -ignore_crashes=0 "$corpus_dir" \
    >"$work/log" 2>&1
else
  "$build/tests/fuzz/fuzz_api" "${args[@]}" "$corpus_dir" >"$work/log" 2>&1
fi
status=$?
set -e
cp "$work/log" "$build/fuzz.log"

execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/log" | awk '{s += $2} END {print s + 0}')
last=$(grep -E '^#[0-9]+' "$work/log" | tail -1 || true)
cov=$(echo "$last" | grep -o 'cov: [0-9]*' | awk '{print $2}')
ft=$(echo "$last" | grep -o 'ft: [0-9]*' | awk '{print $2}')
corpus=$(ls "$corpus_dir" | wc -l)
findings=$(find "$build/findings" -type f | wc -l)
echo "fuzz: ${seconds} s, ${execs} executions ($((execs / (seconds > 0 ? seconds : 1)))/s)," \
  "cov ${cov:-?}, ft ${ft:-?}, corpus ${seeds} -> ${corpus} inputs, ${findings} findings," \
  "log $build/fuzz.log"
if [ "$status" -ne 0 ] || [ "$findings" -ne 0 ]; then
  echo "fuzz: FINDING (exit $status):" >&2
  grep -E -A12 'sindyrl fuzz finding|ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error|Test unit written' \
    "$work/log" | head -60 >&2
  exit 1
fi
echo "fuzz: no finding"
