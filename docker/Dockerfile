# syntax=docker/dockerfile:1
# sindyrl images, built from the repository root:
#   docker build -f docker/Dockerfile -t sindyrld .                   the daemon (default target)
#   docker build -f docker/Dockerfile --target proxy -t sindyrl-proxy .   nginx with nginx.conf
#   docker build -f docker/Dockerfile --target client -t sindyrl-client . the client (a big image)
# docker/compose.yaml builds and runs both (three nodes behind the proxy); docs/deployment.md.
#
# The build stage installs the packages with the project's own script (scripts/install-deps.sh,
# the one the README and CI run) and configures as scripts/build.sh does (RelWithDebInfo), but
# builds only what an image needs (sindyrld; the client in the `client` stage), not the tests
# and benchmarks.
# Layers, in order of how often they change: the packages (rebuilt only when install-deps.sh
# changes), then the sources that are compiled. Compiling stays a clean build of the copied sources in a fresh
# build tree; only ccache's cache persists between builds (a cache mount, never in an image),
# and it returns an object only for the same compiler, flags and preprocessed source.

# ---- build: the project's packages, then sindyrld from the sources ----------------------------
FROM debian:bookworm AS build
ARG DEBIAN_FRONTEND=noninteractive
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN ./scripts/install-deps.sh && apt-get install -y -qq --no-install-recommends ccache
# Only what is compiled, so that a change to the docs, tests or scripts reuses the compile
# layer. The build tree is /build, outside the sources.
COPY CMakeLists.txt ./
COPY common common
COPY server server
COPY client client
ENV CCACHE_DIR=/ccache
RUN --mount=type=cache,target=/ccache \
    cmake -S . -B /build -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSINDYRL_BUILD_TESTS=OFF \
      -DSINDYRL_BUILD_BENCH=OFF -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
 && cmake --build /build -j "$(nproc)" --target sindyrld
# The daemon without its debug info, and the Debian packages of its shared libraries.
COPY docker/runtime-packages.sh docker/
RUN mkdir /out \
 && strip --strip-debug -o /out/sindyrld /build/server/sindyrld \
 && docker/runtime-packages.sh /out/sindyrld > /out/runtime-packages.txt \
 && cat /out/runtime-packages.txt

# ---- client: the reference client too, to run it from a container ----------------------------
#   docker build -f docker/Dockerfile --target client -t sindyrl-client .
#   docker run --rm --network host sindyrl-client paper --seeds 1 --server http://127.0.0.1:8080
# Not a slim image (it is the build stage): for trying a deployment, not for shipping.
FROM build AS client
RUN --mount=type=cache,target=/ccache cmake --build /build -j "$(nproc)" --target sindyrl \
 && ln -s /build/client/sindyrl /usr/local/bin/sindyrl
WORKDIR /work
ENTRYPOINT ["sindyrl"]

# ---- proxy: Debian's nginx-light (the one tests/deploy runs) with docker/nginx.conf ----------
FROM debian:bookworm-slim AS proxy
ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends nginx-light \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10002 sindyrl-proxy \
 && useradd --system --uid 10002 --gid sindyrl-proxy --no-create-home \
      --home-dir /var/lib/sindyrl-proxy --shell /usr/sbin/nologin sindyrl-proxy \
 && install -d -o sindyrl-proxy -g sindyrl-proxy /var/lib/sindyrl-proxy
COPY docker/nginx.conf /etc/sindyrl/nginx.conf
# Numeric, so that Kubernetes' runAsNonRoot can verify it without reading /etc/passwd.
USER 10002:10002
EXPOSE 8080
# Pid and temp files in the prefix directory, the access log on stdout, errors on stderr.
CMD ["nginx", "-c", "/etc/sindyrl/nginx.conf", "-p", "/var/lib/sindyrl-proxy/"]

# ---- runtime: sindyrld and its shared libraries, nothing else --------------------------------
FROM debian:bookworm-slim AS sindyrld
ARG DEBIAN_FRONTEND=noninteractive
COPY --from=build /out/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update \
 && xargs -a /tmp/runtime-packages.txt apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
 && groupadd --system --gid 10001 sindyrl \
 && useradd --system --uid 10001 --gid sindyrl --no-create-home --home-dir /data \
      --shell /usr/sbin/nologin sindyrl \
 && install -d -o sindyrl -g sindyrl -m 0750 /data
COPY --from=build /out/sindyrld /usr/local/bin/sindyrld
COPY --chmod=0755 docker/entrypoint.sh /usr/local/bin/sindyrl-entrypoint
COPY --chmod=0755 docker/healthcheck.sh /usr/local/bin/sindyrl-healthcheck
# Numeric, so that Kubernetes' runAsNonRoot can verify it without reading /etc/passwd.
USER 10001:10001
# A named volume starts out owned by sindyrl (from this directory); a bind mount must be
# writable by uid 10001.
VOLUME /data
ENV SINDYRL_HOST=0.0.0.0 SINDYRL_PORT=8080 SINDYRL_DATA_DIR=/data SINDYRL_NODE_ID=
EXPOSE 8080
# bash's /dev/tcp: the image needs no curl (docker/healthcheck.sh).
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
  CMD ["/usr/local/bin/sindyrl-healthcheck"]
ENTRYPOINT ["/usr/local/bin/sindyrl-entrypoint"]
