#!/usr/bin/env bash
# Installs every Debian 12 package the build, tests, tools and demo need.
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
  # FFTs of the music front end; GIF previews
  libfftw3-dev libgif-dev
  # tests, benchmarks, fuzzing (clang + libFuzzer runtime), the format check
  libgtest-dev libgmock-dev libbenchmark-dev clang libclang-rt-14-dev clang-format
  # tooling: checkpoint converter (Debian's python3-torch, numpy, yaml)
  python3-torch python3-numpy python3-yaml
  # demo preview video
  ffmpeg
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install-deps: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
