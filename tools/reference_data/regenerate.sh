#!/bin/sh
# Regenerates tests/data from checkouts of the original code (see tests/data/README.md).
#
#   BAILANDO_SRC=... LIBROSA_SRC=... [RESAMPY_SRC=...] tools/reference_data/regenerate.sh [OUT]
#
# OUT defaults to tests/data. Inputs that are not regenerated: OUT/audio/*.{wav,flac} (cut once,
# see the README), OUT/bailando-tiny/config.yaml and the sampler inputs in OUT/bailando-tiny
# (music.npy, first_codes.npy, window_up.npy, window_down.npy, encode_input.npy). Everything else
# is rewritten. Run it from the repository root with Debian's /usr/bin/python3.
set -eu
: "${BAILANDO_SRC:?checkout of lisiyao21/Bailando (commit cc90b98bff81c9709570db413c9610c2562e27ca)}"
: "${LIBROSA_SRC:?checkout of librosa/librosa tag 0.8.1}"
OUT=${1:-tests/data}
PY=/usr/bin/python3
HERE=$(dirname "$0")

$PY "$HERE/make_bailando_tiny.py" --bailando-src "$BAILANDO_SRC" \
  --config "$OUT/bailando-tiny/config.yaml" --inputs "$OUT/bailando-tiny" --out "$OUT/bailando-tiny"

set -- --librosa-src "$LIBROSA_SRC" --bailando-src "$BAILANDO_SRC" --out "$OUT"
if [ -n "${RESAMPY_SRC:-}" ]; then set -- "$@" --resampy-src "$RESAMPY_SRC"; fi
# synth120 keeps the HPSS / mel / CQT intermediates at both rates, the other two at 7.5 fps only
# (as the original fixtures did); audio.npy is stored at 7.5 fps, a SHA-256 at 60 fps.
$PY "$HERE/make_feature_reference.py" "$@" --audio "$OUT/audio/synth120.flac" --intermediates 7.5,60
$PY "$HERE/make_feature_reference.py" "$@" --audio "$OUT/audio/media_threat_80s_8s.flac" --intermediates 7.5
$PY "$HERE/make_feature_reference.py" "$@" --audio "$OUT/audio/clicks_sparse_3840.wav" --intermediates 7.5
du -sb "$OUT"
