#!/usr/bin/env bash
# The floc demo: build, start flocd on a local data dir, generate a synthetic
# building with floc-synth, upload its floorplan, stream its hand-held RGB
# sequence (with gravity and VIO relative poses, as a phone sends them)
# through the `floc` CLI into flocd's shipped learned encoder
# (models/floc-mono-3d-u24k), and print the converged trajectory error and the
# path of the trajectory PNG. Everything runs on this machine (no network).
#
#   scripts/demo.sh                 # defaults below
#   BUILD_DIR=build OUT=out/demo FRAMES=80 SEED=3 scripts/demo.sh
#   KIND=depth scripts/demo.sh      # the depth-image path instead of RGB
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
OUT="${OUT:-$ROOT/out/demo}"
FRAMES="${FRAMES:-100}"
KIND="${KIND:-rgb}"
SEED="${SEED:-7}"
STYLE="${STYLE:-apartment}"
RATE="${RATE:-0}"            # frames per second for `floc localize` (0 = as fast as possible)
JOBS="${JOBS:-2}"

cd "$ROOT"
if [ -x scripts/setup.sh ] && [ "${SKIP_SETUP:-0}" != "1" ]; then
  scripts/setup.sh
fi

echo "== build ($BUILD_DIR)"
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$BUILD_DIR" -j"$JOBS" --target flocd floc floc-synth

FLOCD="$BUILD_DIR/server/flocd"
FLOC="$BUILD_DIR/client/floc"
SYNTH="$BUILD_DIR/sim/floc-synth"

rm -rf "$OUT"
mkdir -p "$OUT"
DATA="$OUT/data"
PORT_FILE="$OUT/flocd.port"

echo "== generate a synthetic building (floc-synth, seed $SEED, $FRAMES frames)"
"$SYNTH" --out "$OUT/synth" --buildings 1 --sequences 1 --frames "$FRAMES" --style "$STYLE" \
  --seed "$SEED" --trajectory t --format f3loc --width 320 --height 240 --hfov 90 \
  --min-size 20 --max-size 30 --threads 2 --quiet
DATASET="$OUT/synth/f3loc"
SCENE="$(ls "$DATASET" | grep -v split.yaml | head -n1)"

echo "== start flocd (data dir $DATA)"
"$FLOCD" --config deploy/config/flocd.textproto --listen 127.0.0.1:0 --data_dir "$DATA" \
  --metrics 127.0.0.1:0 --port_file "$PORT_FILE" --shutdown_grace_s 1 >"$OUT/flocd.log" 2>&1 &
FLOCD_PID=$!
cleanup() {
  if kill -0 "$FLOCD_PID" 2>/dev/null; then
    kill -TERM "$FLOCD_PID"
    wait "$FLOCD_PID" || true
  fi
}
trap cleanup EXIT
for _ in $(seq 1 100); do
  [ -s "$PORT_FILE" ] && break
  kill -0 "$FLOCD_PID" 2>/dev/null || { cat "$OUT/flocd.log"; echo "flocd failed to start" >&2; exit 1; }
  sleep 0.1
done
SERVER="127.0.0.1:$(cat "$PORT_FILE")"
"$FLOC" --server "$SERVER" health

echo "== upload the floorplan"
"$FLOC" --server "$SERVER" floorplan upload --id demo --name "synthetic $STYLE (seed $SEED)" \
  --ros-yaml "$DATASET/$SCENE/map_ros.yaml"

echo "== localize the $KIND sequence"
"$FLOC" --server "$SERVER" localize --floorplan demo --dataset "$DATASET" --scene "$SCENE" \
  --kind "$KIND" --rate "$RATE" --png "$OUT/trajectory.png" --posterior "$OUT/posterior.png" \
  | tee "$OUT/localize.txt" | awk 'NR <= 3 || /converged|did not converge|PNG|posterior/ || NR % 10 == 0'

echo "== stop flocd (SIGTERM: a 1 s drain with health NOT_SERVING, then exit)"
cleanup
trap - EXIT
echo "server log: $OUT/flocd.log"
grep -q "converged at frame" "$OUT/localize.txt"
