#!/usr/bin/env bash
# The images of docker/, built and run for real with podman (no Docker engine or registry is
# needed): builds the daemon, proxy and client images from docker/Dockerfile on a debian:bookworm
# base made by debootstrap from Debian's mirror, starts three nodes and nginx as
# docker/compose.yaml describes them, runs `sindyrl paper --seeds 1` through the proxy, crashes a
# node (its restart policy brings it back), kills another and starts a new container on its
# volume, and checks the healthchecks, the users and the /data volumes. docs/deployment.md says
# what it checks, what it does not and how long it takes.
#
#   sudo scripts/container-test.sh [--client PATH] [--port N] [--keep | --clean] [--refresh-base]
#
#   --client PATH    run this sindyrl (a host build) instead of the client image
#   --port N         the proxy's port on 127.0.0.1 (default: a free one)
#   --keep           leave the containers, network and volumes as they are at the end, passed
#                    or failed (remove them with scripts/container-test.sh --clean)
#   --clean          remove what a --keep run left, then exit
#   --refresh-base   debootstrap the base image again (default: reuse the cached one)
#
# Needs root (podman as root; apt-get). Caches under $SINDYRL_CT_CACHE
# (default /var/cache/sindyrl-container-test): the debootstrapped base as a tarball and the
# containers.conf it runs podman with. Image layers stay in podman's storage, ccache's objects
# in podman's cache mounts (/var/tmp/buildah-cache).
# Everything it starts is named sindyrl-ct-* and is removed on exit, also on failure.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

CACHE=${SINDYRL_CT_CACHE:-/var/cache/sindyrl-container-test}
NICE=${SINDYRL_CT_NICE:-10}             # the machine is shared: builds and containers niced
PREFIX=sindyrl-ct
NETWORK=$PREFIX-net
CLIENT=""
PORT=""
KEEP=0
REFRESH_BASE=0
CLEAN_ONLY=0

usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"; }
while [ $# -gt 0 ]; do
  case "$1" in
    --client) CLIENT=$(realpath "$2"); shift 2 ;;
    --port) PORT=$2; shift 2 ;;
    --keep) KEEP=1; shift ;;
    --clean) CLEAN_ONLY=1; shift ;;
    --refresh-base) REFRESH_BASE=1; shift ;;
    -h | --help) usage; exit 0 ;;
    *) echo "container-test: unknown argument '$1' (--help lists them)" >&2; exit 2 ;;
  esac
done

STARTED=$(date +%s)
PHASE_START=$STARTED
TIMINGS=()
say() { echo "container-test: $*"; }
ok() { echo "container-test: ok: $*"; }
fail() {
  echo "container-test: FAILED: $*" >&2
  exit 1
}
phase_done() {
  local now
  now=$(date +%s)
  TIMINGS+=("$(printf '%-28s %4d s' "$1" $((now - PHASE_START)))")
  PHASE_START=$now
}

[ "$(id -u)" -eq 0 ] || fail "run as root (podman as root, apt-get): sudo $0"

# ---- packages ------------------------------------------------------------------------------
packages=(podman runc debootstrap curl jq python3-yaml)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  say "installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# crun fails on this kind of host ("cgroups in hybrid mode"): runc. Podman's default ulimits
# cannot be set in some sandboxes: none.
mkdir -p "$CACHE"
printf '[containers]\ndefault_ulimits = []\n' >"$CACHE/containers.conf"
export CONTAINERS_CONF=$CACHE/containers.conf
pm() { nice -n "$NICE" podman --runtime /usr/sbin/runc "$@"; }

NODES=(node1 node2 node3)
container_of() { echo "$PREFIX-$1"; }

