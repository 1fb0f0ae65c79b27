# Three sindyrld nodes behind nginx (docker/nginx.conf routes by the session id's node prefix).
#   docker compose -f docker/compose.yaml up --build -d
#   curl -sS localhost:8080/v1/nodes      # {"nodes": ["node1", "node2", "node3"]}
#   build/client/sindyrl paper --server http://localhost:8080
#   build/client/sindyrl sessions --server http://localhost:8080
# Each node keeps its sessions in its own volume (node1-data, ...), so `docker compose restart
# node2` brings node2's sessions back. See docs/deployment.md.
#
# Fixed addresses: nginx resolves node1..3 once, at start, and a restarted or recreated
# container may come back at another address (podman gave a new one on every restart here;
# Docker may too, and does for a recreated one), so without them the proxy would keep sending
# a node's sessions to its old address until the proxy itself restarts. SINDYRL_NET (default
# 172.29.213) is the network's first three octets: set it if that /24 is taken on the host.
# (No ip_range to keep dynamic addresses apart: podman refuses a fixed address outside it, and
# so did Docker 25.0.0.)
name: sindyrl

x-node: &node
  image: sindyrl/sindyrld:local
  build:
    context: ..
    dockerfile: docker/Dockerfile
    target: sindyrld
  restart: unless-stopped
  # The image's HEALTHCHECK (GET /healthz) decides when the proxy may start.
  command: ["--threads", "16", "--log-level", "info"]
  stop_grace_period: 10s

services:
  node1:
    <<: *node
    environment:
      SINDYRL_NODE_ID: node1
    volumes:
      - node1-data:/data
    networks:
      sindyrl:
        ipv4_address: ${SINDYRL_NET:-172.29.213}.11
  node2:
    <<: *node
    environment:
      SINDYRL_NODE_ID: node2
    volumes:
      - node2-data:/data
    networks:
      sindyrl:
        ipv4_address: ${SINDYRL_NET:-172.29.213}.12
  node3:
    <<: *node
    environment:
      SINDYRL_NODE_ID: node3
    volumes:
      - node3-data:/data
    networks:
      sindyrl:
        ipv4_address: ${SINDYRL_NET:-172.29.213}.13

  proxy:
    image: sindyrl/proxy:local
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: proxy
    restart: unless-stopped
    ports:
      - "8080:8080"
    networks:
      sindyrl:
        ipv4_address: ${SINDYRL_NET:-172.29.213}.10
    # nginx resolves node1..3 once, at start: it starts after the nodes are healthy.
    depends_on:
      node1:
        condition: service_healthy
      node2:
        condition: service_healthy
      node3:
        condition: service_healthy

networks:
  sindyrl:
    ipam:
      config:
        - subnet: ${SINDYRL_NET:-172.29.213}.0/24

volumes:
  node1-data:
  node2-data:
  node3-data:
