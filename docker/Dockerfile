# The bailando-server image: a build stage compiles the project, a slim runtime stage carries
# only the runtime libraries, the three binaries and a model. See docs/deployment.md.
#
# Build from the repository root (the build context):
#   podman build --format docker -f docker/Dockerfile -t bailando .     (docker build: same flags
#   minus --format; podman needs `--format docker` to keep HEALTHCHECK, which OCI images lack)
# Build args:
#   BASE_IMAGE  Debian 12 base of both stages (default debian:bookworm-slim; offline machines use
#               the debootstrap import of docker/build-base.sh)
#   MODEL_DIR   model directory inside the build context baked in as the default model
#               (default models/demo); other models are mounted at run time instead
# Targets: build (toolchain + build tree), runtime-base (runtime without a model: for mounted
# models only), runtime (the default: runtime-base + MODEL_DIR).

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
# The project's own build script; tests, benchmarks and fuzzers are not part of the image. Nor is
# the web viewer yet (web/ needs node_modules/three, which this stage does not install).
RUN BUILD_DIR=/src/build scripts/build.sh \
      -DBAILANDO_BUILD_TESTS=OFF -DBAILANDO_BUILD_BENCHMARKS=OFF -DBAILANDO_BUILD_FUZZERS=OFF \
      -DBAILANDO_BUILD_WEB=OFF
# The install rules put the binaries (stripped) and the docs under one prefix; the image takes
# that tree as it is. (The install step reads these files, so they come after the compile.)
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
COPY docker/check-runtime.sh /opt/bailando/check-runtime.sh
# Fail the build when a library is missing or LibTorch's BLAS is not OpenMP OpenBLAS.
RUN /opt/bailando/check-runtime.sh

# Every server flag has a BAILANDO_<FLAG> twin; these are the image's defaults. The drain timeout
# (8 s) fits inside the default stop timeout of docker/podman stop (10 s): SIGTERM -> health
# NOT_SERVING -> in-flight streams finish -> exit 0 before SIGKILL. Raise both together
# (compose: stop_grace_period, Kubernetes: terminationGracePeriodSeconds).
ENV BAILANDO_LISTEN=0.0.0.0:50051 \
    BAILANDO_METRICS_LISTEN=0.0.0.0:9090 \
    BAILANDO_MODEL_DIR=/opt/bailando/models/demo \
    BAILANDO_DRAIN_TIMEOUT=8s
EXPOSE 50051/tcp 9090/tcp
USER 10001:10001
WORKDIR /opt/bailando
STOPSIGNAL SIGTERM
# The gRPC health service through the client's probe (exit 0 iff SERVING: NOT_SERVING while the
# model loads and while draining). The port follows BAILANDO_LISTEN; Docker wants exit 1 for
# unhealthy, the client uses other codes for other failures.
HEALTHCHECK --interval=10s --timeout=5s --start-period=60s --retries=3 \
  CMD bailando-client --server "127.0.0.1:${BAILANDO_LISTEN##*:}" --health || exit 1
# PID 1 is the server itself: it blocks SIGTERM/SIGINT and takes them with sigtimedwait, which
# works for a namespace's init process, and it starts no children to reap.
ENTRYPOINT ["/usr/local/bin/bailando-server"]

# ---------------------------------------------------------------------------------------------
FROM runtime-base AS runtime
ARG MODEL_DIR=models/demo
COPY ${MODEL_DIR}/ /opt/bailando/models/demo/
LABEL org.opencontainers.image.title="bailando-server" \
      org.opencontainers.image.description="Bailando (CVPR 2022) music-to-dance generation over gRPC, LibTorch CPU"
