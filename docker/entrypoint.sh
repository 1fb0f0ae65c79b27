#!/bin/sh
# The image's entrypoint: sindyrld on all interfaces with its data in /data and the node id
# from the environment; extra arguments go to sindyrld (e.g. --threads 16 --tokens FILE).
#
#   SINDYRL_NODE_ID   node name, the prefix of every session id (letters, digits); empty: none
#   SINDYRL_DATA_DIR  where sessions persist (default /data, the image's volume); empty: none
#   SINDYRL_HOST      listen address (default 0.0.0.0)
#   SINDYRL_PORT      listen port (default 8080)
#   SINDYRLD          the binary (default sindyrld on PATH; tests/deploy points it at a build)
# Set these through the environment, not as arguments: sindyrld refuses an option given twice.
set -eu
set -- --host "${SINDYRL_HOST:-0.0.0.0}" --port "${SINDYRL_PORT:-8080}" "$@"
if [ -n "${SINDYRL_DATA_DIR-/data}" ]; then
  set -- --data-dir "${SINDYRL_DATA_DIR-/data}" "$@"
fi
if [ -n "${SINDYRL_NODE_ID:-}" ]; then
  set -- --node-id "$SINDYRL_NODE_ID" "$@"
fi
# exec: sindyrld is PID 1 and gets docker's SIGTERM itself (it waits for it with sigwait, which
# works for PID 1 because the signal is blocked, not left at its default action).
exec "${SINDYRLD:-sindyrld}" "$@"
