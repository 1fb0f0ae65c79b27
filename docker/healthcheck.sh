#!/bin/bash
# The image's HEALTHCHECK: GET /healthz on the daemon's port with bash's /dev/tcp, so the
# runtime image needs no curl. Healthy: status 200 and {"status":"ok"}. Exit 0 healthy, 1 not.
#   healthcheck.sh [PORT]   (default $SINDYRL_PORT, else 8080; host 127.0.0.1)
set -u
port="${1:-${SINDYRL_PORT:-8080}}"
exec 3<>"/dev/tcp/127.0.0.1/$port" || exit 1
printf 'GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n' >&3 || exit 1
# The daemon closes the connection after the answer (Connection: close); the caller's timeout
# (HEALTHCHECK --timeout) bounds a daemon that hangs.
answer="$(cat <&3)"
exec 3<&-
case "$answer" in
  "HTTP/1.1 200"*'"status":"ok"'*) exit 0 ;;
  *) exit 1 ;;
esac
