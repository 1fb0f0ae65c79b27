# syntax=docker/dockerfile:1
# sindyrl images, built from the repository root:
#   docker build -f docker/Dockerfile -t sindyrld .                   the daemon (default target)
#   docker build -f docker/Dockerfile --target proxy -t sindyrl-proxy .   nginx with nginx.conf
# docker/compose.yaml builds and runs both (three nodes behind the proxy); docs/deployment.md.
#
# The build stage runs the project's own scripts, the ones the README and CI run
# (scripts/install-deps.sh, scripts/build.sh), so what CI exercises is what builds the image.

# ---- build: the project's dependency script and build, as on any bookworm machine ----------
FROM debian:bookworm AS build
WORKDIR /src
COPY . .
RUN ./scripts/install-deps.sh && ./scripts/build.sh
# The daemon without its debug info, and the Debian packages of its shared libraries.
RUN mkdir /out \
 && strip --strip-debug -o /out/sindyrld build/server/sindyrld \
 && docker/runtime-packages.sh /out/sindyrld > /out/runtime-packages.txt \
 && cat /out/runtime-packages.txt

# ---- proxy: Debian's nginx-light (the one tests/deploy runs) with docker/nginx.conf ----------
FROM debian:bookworm-slim AS proxy
RUN apt-get update \
 && apt-get install -y --no-install-recommends nginx-light \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10002 --user-group --no-create-home --home-dir /var/lib/sindyrl-proxy \
      sindyrl-proxy \
 && install -d -o sindyrl-proxy -g sindyrl-proxy /var/lib/sindyrl-proxy
COPY docker/nginx.conf /etc/sindyrl/nginx.conf
USER sindyrl-proxy
EXPOSE 8080
# Pid and temp files in the prefix directory, the access log on stdout, errors on stderr.
CMD ["nginx", "-c", "/etc/sindyrl/nginx.conf", "-p", "/var/lib/sindyrl-proxy/"]

# ---- runtime: sindyrld and its shared libraries, nothing else --------------------------------
FROM debian:bookworm-slim AS sindyrld
COPY --from=build /out/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update \
 && xargs -a /tmp/runtime-packages.txt apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
 && useradd --system --uid 10001 --user-group --no-create-home --home-dir /data sindyrl \
 && install -d -o sindyrl -g sindyrl -m 0750 /data
COPY --from=build /out/sindyrld /usr/local/bin/sindyrld
COPY --chmod=0755 docker/entrypoint.sh /usr/local/bin/sindyrl-entrypoint
COPY --chmod=0755 docker/healthcheck.sh /usr/local/bin/sindyrl-healthcheck
USER sindyrl
# A named volume starts out owned by sindyrl (from this directory); a bind mount must be
# writable by uid 10001.
VOLUME /data
ENV SINDYRL_HOST=0.0.0.0 SINDYRL_PORT=8080 SINDYRL_DATA_DIR=/data SINDYRL_NODE_ID=
EXPOSE 8080
# bash's /dev/tcp: the image needs no curl (docker/healthcheck.sh).
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
  CMD ["/usr/local/bin/sindyrl-healthcheck"]
ENTRYPOINT ["/usr/local/bin/sindyrl-entrypoint"]
