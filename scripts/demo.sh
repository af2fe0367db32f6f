#!/usr/bin/env bash
# The demo: installs the packages and builds if needed, serves the shipped demo model
# (models/demo) on a free local port, synthesises a music clip (the project's own synthesiser,
# fixed seed, a clip the model never saw), streams it through bailando-client, writes the joints,
# the dance as animation files (BVH and glTF, for Blender, game engines, three.js) and a
# watchable preview (MP4 with the music via ffmpeg, or an animated GIF without ffmpeg), and stops
# the server.
#
# Usage: scripts/demo.sh [--web | --live] [OUT_DIR]          (default: out/demo)
#   --web: serve the web page too (HTTP on 127.0.0.1:$DEMO_WEB_PORT), print its URL and keep the
#          server running until Ctrl-C, instead of the client run and the preview.
#   --live: stream the clip as a live source instead (bailando-client --live: its raw samples at
#          real-time pace, the dance coming back while the music plays, low-latency mode unless
#          DEMO_LIVE_FLAGS says otherwise), then print the dance's latency (p50/p95/p99 of frame
#          arrival minus the sending of the frame's music sample) with the usual outputs.
# Environment: BUILD_DIR (default build), MODEL (default models/demo; absolute, or relative
#              to the current directory or else to the repository), DEMO_SEED (music, default 2022),
#              DEMO_SECONDS (clip length, default 20), DEMO_WEB_PORT (default 8080),
#              DEMO_LIVE_FLAGS (--live: extra client flags, default --low-latency).
set -euo pipefail
CALLER_DIR=$(pwd)
cd "$(dirname "$0")/.."
ROOT=$(pwd)
WEB=0
LIVE=0
if [ "${1:-}" = "--web" ]; then
  WEB=1
  shift
elif [ "${1:-}" = "--live" ]; then
  LIVE=1
  shift
fi
OUT=${1:-out/demo}
DEMO_WEB_PORT=${DEMO_WEB_PORT:-8080}
BUILD_DIR=${BUILD_DIR:-build}
MODEL=${MODEL:-models/demo}
case "$MODEL" in
  /*) ;;                                                     # absolute: as given
  *) if [ -d "$CALLER_DIR/$MODEL" ]; then MODEL="$CALLER_DIR/$MODEL"; else MODEL="$ROOT/$MODEL"; fi ;;
esac
DEMO_SEED=${DEMO_SEED:-2022}
DEMO_SECONDS=${DEMO_SECONDS:-20}
BIN=$BUILD_DIR/bin
START=$(date +%s)

say() { echo "demo: $*" >&2; }

if [ ! -f "$MODEL/config.json" ] || [ ! -f "$MODEL/weights.safetensors" ]; then
  say "no model in $MODEL (scripts/build-demo-model.sh rebuilds it)"
  exit 1
fi
for tool in bailando bailando-server bailando-client; do
  if [ ! -x "$BIN/$tool" ]; then
    say "building ($BIN/$tool is missing; this takes a while on a fresh machine)"
    scripts/install-deps.sh  # quiet and quick when everything is installed
    BUILD_DIR=$BUILD_DIR scripts/build.sh
    break
  fi
done

mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)

# 1. The music: one held-out-style clip of the synthetic corpus generator (no dance needed).
say "synthesising a ${DEMO_SECONDS}s music clip (seed $DEMO_SEED)"
"$BIN/bailando" synth-corpus --clips 0 --heldout 1 --seed "$DEMO_SEED" --min-seconds "$DEMO_SECONDS" \
  --max-seconds "$DEMO_SECONDS" --no-features --force --out "$OUT/music" > "$OUT/synth.log" 2>&1 ||
  { cat "$OUT/synth.log" >&2; exit 1; }
MUSIC=$(ls "$OUT"/music/heldout_0000/music.* | head -n 1)
cp "$MUSIC" "$OUT/music${MUSIC##*/music}"
MUSIC="$OUT/music${MUSIC##*/music}"

# 2. The server on a port the kernel picks (--listen 127.0.0.1:0), no metrics endpoint.
SERVER_LOG="$OUT/server.log"
SERVER_FLAGS=()
if [ "$WEB" = 1 ]; then SERVER_FLAGS=(--http_listen "127.0.0.1:$DEMO_WEB_PORT"); fi
# Live: every code's frames as soon as they exist (the default gathers 16 codes, 2.1 s of dance,
# per chunk after the first, which a live listener would wait for).
"$BIN/bailando-server" --listen 127.0.0.1:0 --metrics_listen= "${SERVER_FLAGS[@]}" \
  --model_dir "$MODEL" > "$SERVER_LOG" 2>&1 &