# ---- cleanup -------------------------------------------------------------------------------
dump_logs() {
  for c in $(podman ps -a --filter "name=^$PREFIX-" --format '{{.Names}}' 2>/dev/null); do
    echo "--- $c (last 40 lines) ---" >&2
    podman logs --tail 40 "$c" >&2 2>&1 || true
  done
}
# Containers, the network and the volumes named $PREFIX-*.
remove_all() {
  local -a names
  mapfile -t names < <(podman ps -a --filter "name=^$PREFIX-" --format '{{.Names}}' 2>/dev/null)
  if [ ${#names[@]} -gt 0 ]; then podman rm -f -t 2 "${names[@]}" >/dev/null 2>&1 || true; fi
  if podman network exists "$NETWORK" 2>/dev/null; then
    podman network rm -f "$NETWORK" >/dev/null || true
  fi
  mapfile -t names < <(podman volume ls --filter "name=^$PREFIX-" --format '{{.Name}}' 2>/dev/null)
  if [ ${#names[@]} -gt 0 ]; then podman volume rm -f "${names[@]}" >/dev/null || true; fi
}
# The script's own stdout and stderr: a trap runs inside whatever redirection was active (the
# paper's log, say), and its report must not go there.
exec 3>&1 4>&2
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  exec 1>&3 2>&4
  if [ -n "${CLIENT_PID:-}" ]; then kill "$CLIENT_PID" 2>/dev/null || true; fi
  [ $rc -ne 0 ] && [ $rc -ne 130 ] && [ $CLEAN_ONLY -eq 0 ] && dump_logs
  if [ $KEEP -eq 1 ]; then
    say "--keep: left running: $(podman ps --filter "name=^$PREFIX-" --format '{{.Names}}' |
      tr '\n' ' ')(proxy on http://127.0.0.1:$PORT; files in ${WORK:-}; remove with $0 --clean)"
    exit $rc
  fi
  remove_all
  [ -n "${WORK:-}" ] && rm -rf "$WORK"
  [ $CLEAN_ONLY -eq 1 ] || say "removed its containers, network and volumes"
  exit $rc
}
trap cleanup EXIT
trap 'echo "container-test: interrupted" >&4; exit 130' INT TERM
if [ $CLEAN_ONLY -eq 1 ]; then
  rm -rf /tmp/sindyrl-ct.*  # the files a --keep run left
  exit 0
fi
# A run that was killed before its trap ran leaves these behind; they would clash.
if [ -n "$(podman ps -a -q --filter "name=^$PREFIX-")" ] || podman network exists "$NETWORK"; then
  say "removing what an earlier run left"
  remove_all
fi
WORK=$(mktemp -d /tmp/sindyrl-ct.XXXXXX)
phase_done "packages"

# ---- the base image: debootstrap from Debian's mirror, no registry -------------------------
# minbase is what the official debian:bookworm-slim is made from (debuerreotype, minbase plus
# cleanups); one image serves as both names the Dockerfile uses. Its sources list the same
# suites as the official image (bookworm, -updates, -security).
BASE_TAR=$CACHE/debian-bookworm-minbase.tar
if [ $REFRESH_BASE -eq 1 ]; then
  rm -f "$BASE_TAR"
  podman rmi -f localhost/debian:bookworm localhost/debian:bookworm-slim >/dev/null 2>&1 || true
fi
if [ ! -s "$BASE_TAR" ]; then
  say "debootstrap --variant=minbase bookworm (about a minute; cached in $BASE_TAR)"
  rootfs=$CACHE/rootfs
  rm -rf "$rootfs"
  nice -n "$NICE" debootstrap --variant=minbase bookworm "$rootfs" http://deb.debian.org/debian \
    >"$CACHE/debootstrap.log" 2>&1 || fail "debootstrap failed: $(tail -5 "$CACHE/debootstrap.log")"
  rm -f "$rootfs/etc/apt/sources.list"
  cat >"$rootfs/etc/apt/sources.list.d/debian.sources" <<'EOF'
Types: deb
URIs: http://deb.debian.org/debian
Suites: bookworm bookworm-updates
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg

Types: deb
URIs: http://deb.debian.org/debian-security
Suites: bookworm-security
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
EOF
  rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/*.bin \
    "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/log/*.log
  tar -C "$rootfs" --numeric-owner -cf "$BASE_TAR.tmp" . && mv "$BASE_TAR.tmp" "$BASE_TAR"
  rm -rf "$rootfs"
  podman rmi -f localhost/debian:bookworm localhost/debian:bookworm-slim >/dev/null 2>&1 || true
fi
if ! podman image exists localhost/debian:bookworm; then
  podman import --quiet "$BASE_TAR" localhost/debian:bookworm >/dev/null
fi
podman tag localhost/debian:bookworm localhost/debian:bookworm-slim
ok "base image debian:bookworm (= bookworm-slim here) from debootstrap"
phase_done "base image"

# ---- compose.yaml, read: the services as this script runs them -----------------------------
# Only the keys this script translates to podman are allowed; any other key fails here, so the
# script cannot silently run something other than what compose.yaml says.
/usr/bin/python3 - "$ROOT/docker/compose.yaml" >"$WORK/compose.json" <<'EOF' ||
import json, os, re, sys, yaml
text = open(sys.argv[1]).read()
# Compose's ${NAME:-default}, from this environment as compose would; no other $ form is used.
text = re.sub(r"\$\{(\w+):-([^}]*)\}", lambda m: os.environ.get(m.group(1)) or m.group(2), text)
if "$" in "\n".join(l.split("#", 1)[0] for l in text.splitlines()):
    sys.exit("compose.yaml: a $ form other than ${NAME:-default}")
doc = yaml.safe_load(text)
known = {"image", "build", "restart", "command", "stop_grace_period", "environment", "volumes",
         "ports", "depends_on", "networks"}
(net_name, net), = doc["networks"].items()
(ipam,) = net["ipam"]["config"]
out = {"nodes": [], "proxy": None, "volumes": sorted(doc.get("volumes") or {}),
       "network": {"name": net_name, "subnet": ipam["subnet"]}}
if set(ipam) != {"subnet"}:
    sys.exit(f"compose.yaml: network {net_name}: only a subnet is translated, not {sorted(ipam)}")
for name, svc in doc["services"].items():
    extra = set(svc) - known
    if extra:
        sys.exit(f"compose.yaml: service {name}: keys {sorted(extra)} are not translated")
    if list(svc.get("networks") or {}) != [net_name]:
        sys.exit(f"compose.yaml: service {name}: must be on network {net_name} only")
    target = svc["build"]["target"]
    grace = str(svc.get("stop_grace_period", "10s"))
    m = re.fullmatch(r"(\d+)s", grace)
    if not m:
        sys.exit(f"compose.yaml: service {name}: stop_grace_period {grace!r}: want seconds")
    env = svc.get("environment") or {}
    if isinstance(env, list):
        env = dict(e.split("=", 1) for e in env)
    s = {"name": name, "image": svc["image"], "target": target,
         "ip": svc["networks"][net_name]["ipv4_address"],
         "restart": svc.get("restart", "no"), "command": svc.get("command") or [],
         "stop_grace": int(m.group(1)), "env": {k: str(v) for k, v in env.items()},
         "volumes": svc.get("volumes") or [], "ports": svc.get("ports") or [],
         "depends_healthy": sorted(k for k, v in (svc.get("depends_on") or {}).items()
                                   if v.get("condition") == "service_healthy")}
    if target == "sindyrld":
        out["nodes"].append(s)
    elif target == "proxy":
        out["proxy"] = s
    else:
        sys.exit(f"compose.yaml: service {name}: unknown build target {target!r}")
json.dump(out, sys.stdout)
EOF
  fail "docker/compose.yaml: cannot translate it (above)"
C=$WORK/compose.json
[ "$(jq -r '[.nodes[].name] | join(" ")' "$C")" = "${NODES[*]}" ] ||
  fail "compose.yaml: nodes $(jq -c '[.nodes[].name]' "$C"), nginx.conf routes to ${NODES[*]}"
[ "$(jq -r '.proxy.depends_healthy | join(" ")' "$C")" = "${NODES[*]}" ] ||
  fail "compose.yaml: the proxy must wait for the three nodes to be healthy"
for n in "${NODES[@]}"; do
  [ "$(jq -r --arg n "$n" '.nodes[] | select(.name == $n) | .env.SINDYRL_NODE_ID' "$C")" = "$n" ] ||
    fail "compose.yaml: $n: SINDYRL_NODE_ID must be its name (the session id prefix nginx routes by)"
done
NODE_IMAGE=localhost/$(jq -r '.nodes[0].image' "$C")
PROXY_IMAGE=localhost/$(jq -r '.proxy.image' "$C")
CLIENT_IMAGE=localhost/sindyrl/client:local
ok "compose.yaml: nodes ${NODES[*]} ($NODE_IMAGE), proxy ($PROXY_IMAGE) after they are healthy"

# ---- images --------------------------------------------------------------------------------
# --format docker: podman's default (OCI) image format has no HEALTHCHECK; --network host: the
# build's apt-get needs the mirror; --pull=never: FROM resolves to the local base or fails.
build_image() {
  local target=$1 tag=$2 t0
  t0=$(date +%s)
  say "building $tag (--target $target)"
  if ! pm build --pull=never --network host --format docker \
    --ignorefile docker/Dockerfile.dockerignore -f docker/Dockerfile --target "$target" \
    -t "$tag" . >"$WORK/build-$target.log" 2>&1; then
    tail -40 "$WORK/build-$target.log" >&2
    fail "podman build --target $target failed (log above)"
  fi
  ok "image $tag built in $(($(date +%s) - t0)) s ($(podman image inspect -f '{{.Size}}' "$tag" |
    awk '{printf "%.0f MB", $1 / 1e6}'))"
}
build_image sindyrld "$NODE_IMAGE"
phase_done "build: daemon image"
build_image proxy "$PROXY_IMAGE"
phase_done "build: proxy image"
if [ -z "$CLIENT" ]; then
  build_image client "$CLIENT_IMAGE"
  phase_done "build: client image"
fi

# What the images declare, before anything runs.
inspect() { podman image inspect -f "$2" "$1"; }
# Numeric users: Kubernetes' runAsNonRoot refuses an image whose USER is a name.
[ "$(inspect "$NODE_IMAGE" '{{.Config.User}}')" = 10001:10001 ] ||
  fail "$NODE_IMAGE: USER is '$(inspect "$NODE_IMAGE" '{{.Config.User}}')', not 10001:10001"
inspect "$NODE_IMAGE" '{{json .Config.Volumes}}' | jq -e 'has("/data")' >/dev/null ||
  fail "$NODE_IMAGE: no VOLUME /data"
hc=$(inspect "$NODE_IMAGE" '{{json .Config.Healthcheck}}')
jq -e '.Test | index("/usr/local/bin/sindyrl-healthcheck")' <<<"$hc" >/dev/null ||
  fail "$NODE_IMAGE: no HEALTHCHECK (built without --format docker?): $hc"
[ "$(inspect "$PROXY_IMAGE" '{{.Config.User}}')" = 10002:10002 ] ||
  fail "$PROXY_IMAGE: USER is '$(inspect "$PROXY_IMAGE" '{{.Config.User}}')', not 10002:10002"
if podman run --rm --entrypoint sh "$NODE_IMAGE" -c 'command -v c++ || command -v cmake' \
  >/dev/null 2>&1; then
  fail "$NODE_IMAGE contains a compiler or cmake"
fi
ok "images: daemon USER 10001:10001, VOLUME /data, HEALTHCHECK $(jq -c .Test <<<"$hc"); proxy USER 10002:10002; no compiler in the daemon image"

# ---- start: the network, three nodes on their volumes, then the proxy ----------------------
# compose.yaml's network, with its fixed addresses. compose also gives every service a DNS
# name there; podman 4.3 from Debian (CNI, no dnsname plugin) has no DNS on its networks, so
# the proxy gets the node names in /etc/hosts (nginx resolves them once, at start, either way).
pm network create --subnet "$(jq -r .network.subnet "$C")" "$NETWORK" >/dev/null ||
  fail "podman network create $(jq -r .network.subnet "$C") failed: set SINDYRL_NET to a free /24 (docker/compose.yaml)"
ip_of() { jq -r --arg n "$1" '.nodes[] | select(.name == $n) | .ip' "$C"; }
# Docker derives a container's MAC from its IPv4 address (since 28 it announces a random one),
# so a node replaced at the same address is reachable at once. Podman 4.3 with CNI picks a
# random MAC, and the proxy's ARP entry kept the old one: its connects to a replaced node timed
# out for 30-35 s. So the MAC is fixed as Docker's was: 02:42 and the four octets.
mac_of() {
  local -a octets
  IFS=. read -r -a octets <<<"$(ip_of "$1")"
  printf '02:42:%02x:%02x:%02x:%02x' "${octets[@]}"
}
hosts=()
for n in "${NODES[@]}"; do hosts+=(--add-host "$n:$(ip_of "$n")"); done
for v in $(jq -r '.volumes[]' "$C"); do pm volume create "$PREFIX-$v" >/dev/null; done

# start_node NAME: the service of compose.yaml as `podman run`.
start_node() {
  local n=$1 args=() env vol
  while IFS= read -r env; do args+=(-e "$env"); done < <(jq -r --arg n "$n" \
    '.nodes[] | select(.name == $n) | .env | to_entries[] | "\(.key)=\(.value)"' "$C")
  while IFS= read -r vol; do args+=(-v "$PREFIX-$vol"); done < <(jq -r --arg n "$n" \
    '.nodes[] | select(.name == $n) | .volumes[]' "$C")
  local -a cmd
  mapfile -t cmd < <(jq -r --arg n "$n" '.nodes[] | select(.name == $n) | .command[]' "$C")
  pm run -d --name "$(container_of "$n")" --hostname "$n" --network "$NETWORK" \
    --ip "$(ip_of "$n")" --mac-address "$(mac_of "$n")" "${hosts[@]}" "${args[@]}" \
    --restart "$(jq -r --arg n "$n" '.nodes[] | select(.name == $n) | .restart' "$C")" \
    --stop-timeout "$(jq -r --arg n "$n" '.nodes[] | select(.name == $n) | .stop_grace' "$C")" \
    "$NODE_IMAGE" "${cmd[@]}" >/dev/null 2>>"$WORK/podman-run.log" ||
    fail "podman run $n: $(tail -3 "$WORK/podman-run.log")"
}

# wait_healthy CONTAINER: runs the image's HEALTHCHECK as the engine would, every second
# here instead of every 10 s. Podman schedules healthchecks with systemd timers; without
# systemd (these machines) `podman run` logs "unable to get systemd connection to add
# healthchecks" (kept in podman-run.log) and `podman healthcheck run` is the check itself.
wait_healthy() {
  local c=$1 deadline=$(($(date +%s) + 30))
  until podman healthcheck run "$c" >/dev/null 2>&1; do
    [ "$(podman inspect -f '{{.State.Running}}' "$c")" = true ] ||
      fail "$c exited ($(podman inspect -f '{{.State.ExitCode}}' "$c")): $(podman logs --tail 5 "$c" 2>&1)"
    [ "$(date +%s)" -lt $deadline ] || fail "$c not healthy within 30 s"
    sleep 1
  done
  local status
  status=$(podman inspect -f '{{.State.Healthcheck.Status}}' "$c")
  [ "$status" = healthy ] || fail "$c: healthcheck passed but its status is '$status'"
}

for n in "${NODES[@]}"; do start_node "$n"; done
for n in "${NODES[@]}"; do wait_healthy "$(container_of "$n")"; done
ok "nodes ${NODES[*]} started on volumes $PREFIX-node{1,2,3}-data: healthy (podman healthcheck run)"

if [ -z "$PORT" ]; then
  PORT=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
fi
container_port=$(jq -r '.proxy.ports[0] | tostring | split(":") | last' "$C")
pm run -d --name "$PREFIX-proxy" --hostname proxy --network "$NETWORK" --ip "$(jq -r .proxy.ip "$C")" \
  "${hosts[@]}" -p "127.0.0.1:$PORT:$container_port" --restart "$(jq -r .proxy.restart "$C")" \
  "$PROXY_IMAGE" >/dev/null 2>>"$WORK/podman-run.log" ||
  fail "podman run proxy: $(tail -3 "$WORK/podman-run.log")"
URL=http://127.0.0.1:$PORT
deadline=$(($(date +%s) + 20))
until curl -fsS -m 2 "$URL/v1/nodes" >/dev/null 2>&1; do
  [ "$(podman inspect -f '{{.State.Running}}' "$PREFIX-proxy")" = true ] ||
    fail "the proxy exited: $(podman logs --tail 10 "$PREFIX-proxy" 2>&1)"
  [ "$(date +%s)" -lt $deadline ] || fail "the proxy does not answer on $URL within 20 s"
  sleep 0.5
done
nodes_json=$(curl -fsS "$URL/v1/nodes")
[ "$(jq -c .nodes <<<"$nodes_json")" = '["node1","node2","node3"]' ] || fail "/v1/nodes: $nodes_json"
for n in "${NODES[@]}"; do
  r=$(curl -sS -m 5 "$URL/nodes/$n/healthz")
  [ "$(jq -r .status <<<"$r" 2>/dev/null)" = ok ] || fail "/nodes/$n/healthz through the proxy: $r"
done
ok "proxy on $URL (published port $container_port): /v1/nodes and /nodes/NODE/healthz of each node"
phase_done "start"

# ---- users, volumes, healthcheck failing ---------------------------------------------------
# The processes as the host kernel sees them (no user namespace: uids are the host's).
check_uid() {
  local c=$1 want=$2 name=$3 uids ids
  uids=$(podman top "$c" huser hgroup | tail -n +2 | sort -u | tr -s ' \n' ' ')
  [ "$uids" = "$want $want " ] || fail "$c: its processes run as uid/gid '$uids', want $want $want"
  ids=$(podman exec "$c" id)
  [ "$ids" = "uid=$want($name) gid=$want($name) groups=$want($name)" ] ||
    fail "$c: podman exec id: '$ids', want $want($name)"
}
for n in "${NODES[@]}"; do check_uid "$(container_of "$n")" 10001 sindyrl; done
check_uid "$PREFIX-proxy" 10002 sindyrl-proxy
ok "non-root: every process of the nodes runs as uid and gid 10001 (sindyrl), of the proxy (nginx master and worker) as 10002 (sindyrl-proxy)"

for n in "${NODES[@]}"; do
  c=$(container_of "$n")
  mp=$(podman volume inspect -f '{{.Mountpoint}}' "$PREFIX-$n-data")
  own=$(stat -c '%u:%g %a' "$mp")
  [ "$own" = "10001:10001 750" ] || fail "volume $PREFIX-$n-data is '$own', want 10001:10001 750 (copied from the image's /data)"
  [ "$(podman inspect -f '{{range .Mounts}}{{if eq .Destination "/data"}}{{.Name}}{{end}}{{end}}' "$c")" = "$PREFIX-$n-data" ] ||
    fail "$c: /data is not the volume $PREFIX-$n-data"
  podman exec "$c" sh -c 'touch /data/.probe && rm /data/.probe' ||
    fail "$c: /data is not writable by the daemon's user"
  if podman exec "$c" sh -c 'touch /usr/local/bin/.probe' 2>/dev/null; then
    fail "$c: the daemon's user can write /usr/local/bin"
  fi
done
ok "/data: each node's named volume, owned by 10001:10001 mode 750 (from the image), writable by the daemon, the rest of the image not"

c=$(container_of node1)
if podman exec "$c" /usr/local/bin/sindyrl-healthcheck 1 >/dev/null 2>&1; then
  fail "the healthcheck passes against a closed port"
fi
podman exec "$c" /usr/local/bin/sindyrl-healthcheck >/dev/null || fail "the healthcheck fails in $c"
ok "healthcheck: exit 0 against the daemon, 1 against a closed port"
phase_done "users, volumes"

# ---- the client through the proxy ----------------------------------------------------------
# In the background and waited for: bash runs a trap only once its foreground command ends, and
# the client in a container ignores the SIGINT of a Ctrl-C (it is PID 1 there), so a Ctrl-C
# during the paper would wait for all of it. `wait` returns at once; cleanup stops the client.
sindyrl() {
  if [ -n "$CLIENT" ]; then
    (cd "$WORK" && exec nice -n "$NICE" "$CLIENT" "$@") &
  else
    pm run --rm --name "$PREFIX-client" --network host -v "$WORK:/work" "$CLIENT_IMAGE" "$@" &
  fi
  CLIENT_PID=$!
  wait "$CLIENT_PID"
}
t0=$(date +%s)
say "sindyrl paper --seeds 1 --server $URL"
if ! sindyrl paper --seeds 1 --server "$URL" --out paper >"$WORK/paper.log" 2>&1; then
  tail -30 "$WORK/paper.log" >&2
  fail "sindyrl paper through the proxy failed (log above)"
fi
[ -s "$WORK/paper/results.json" ] || fail "sindyrl paper wrote no results.json"
experiments=$(jq '.experiments | length' "$WORK/paper/results.json")
runs=$(jq '[.experiments[].runs[]] | length' "$WORK/paper/results.json")
podman logs "$PREFIX-proxy" 2>/dev/null >"$WORK/access.log"
# Creations per node, by the address of the node that answered (the last one nginx tried).
spread=$(grep '"POST /v1/sessions HTTP/1.1" 201' "$WORK/access.log" |
  sed -n 's/.*upstream=\([^ ]*, \)*\([0-9.]*\):[0-9]* upstream_status.*/\2/p' | sort | uniq -c |
  awk '{printf "%s%s=%s", sep, $2, $1; sep=" "}')
for n in "${NODES[@]}"; do
  grep -qF "$(ip_of "$n")=" <<<"$spread" || fail "no session of the paper went to $n: $spread"
done
errors=$(grep -cE '" [45][0-9][0-9] ' "$WORK/access.log" || true)
[ "$errors" -eq 0 ] || fail "the proxy answered $errors errors during the paper: $(grep -E '" [45][0-9][0-9] ' "$WORK/access.log" | head -3)"
alerts=$(grep -E '\[(emerg|alert|crit|error)\]' "$WORK/access.log" || true)
[ -z "$alerts" ] || fail "nginx logged errors during the paper: $(head -3 <<<"$alerts")"
for (( i = 0; i < ${#NODES[@]}; i++ )); do spread=${spread//$(ip_of "${NODES[$i]}")=/${NODES[$i]}=}; done
ok "sindyrl paper --seeds 1 through the proxy: $experiments experiments, $runs runs in $(($(date +%s) - t0)) s; sessions created per node: $spread; no 4xx/5xx and no nginx error in the proxy's log"
phase_done "paper through the proxy"

# ---- a node killed and started again on its volume -----------------------------------------
json=(-H 'Content-Type: application/json')
ids=()
for i in 1 2 3 4 5 6; do
  r=$(curl -sS "${json[@]}" --data-binary @api/examples/pendulum_session.json "$URL/v1/sessions")
  id=$(jq -r .id <<<"$r")
  [[ "$id" =~ ^node[123]-[0-9a-f]{16}$ ]] || fail "creating a session through the proxy: $r"
  ids+=("$id")
  r=$(curl -sS -o /dev/null -w '%{http_code}' "${json[@]}" \
    --data-binary @api/examples/pendulum_transitions.json "$URL/v1/sessions/$id/transitions")
  [ "$r" = 200 ] || fail "transitions for $id: $r"
  r=$(curl -sS -o /dev/null -w '%{http_code}' "${json[@]}" -d '{}' "$URL/v1/sessions/$id/refit")
  [ "$r" = 200 ] || fail "refit $id: $r"
done
# state ID: buffer size, model version and coefficients, as one line.
state() {
  local s m
  s=$(curl -sS "$URL/v1/sessions/$1") && m=$(curl -sS "$URL/v1/sessions/$1/model") &&
    jq -cn --argjson s "$s" --argjson m "$m" '[$s.buffer_size, $s.model_version, $m.coefficients]'
}
declare -A before
for id in "${ids[@]}"; do before[$id]=$(state "$id") || fail "reading $id"; done
victim=node2
crashed=node3
mine=()
for id in "${ids[@]}"; do [[ $id == $victim-* ]] && mine+=("$id"); done
[ ${#mine[@]} -gt 0 ] || fail "none of the 6 sessions went to $victim: ${ids[*]}"
[[ " ${ids[*]}" == *" $crashed-"* ]] || fail "none of the 6 sessions went to $crashed: ${ids[*]}"
files=$(find "$(podman volume inspect -f '{{.Mountpoint}}' "$PREFIX-$victim-data")" -type f | wc -l)
[ "$files" -gt 0 ] || fail "$victim wrote nothing into its volume"
listing=$(sindyrl sessions --server "$URL" --json) || fail "sindyrl sessions: $listing"
if [ "$(jq '[.nodes[] | select(.ok)] | length' <<<"$listing")" != 3 ] ||
  [ "$(jq '[.nodes[].sessions[]] | length' <<<"$listing")" != 6 ]; then
  fail "sindyrl sessions through the proxy: $listing"
fi
ok "6 sessions with 300 transitions and a refit each, ${#mine[@]} on $victim ($files files in its volume); sindyrl sessions lists all 6 on 3 nodes"

# same_state WHEN: every session answers as it did before, and plans.
same_state() {
  local id after r
  for id in "${ids[@]}"; do
    after=$(state "$id") || fail "reading $id $1"
    [ "$after" = "${before[$id]}" ] ||
      fail "$id changed $1: $(cut -c1-80 <<<"${before[$id]}") -> $(cut -c1-80 <<<"$after")"
    r=$(curl -sS -o /dev/null -w '%{http_code}' "${json[@]}" -d '{"x": [1, 0, 0], "t": 0}' \
      "$URL/v1/sessions/$id/act")
    [ "$r" = 200 ] || fail "act $id $1: $r"
  done
}

# A crash: sindyrld killed from outside the engine (SIGKILL to its host pid). compose's
# `restart: unless-stopped` brings the same container back, on the same volume.
c=$(container_of "$crashed")
pid=$(podman inspect -f '{{.State.Pid}}' "$c")
kill -KILL "$pid"
t0=$(date +%s)
until [ "$(podman inspect -f '{{.RestartCount}} {{.State.Running}}' "$c")" = "1 true" ]; do
  [ $(($(date +%s) - t0)) -lt 30 ] ||
    fail "$crashed was not restarted by its restart policy within 30 s: $(podman inspect -f '{{.State.Status}} restarts={{.RestartCount}}' "$c")"
  sleep 0.5
done
wait_healthy "$c"
same_state "after $crashed crashed"
ok "$crashed crashed (SIGKILL to its pid $pid): restarted by its restart policy, healthy in $(($(date +%s) - t0)) s, all 6 sessions unchanged (buffer size, model version, coefficients)"

c=$(container_of "$victim")
podman kill --signal KILL "$c" >/dev/null 2>>"$WORK/podman-run.log"
podman wait "$c" >/dev/null 2>&1 || true
podman rm -f "$c" >/dev/null 2>>"$WORK/podman-run.log"
for id in "${ids[@]}"; do
  r=$(curl -sS -w ' %{http_code}' "$URL/v1/sessions/$id")
  if [[ $id == $victim-* ]]; then
    [[ $r == *'"unavailable"'*' 503' ]] || fail "$id on the killed $victim: $r"
  else
    [[ $r == *' 200' ]] || fail "$id while $victim is down: $r"
  fi
done
r=$(curl -sS "${json[@]}" --data-binary @api/examples/pendulum_session.json "$URL/v1/sessions")
[[ $(jq -r .id <<<"$r") =~ ^node[13]- ]] || fail "creating with $victim down: $r"
ok "$victim killed (SIGKILL) and its container removed: its sessions 503 unavailable, the others 200, creation goes to the others"

t0=$(date +%s)
start_node "$victim"
wait_healthy "$c"
same_state "after $victim was replaced"
ok "a new $victim container on $PREFIX-$victim-data: healthy in $(($(date +%s) - t0)) s, all 6 sessions 200 with the same buffer size, model version and coefficients"
phase_done "kill and restart a node"

# ---- stop: SIGTERM reaches sindyrld as PID 1 -----------------------------------------------
c=$(container_of node1)
grace=$(jq -r '.nodes[0].stop_grace' "$C")
t0=$(date +%s)
podman stop -t "$grace" "$c" >/dev/null 2>>"$WORK/podman-run.log"
took=$(($(date +%s) - t0))
code=$(podman inspect -f '{{.State.ExitCode}}' "$c")
if [ "$code" != 0 ] || [ "$took" -ge "$grace" ]; then
  fail "podman stop $c: exit $code after $took s (137 after ${grace} s: SIGTERM was not handled)"
fi
ok "podman stop: node1 exited 0 after ${took} s on SIGTERM (grace ${grace} s)"
phase_done "stop"

total=$(($(date +%s) - STARTED))
say "timings (wall, nice $NICE, $(nproc) cores, load at the end $(cut -d' ' -f1-3 /proc/loadavg)):"
for t in "${TIMINGS[@]}"; do echo "    $t"; done
say "passed in $total s"
