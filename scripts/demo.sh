#!/usr/bin/env bash
# The quick-start demo on a built tree (it builds nothing): starts build/server/sindyrld on a
# free loopback port, runs the curl walkthrough of api/examples/ against it, prints the fitted
# equations, and stops the daemon. BUILD_DIR overrides build/. Needs curl and jq.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${BUILD_DIR:-build}"
DAEMON="$BUILD_DIR/server/sindyrld"
if [ ! -x "$DAEMON" ]; then
  echo "demo: $DAEMON not found; build first (scripts/build.sh)" >&2
  exit 1
fi
for tool in curl jq; do
  command -v "$tool" >/dev/null || { echo "demo: $tool is needed (scripts/install-deps.sh)" >&2; exit 1; }
done

WORK="$(mktemp -d)"
PID=""
cleanup() {
  if [ -n "$PID" ] && kill -0 "$PID" 2>/dev/null; then
    kill -TERM "$PID"
    wait "$PID" || true
  fi
  rm -rf "$WORK"
}
trap cleanup EXIT

"$DAEMON" --host 127.0.0.1 --port 0 --port-file "$WORK/port" --log-level warn &
PID=$!
for _ in $(seq 100); do
  [ -s "$WORK/port" ] && break
  kill -0 "$PID" 2>/dev/null || { echo "demo: sindyrld exited at start-up" >&2; exit 1; }
  sleep 0.05
done
[ -s "$WORK/port" ] || { echo "demo: sindyrld did not start" >&2; exit 1; }
export BASE_URL="http://127.0.0.1:$(cat "$WORK/port")"
echo "demo: sindyrld listening on $BASE_URL"

api/examples/walkthrough.sh | tee "$WORK/walkthrough.out"

echo
echo "Fitted equations (SINDy, STLSQ, from 300 noise-free pendulum transitions):"
grep -E "^\([A-Za-z_][A-Za-z0-9_]*\)' = " "$WORK/walkthrough.out"

kill -TERM "$PID"
status=0
wait "$PID" || status=$?
PID=""
echo "demo: sindyrld stopped (exit $status)"
exit "$status"
