# Three sindyrld nodes behind nginx (docker/nginx.conf routes by the session id's node prefix).
#   docker compose -f docker/compose.yaml up --build -d
#   curl -sS localhost:8080/v1/nodes      # {"nodes": ["node1", "node2", "node3"]}
#   build/client/sindyrl paper --server http://localhost:8080
#   build/client/sindyrl sessions --server http://localhost:8080
# Each node keeps its sessions in its own volume (node1-data, ...), so `docker compose restart
# node2` brings node2's sessions back. See docs/deployment.md.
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
  node2:
    <<: *node
    environment:
      SINDYRL_NODE_ID: node2
    volumes:
      - node2-data:/data
  node3:
    <<: *node
    environment:
      SINDYRL_NODE_ID: node3
    volumes:
      - node3-data:/data

  proxy:
    image: sindyrl/proxy:local
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: proxy
    restart: unless-stopped
    ports:
      - "8080:8080"
    # nginx resolves node1..3 once, at start: it starts after the nodes are healthy.
    depends_on:
      node1:
        condition: service_healthy
      node2:
        condition: service_healthy
      node3:
        condition: service_healthy

volumes:
  node1-data:
  node2-data:
  node3-data:
