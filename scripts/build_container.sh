#!/usr/bin/env bash
# Builds floc's container image with buildah (no daemon; no registry needed)
# and smoke-tests it from the host: health, a floorplan upload and a depth
# session streamed by the host's `floc` CLI against flocd in the container.
#
#   bash scripts/build_container.sh [--tag floc:dev] [--with-tests] [--no-smoke]
#
# Needs: buildah, mmdebstrap (apt), the Debian mirror in /etc/apt/sources.list*
# (the base images are made from it: pinned by their build date), and a built
# tree (build/client/floc, build/sim/floc-synth) for the smoke test.
# Not part of CI: on 2 cores with buildah's vfs storage a first build takes
# about half an hour (docs/service.md "Container" has the measured times).
set -euo pipefail
cd "$(dirname "$0")/.."
TAG=floc:dev
RUN_TESTS=0
SMOKE=1
while [ $# -gt 0 ]; do
  case "$1" in
    --tag) TAG=$2; shift 2 ;;
    --with-tests) RUN_TESTS=1; shift ;;
    --no-smoke) SMOKE=0; shift ;;
    *) echo "build_container: unknown argument $1" >&2; exit 2 ;;
  esac
done
for tool in buildah mmdebstrap; do
  command -v "$tool" >/dev/null || { echo "build_container: $tool missing (apt-get install buildah mmdebstrap)" >&2; exit 2; }
done
B=(buildah --storage-driver vfs)
WORK=$(mktemp -d)
CTR=""
cleanup() {
  [ -n "$CTR" ] && "${B[@]}" rm "$CTR" >/dev/null 2>&1 || true
  [ -n "${FLOCD_PID:-}" ] && kill "$FLOCD_PID" 2>/dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT
t0=$(date +%s)
stamp() { echo "build_container: $1 ($(( $(date +%s) - t0 )) s)"; }

# The apt sources of this machine (deb822 or one-line), as mmdebstrap lines.
sources() {
  if ls /etc/apt/sources.list.d/*.sources >/dev/null 2>&1; then
    awk '/^URIs:/{u=$2} /^Suites:/{$1=""; s=$0} /^Components:/{$1=""; c=$0; split(s, a, " ");
         for (i in a) print "deb " u " " a[i] c}' /etc/apt/sources.list.d/*.sources
  fi
  [ -f /etc/apt/sources.list ] && grep -E '^deb ' /etc/apt/sources.list || true
}

# Base images from the Debian mirror, tagged with the day they were made.
make_base() {  # name, extra mmdebstrap args...
  local name=$1; shift
  if "${B[@]}" inspect --type image "localhost/floc-base:$name" >/dev/null 2>&1; then return; fi
  local tar="$WORK/$name.tar"
  mapfile -t lines < <(sources)
  # merged /usr set up by mmdebstrap's hook rather than the usrmerge
  # package, which would stay installed and keep full perl (~50 MB) with it.
  mmdebstrap --variant=minbase --hook-dir=/usr/share/mmdebstrap/hooks/merged-usr "$@" bookworm \
    "$tar" "${lines[@]}"
  local c
  c=$("${B[@]}" from scratch)
  "${B[@]}" add "$c" "$tar" /
  "${B[@]}" config --cmd /bin/bash --env PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin "$c"
  "${B[@]}" commit -q "$c" "localhost/floc-base:$name-$(date +%Y%m%d)"
  "${B[@]}" tag "localhost/floc-base:$name-$(date +%Y%m%d)" "localhost/floc-base:$name"
  "${B[@]}" rm "$c" >/dev/null
  rm -f "$tar"
}
# The builder gets CA certificates (tools that fetch over TLS); the runtime
# none (flocd serves, and a PostgreSQL CA for sslmode=verify-full is
# mounted): ca-certificates' openssl pulls full perl (~50 MB).
make_base debian12 --include=ca-certificates
make_base debian12-slim \
  --dpkgopt='path-exclude=/usr/share/man/*' --dpkgopt='path-exclude=/usr/share/doc/*' \
  --dpkgopt='path-include=/usr/share/doc/*/copyright' --dpkgopt='path-exclude=/usr/share/locale/*' \
  --dpkgopt='path-exclude=/usr/share/info/*'
stamp "base images ready"

"${B[@]}" bud --isolation chroot --layers --pull=never --format docker \
  --build-arg FLOC_RUN_TESTS="$RUN_TESTS" -t "$TAG" -f Dockerfile .
stamp "image $TAG built"
"${B[@]}" images --format '{{.Name}}:{{.Tag}} {{.Size}}' | grep -E "floc(-base)?" || true

[ "$SMOKE" = 1 ] || exit 0
FLOC=build/client/floc
SYNTH=build/sim/floc-synth
[ -x "$FLOC" ] && [ -x "$SYNTH" ] || { echo "build_container: build the tree first for the smoke test" >&2; exit 2; }
# chroot isolation shares the host's network: flocd in the container listens
# on a loopback port the host reaches. As the image's user (10001).
PORT=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
CTR=$("${B[@]}" from --pull=never "$TAG")
"${B[@]}" run --isolation chroot --user 10001:10001 "$CTR" -- /usr/local/bin/flocd \
  --config /etc/floc/flocd.textproto --listen "127.0.0.1:$PORT" --metrics off \
  --data_dir /tmp/floc-data --model_dir /usr/share/floc/models/floc-mono-3d-u24k > "$WORK/flocd.log" 2>&1 &
FLOCD_PID=$!
for _ in $(seq 1 100); do
  "$FLOC" --server "127.0.0.1:$PORT" --timeout 1 health >/dev/null 2>&1 && break
  sleep 0.2
done
"$FLOC" --server "127.0.0.1:$PORT" health
"$SYNTH" --out "$WORK/data" --buildings 1 --frames 40 --width 160 --height 120 --hfov 90 --seed 7 \
  --style apartment --min-size 14 --max-size 18 >/dev/null
SCENE=$(ls "$WORK/data/f3loc" | grep -v '\.' | head -1)
"$FLOC" --server "127.0.0.1:$PORT" floorplan upload --id smoke --ros-yaml "$WORK/data/f3loc/$SCENE/map_ros.yaml"
"$FLOC" --server "127.0.0.1:$PORT" localize --floorplan smoke --dataset "$WORK/data/f3loc" --quiet
stamp "smoke test passed: health, upload and a depth session against $TAG"
grep -q "event=model_loaded" "$WORK/flocd.log" && echo "build_container: the shipped RGB model loaded in the container"
