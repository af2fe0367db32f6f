#!/usr/bin/env bash
# Installs every Debian 12 package the build, tests, tools and demo need, and the npm packages of
# the root package.json (npm ci, into node_modules/) for the interop tests and the web viewer.
# Idempotent: when everything is present it prints nothing and exits 0.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  # model core: LibTorch (CPU) and a fast BLAS (the reference BLAS is ~20x slower)
  libtorch-dev libopenblas0-openmp
  # service: gRPC + protobuf (+ health/reflection protos), abseil
  libgrpc++-dev libgrpc-dev protobuf-compiler-grpc protobuf-compiler libprotobuf-dev libabsl-dev grpc-proto
  # music front end: decoding (WAV/FLAC/OGG/Opus/MP3) and the essentia-equivalent resampler
  libsndfile1-dev libsamplerate0-dev
  # configs, metrics endpoint, command lines, hashing in tests
  nlohmann-json3-dev libcpp-httplib-dev libcli11-dev libssl-dev
  # the /metrics text exposition (prometheus-cpp core)
  prometheus-cpp-dev
  # the HTTP gateway's live WebSocket (GET /v1/live): websocketpp's header-only protocol core
  libwebsocketpp-dev
  # FFTs of the music front end; GIF previews
  libfftw3-dev libgif-dev
  # dances as skeleton animation (core/motion): rotations, glTF writing
  libeigen3-dev libtinygltf-dev
  # tests, benchmarks, fuzzing (clang + libFuzzer runtime), the format check
  libgtest-dev libgmock-dev libbenchmark-dev clang libclang-rt-14-dev clang-format
  # tooling: checkpoint converter (Debian's python3-torch, numpy, yaml)
  python3-torch python3-numpy python3-yaml
  # demo preview video
  ffmpeg
  # interop tests (tests/motion/interop, docs/motion-interop.md): Blender imports the BVH, glTF
  # and FBX files (tools/blender); Node.js runs the glTF validator
  blender nodejs
  # the web viewer's browser test (tests/web): Debian's Chromium, driven by npm puppeteer-core
  chromium
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
# npm: Debian's nodejs comes without it (package npm); a nodejs package that bundles npm also
# conflicts with Debian's npm, so ask for the package only when there is no npm command.
command -v npm >/dev/null 2>&1 || missing+=(npm)

if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "install-deps: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# The npm packages pinned by package-lock.json (gltf-validator; three and puppeteer-core, which
# downloads no browser), when node_modules is missing or older than the lock file.
root=$(cd "$(dirname "$0")/.." && pwd)
if [ ! -f "$root/node_modules/.package-lock.json" ] ||
   [ "$root/package-lock.json" -nt "$root/node_modules/.package-lock.json" ]; then
  echo "install-deps: npm ci (node_modules)" >&2
  (cd "$root" && PUPPETEER_SKIP_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error >/dev/null)
fi
