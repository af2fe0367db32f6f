#!/usr/bin/env bash
# The .glb that `bailando export` writes, checked by the Khronos glTF validator (npm
# gltf-validator, tests/motion/interop/validate_gltf.mjs): a dance of the demo model on its rest
# skeleton (the main case), the same dance on the clip's own median bones, and the wild poses of
# the random-weight fixture (tests/data/bailando-tiny/greedy_joints.npy). Any validator error
# fails; warnings, infos and hints are printed. A negative control (a copy whose figure node
# names a skin that does not exist) must be rejected, so a validator that passes everything fails
# the test.
# Missing node or node_modules is a failure, never a skip.
#   tests/motion/interop/gltf_validator_test.sh PATH/TO/bailando      (from the repository root)
set -euo pipefail

fail() { echo "gltf_validator_test: FAIL: $*" >&2; exit 1; }

[ $# -eq 1 ] || fail "usage: $0 PATH/TO/bailando (run from the repository root)"
bailando=$1
[ -x "$bailando" ] || fail "$bailando is not an executable: build it (cmake --build build --target bailando)"
[ -f package.json ] && [ -f tests/motion/interop/validate_gltf.mjs ] ||
  fail "run from the repository root (no package.json / tests/motion/interop here)"
command -v node >/dev/null ||
  fail "node not found: install Debian's nodejs (scripts/install-deps.sh installs it)"
[ -f node_modules/gltf-validator/package.json ] ||
  fail "node_modules/gltf-validator missing: run 'npm ci' at the repository root (scripts/install-deps.sh does it)"

build_dir=$(cd "$(dirname "$bailando")/.." && pwd)
mkdir -p "$build_dir/test-tmp"
tmp=$(mktemp -d "$build_dir/test-tmp/gltf_validator_test.XXXXXX")
if [ "${BAILANDO_KEEP_TEST_FILES:-0}" = 1 ]; then
  echo "gltf_validator_test: keeping $tmp"
else
  trap 'rm -rf "$tmp"' EXIT
fi

# The main case: music -> features -> a dance of the demo model.
"$bailando" features tests/data/audio/synth120.flac --out "$tmp/music.npy" >"$tmp/features.log" 2>&1 ||
  fail "bailando features failed"
"$bailando" generate --model models/demo --features "$tmp/music.npy" --out "$tmp/demo_joints.npy" \
  >"$tmp/generate.log" 2>&1 || fail "bailando generate failed"

failures=0
check() {  # check NAME JOINTS [export options...]
  local name=$1 joints=$2
  shift 2
  "$bailando" export --joints "$joints" --out "$tmp/$name.glb" "$@" >/dev/null 2>"$tmp/$name.log" ||
    { cat "$tmp/$name.log" >&2; fail "bailando export ($name) failed"; }
  if node tests/motion/interop/validate_gltf.mjs "$tmp/$name.glb"; then
    echo "gltf_validator_test: $name: no errors"
  else
    echo "gltf_validator_test: $name: the validator reports errors (above)" >&2
    failures=$((failures + 1))
  fi
}
check demo_model_skeleton "$tmp/demo_joints.npy" --model models/demo
check clip_skeleton "$tmp/demo_joints.npy"
check random_weights_fixture tests/data/bailando-tiny/greedy_joints.npy

# Negative control: "skin":0 -> "skin":9, same length, so the GLB chunk sizes stay valid; an
# unresolved reference is an error (an unknown enum value would only be a warning).
node -e '
  const fs = require("fs");
  const [src, dst] = process.argv.slice(1);
  const b = fs.readFileSync(src);
  const i = b.indexOf("\"skin\":0");
  if (i < 0) { console.error("no \"skin\":0 in " + src); process.exit(1); }
  b.write("\"skin\":9", i);
  fs.writeFileSync(dst, b);
' "$tmp/demo_model_skeleton.glb" "$tmp/broken.glb" || fail "could not make the negative control"
set +e
node tests/motion/interop/validate_gltf.mjs "$tmp/broken.glb" >"$tmp/broken.log" 2>&1
rc=$?
set -e
if [ $rc -ne 1 ]; then
  cat "$tmp/broken.log" >&2
  fail "the validator did not reject a GLB with an unresolved skin (exit $rc, expected 1)"
fi
echo "gltf_validator_test: negative control rejected:"; sed "s/^/  /" "$tmp/broken.log"

[ $failures -eq 0 ] || fail "$failures of 3 GLB files have validator errors"
echo "gltf_validator_test: PASS"
