#!/usr/bin/env bash
# Installs every Debian 12 package floc's build, tests, demo and benchmarks need.
# Idempotent: skips apt entirely when everything is already installed.
set -euo pipefail

# --build-only: just what compiling flocd, floc and floc-synth needs (the
# container's builder stage); default: everything (tests, proxies,
# PostgreSQL, Python training and tools).
BUILD_PACKAGES=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libeigen3-dev libopencv-dev libpng-dev libjpeg62-turbo-dev libspdlog-dev libfmt-dev libabsl-dev
  libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev libyaml-cpp-dev
  nlohmann-json3-dev libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev
  protobuf-compiler prometheus-cpp-dev grpc-proto libssl-dev zlib1g-dev libpq-dev
  libpoppler-cpp-dev
)
PACKAGES=("${BUILD_PACKAGES[@]}"
  openssl clang-format clang-tidy nginx-light haproxy postgresql
  python3 python3-grpcio python3-protobuf python3-numpy
  python3-torch python3-torchvision python3-onnx python3-opencv python3-tqdm python3-yaml python3-jsonschema python3-matplotlib
  libopenblas0-pthread
)
if [ "${1:-}" = "--build-only" ]; then PACKAGES=("${BUILD_PACKAGES[@]}"); fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages present"
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
