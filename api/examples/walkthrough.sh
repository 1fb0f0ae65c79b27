#!/usr/bin/env bash
# The curl walkthrough of api/examples/README.md against a running sindyrld: runs the ```bash
# block of each numbered step ("## N. ..."), exactly as the page shows it, in one shell from
# the repository root, and prints "== N. TITLE" before each step's output. Needs curl and jq.
# BASE_URL defaults to http://127.0.0.1:8080. A command that fails stops it (exit 1).
#
# What each step prints is what the page shows under it: tests/integration/test_walkthrough.cpp
# runs this against a live daemon and compares the two.
set -euo pipefail

cd "$(dirname "$0")/../.."
export BASE_URL="${BASE_URL:-http://127.0.0.1:8080}"

# Each numbered step's bash lines, after an echo of its title.
script=$(awk '
  /^## [0-9]+\./ { step = 1; title = substr($0, 4); printf "echo %c== %s%c\n", 39, title, 39; next }
  /^## /         { step = 0; next }
  /^```bash$/    { if (step) copying = 1; next }
  /^```$/        { copying = 0; next }
  copying        { print }
' api/examples/README.md)

bash -euo pipefail -c "$script"