SERVER_PID=$!
stop_server() {
  if kill -0 "$SERVER_PID" 2>/dev/null; then
    kill -TERM "$SERVER_PID" 2>/dev/null || true
    wait "$SERVER_PID" 2>/dev/null || true
  fi
}
trap stop_server EXIT

PORT=""
for _ in $(seq 1 300); do
  PORT=$(sed -n 's/.*listening on port \([0-9]*\).*/\1/p' "$SERVER_LOG" | head -n 1)
  [ -n "$PORT" ] && break
  kill -0 "$SERVER_PID" 2>/dev/null || { say "the server exited:"; cat "$SERVER_LOG" >&2; exit 1; }
  sleep 0.1
done
[ -n "$PORT" ] || { say "the server did not report its port:"; cat "$SERVER_LOG" >&2; exit 1; }
SERVER="127.0.0.1:$PORT"
for i in $(seq 1 600); do
  if "$BIN/bailando-client" --server "$SERVER" --health >/dev/null 2>&1; then break; fi
  kill -0 "$SERVER_PID" 2>/dev/null || { say "the server exited:"; cat "$SERVER_LOG" >&2; exit 1; }
  [ "$i" -eq 600 ] && { say "the server did not become healthy in 60 s:"; cat "$SERVER_LOG" >&2; exit 1; }
  sleep 0.1
done
say "server up on $SERVER (model $MODEL)"

if [ "$WEB" = 1 ]; then
  grep -q "web page from" "$SERVER_LOG" ||
    { say "the server serves no web page:"; grep "HTTP gateway" "$SERVER_LOG" >&2; exit 1; }
  echo "web page: http://127.0.0.1:$DEMO_WEB_PORT/  (choose or drop a music file, e.g. $MUSIC)"
  echo "stop with Ctrl-C"
  wait "$SERVER_PID"
  exit 0
fi

# 3. Stream the music, receive the dance.
LATENCY=""
if [ "$LIVE" = 1 ]; then
  # As a live source: the decoded samples at real-time pace; the dance streams back meanwhile.
  say "streaming the clip live (real time, ${DEMO_SECONDS}s)"
  read -r -a LIVE_FLAGS <<<"${DEMO_LIVE_FLAGS---low-latency}"
  "$BIN/bailando-client" --server "$SERVER" --live "$MUSIC" "${LIVE_FLAGS[@]}" \
    --out "$OUT/joints.npy" --out "$OUT/dance.bvh" --out "$OUT/dance.glb" \
    --codes-out "$OUT/codes.npy" | tee "$OUT/client.log"
  LATENCY=$(grep '^live latency' "$OUT/client.log" || true)
  [ -n "$LATENCY" ] || { say "the client printed no latency"; exit 1; }
else
  "$BIN/bailando-client" --server "$SERVER" --audio "$MUSIC" --out "$OUT/joints.npy" \
    --out "$OUT/dance.bvh" --out "$OUT/dance.glb" --codes-out "$OUT/codes.npy"
fi

# 4. The preview (render-preview falls back to preview.gif when ffmpeg is missing).
rm -f "$OUT/preview.mp4" "$OUT/preview.gif"
"$BIN/bailando" render-preview --joints "$OUT/joints.npy" --audio "$MUSIC" --out "$OUT/preview.mp4"
PREVIEW="$OUT/preview.mp4"
[ -s "$PREVIEW" ] || PREVIEW="$OUT/preview.gif"
[ -s "$PREVIEW" ] || { say "no preview was written"; exit 1; }

stop_server
trap - EXIT
say "done in $(( $(date +%s) - START )) s"
echo "music:   $MUSIC"
echo "joints:  $OUT/joints.npy  ((T, 24, 3) float32 world positions in metres, 60 fps; codes in $OUT/codes.npy)"
echo "dance:   $OUT/dance.bvh and $OUT/dance.glb  (skeleton animation; open them in Blender: docs/motion.md)"
echo "preview: $PREVIEW"
if [ -n "$LATENCY" ]; then echo "latency: ${LATENCY#live latency }"; fi
