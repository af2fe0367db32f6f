#!/usr/bin/env bash
# The test command: installs missing packages, checks the format of the C++ sources (fast, before
# the build), builds, runs every ctest suite. Set LABEL=quick to run only the fast subset.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/check-format.sh
scripts/build.sh
BUILD_DIR=${BUILD_DIR:-build}
args=(--test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)")
if [ -n "${LABEL:-}" ]; then args+=(-L "$LABEL"); fi
ctest "${args[@]}"
