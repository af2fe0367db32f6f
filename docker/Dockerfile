# The bailando-server image: a build stage compiles the project and the web page, a slim runtime
# stage carries only the runtime libraries, the three binaries, the page and a model repository.
# See docs/deployment.md (ports, environment, probes, rolling out a model).
#
# Build from the repository root (the build context):
#   podman build --format docker -f docker/Dockerfile -t bailando .     (docker build: same flags
#   minus --format; podman needs `--format docker` to keep HEALTHCHECK, which OCI images lack)
# Build args:
#   BASE_IMAGE  Debian 12 base of both stages (default debian:bookworm-slim; offline machines use
#               the debootstrap import of docker/build-base.sh)
#   MODEL_DIR   model directory inside the build context baked in as version 1 of the model
#               "demo" of the repository /opt/bailando/models (default models/demo); other models
#               and versions are mounted at run time instead
# Targets: build (toolchain + build tree), runtime-base (runtime without a model: for a mounted
# repository only), runtime (the default: runtime-base + MODEL_DIR as demo/1).

ARG BASE_IMAGE=debian:bookworm-slim

# ---------------------------------------------------------------------------------------------
FROM ${BASE_IMAGE} AS build
ENV DEBIAN_FRONTEND=noninteractive
COPY docker/packages/build.txt /tmp/packages.txt
RUN apt-get update \
 && sed 's/#.*//' /tmp/packages.txt | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /tmp/packages.txt

WORKDIR /src
# Only what the binaries are built from, so that editing tests, docs, models or docker/ does not
# invalidate the (slow: LibTorch) compile layer.
COPY CMakeLists.txt ./
COPY cmake/ cmake/
COPY scripts/ scripts/
COPY core/ core/
COPY proto/ proto/
COPY service/ service/
COPY client/ client/
COPY tools/ tools/
# The project's own build script; tests, benchmarks and fuzzers are not part of the image. The
# web page comes in the next layers, so that editing it does not recompile.
RUN BUILD_DIR=/src/build scripts/build.sh \
      -DBAILANDO_BUILD_TESTS=OFF -DBAILANDO_BUILD_BENCHMARKS=OFF -DBAILANDO_BUILD_FUZZERS=OFF \
      -DBAILANDO_BUILD_WEB=OFF
# The web page (target bailando-web) with the three.js its import map loads: `npm ci` installs
# exactly the versions of package-lock.json (no install scripts run; puppeteer-core, a test
# dependency, downloads no browser), then the page and three.js are copied into the build tree.
# The option changes no compile flag, so the binaries are not rebuilt.
COPY package.json package-lock.json ./
RUN npm ci --ignore-scripts --no-audit --no-fund
COPY web/ web/
RUN cmake -S . -B build -DBAILANDO_BUILD_WEB=ON >/dev/null \
 && cmake --build build --target bailando-web
# The install rules put the binaries (stripped), the web page (share/bailando/web, the server's
# default web root beside bin/) and the docs under one prefix; the image takes that tree as it
# is. (The install step reads these files, so they come after the compile.)
COPY README.md LICENSE ./
COPY docs/ docs/
COPY configs/ configs/
COPY models/demo/ models/demo/
RUN cmake --install build --prefix /install --component runtime --strip \
 && cmake --install build --prefix /install --component docs

# ---------------------------------------------------------------------------------------------
FROM ${BASE_IMAGE} AS runtime-base
ENV DEBIAN_FRONTEND=noninteractive
COPY docker/packages/runtime.txt /tmp/packages.txt
RUN apt-get update \
 && sed 's/#.*//' /tmp/packages.txt | xargs apt-get install -y --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/log/apt/* /var/log/dpkg.log /tmp/packages.txt

# A fixed uid/gid, so that mounted model directories and Kubernetes securityContext can name it.
RUN groupadd --system --gid 10001 bailando \
 && useradd --system --uid 10001 --gid 10001 --home-dir /nonexistent --no-create-home \
      --shell /usr/sbin/nologin bailando

COPY --from=build /install/ /usr/local/
COPY docker/check-runtime.sh docker/healthcheck.sh /opt/bailando/
# Fail the build when a library or the web page is missing or LibTorch's BLAS is not OpenMP
# OpenBLAS. The model repository's mount point exists (empty here; runtime fills demo/1).
RUN /opt/bailando/check-runtime.sh && mkdir -p /opt/bailando/models

# Every server flag has a BAILANDO_<FLAG> twin; these are the image's defaults. The drain timeout
# (8 s) fits inside the default stop timeout of docker/podman stop (10 s): SIGTERM -> readiness
# and health NOT_SERVING -> in-flight streams finish -> exit 0 before SIGKILL. Raise both
# together (compose: stop_grace_period, Kubernetes: terminationGracePeriodSeconds).
# The model repository: /opt/bailando/models/<name>/<version>/, re-read every 10 s
# (BAILANDO_MODEL_POLL_INTERVAL) and on SIGHUP; mount yours there (read-only). One model
# directory instead: BAILANDO_MODEL_DIR=DIR with BAILANDO_MODEL_REPOSITORY="".
# The HTTP/JSON gateway and the web page are off; BAILANDO_HTTP_LISTEN=0.0.0.0:8080 turns them on
# (with TLS when BAILANDO_TLS_CERT_FILE is set, like gRPC).
ENV BAILANDO_LISTEN=0.0.0.0:50051 \
    BAILANDO_METRICS_LISTEN=0.0.0.0:9090 \
    BAILANDO_MODEL_REPOSITORY=/opt/bailando/models \
    BAILANDO_DRAIN_TIMEOUT=8s
# 50051 gRPC, 9090 /metrics and the probes (plain HTTP), 8080 the gateway when turned on.
EXPOSE 50051/tcp 9090/tcp 8080/tcp
USER 10001:10001
WORKDIR /opt/bailando
STOPSIGNAL SIGTERM
# Readiness (GET /readyz on the metrics port: a model loaded, not draining), which is plain HTTP
# with or without TLS on gRPC (docker/healthcheck.sh; it follows BAILANDO_METRICS_LISTEN). Exit 1
# = unhealthy, as Docker expects.
HEALTHCHECK --interval=10s --timeout=5s --start-period=60s --retries=3 \
  CMD ["/opt/bailando/healthcheck.sh", "readyz"]
# PID 1 is the server itself: it blocks SIGTERM/SIGINT and takes them with sigtimedwait, which
# works for a namespace's init process, and it starts no children to reap.
ENTRYPOINT ["/usr/local/bin/bailando-server"]

# ---------------------------------------------------------------------------------------------
FROM runtime-base AS runtime
ARG MODEL_DIR=models/demo
COPY ${MODEL_DIR}/ /opt/bailando/models/demo/1/
LABEL org.opencontainers.image.title="bailando-server" \
      org.opencontainers.image.description="Bailando (CVPR 2022) music-to-dance generation over gRPC, LibTorch CPU"
