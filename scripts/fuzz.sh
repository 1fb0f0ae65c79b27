#!/usr/bin/env bash
# Fuzzes the daemon's request handling (tests/fuzz) for a bounded time: builds the libFuzzer
# targets with clang, ASan and UBSan in build-fuzz/ (only the core, the server without its
# sockets, and the harnesses), runs each on a copy of its seed corpus and recorded findings,
# and prints executions, coverage and findings. Two targets share the time:
#   fuzz_api   the v1 API through the router (tests/fuzz/corpus, regressions): 3/4 of it
#   fuzz_http  the raw HTTP request parser (tests/fuzz/http_corpus, http_regressions): 1/4
#   FUZZ_SECONDS       how long to fuzz in all (default 60)
#   FUZZ_HTTP_SECONDS  of which fuzz_http (default a quarter; 0: only fuzz_api)
#   FUZZ_JOBS     parallel fuzzing processes (default 1)
#   FUZZ_BUILD    build directory (default build-fuzz)
#   FUZZ_CORPUS   a directory to keep fuzz_api's grown corpus in across runs (default: a
#                 temporary copy; fuzz_http's goes to FUZZ_CORPUS-http when set)
#   FUZZ_ARGS     more libFuzzer flags (e.g. -use_value_profile=1)
#   FUZZ_NO_REGRESSIONS=1  do not seed with the recorded findings (to fuzz on while one is
#                 not fixed yet: it would be found again at once)
# Exit 0 when nothing was found; 1 on a finding (its input is in $FUZZ_BUILD/findings/; replay
# it with $FUZZ_BUILD/tests/fuzz/fuzz_replay FILE, or fuzz_http_replay for fuzz_http, then add
# it to tests/fuzz/regressions/ or http_regressions/).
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
cmake --build "$build" -j "$(nproc)" --target fuzz_api fuzz_replay fuzz_http fuzz_http_replay \
  >/dev/null
built=$(date +%s)
echo "fuzz: built $build/tests/fuzz/fuzz_api and fuzz_http in $((built - start)) s"

http_seconds=${FUZZ_HTTP_SECONDS:-$((seconds / 4))}
api_seconds=$((seconds - http_seconds))
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
rm -rf "$build/findings"
mkdir -p "$build/findings"
# Leak checks on: a request that leaks is a finding too. A smaller quarantine and no malloc
# fill double the speed (most of the time went to touching fresh pages).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:quarantine_size_mb=16:max_malloc_fill_size=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
failed=0

# fuzz TARGET SECONDS SEEDS REGRESSIONS DICT CORPUS_DIR
fuzz() {
  local target=$1 secs=$2 seeds_dir=$3 regressions=$4 dict=$5 corpus_dir=$6
  [ "$secs" -gt 0 ] || return 0
  mkdir -p "$corpus_dir"
  cp "$seeds_dir"/* "$corpus_dir/"
  if [ -z "${FUZZ_NO_REGRESSIONS:-}" ]; then
    find "$regressions" -type f ! -name '.*' -exec cp {} "$corpus_dir/" \;
  fi
  local seeds log status
  seeds=$(ls "$corpus_dir" | wc -l)
  log="$work/$target.log"
  local args=(-max_total_time="$secs" -max_len=16384 -timeout=10 -rss_limit_mb=2048
              -dict="$dict" -artifact_prefix="$build/findings/$target-" -print_final_stats=1
              ${FUZZ_ARGS:-})
  set +e
  if [ "$jobs" -gt 1 ]; then
    "$build/tests/fuzz/$target" "${args[@]}" -fork="$jobs" -ignore_crashes=0 "$corpus_dir" \
      >"$log" 2>&1
  else
    "$build/tests/fuzz/$target" "${args[@]}" "$corpus_dir" >"$log" 2>&1
  fi
  status=$?
  set -e
  cp "$log" "$build/$target.log"
  local execs last cov ft corpus findings
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | awk '{s += $2} END {print s + 0}')
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  cov=$(echo "$last" | grep -o 'cov: [0-9]*' | awk '{print $2}')
  ft=$(echo "$last" | grep -o 'ft: [0-9]*' | awk '{print $2}')
  corpus=$(ls "$corpus_dir" | wc -l)
  findings=$(find "$build/findings" -type f -name "$target-*" | wc -l)
  echo "fuzz: $target ${secs} s, ${execs} executions ($((execs / secs))/s)," \
    "cov ${cov:-?}, ft ${ft:-?}, corpus ${seeds} -> ${corpus} inputs, ${findings} findings," \
    "log $build/$target.log"
  if [ "$status" -ne 0 ] || [ "$findings" -ne 0 ]; then
    echo "fuzz: $target FINDING (exit $status):" >&2
    grep -E -A12 'sindyrl fuzz finding|ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error|Test unit written' \
      "$log" | head -60 >&2
    failed=1
  fi
}

fuzz fuzz_api "$api_seconds" tests/fuzz/corpus tests/fuzz/regressions tests/fuzz/fuzz_api.dict \
  "${FUZZ_CORPUS:-$work/corpus}"
http_corpus=$work/http_corpus
[ -n "${FUZZ_CORPUS:-}" ] && http_corpus=$FUZZ_CORPUS-http
fuzz fuzz_http "$http_seconds" tests/fuzz/http_corpus tests/fuzz/http_regressions \
  tests/fuzz/fuzz_http.dict "$http_corpus"
if [ "$failed" -ne 0 ]; then
  exit 1
fi
echo "fuzz: no finding"
