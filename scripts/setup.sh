#!/usr/bin/env bash
# One command on a fresh Debian 12 machine: install the dependencies (apt), build everything, run
# the main job. Run as root or as a user with sudo.
set -euo pipefail
cd "$(dirname "$0")/.."

PKGS=(build-essential cmake ninja-build pkg-config iproute2 zlib1g-dev
      liblcm-dev liblcm-bin libeigen3-dev
      libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev libopencv-videoio-dev
      libgeographiclib-dev libgtest-dev libbenchmark-dev gpsd libgps-dev
      libopencv-highgui-dev xvfb xauth x11-utils systemd python3
      liblo-dev libassimp-dev libtinygltf-dev python3-numpy
      libsodium-dev libmosquitto-dev mosquitto mosquitto-clients openssl nftables procps util-linux)
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; fi
if ! dpkg -s "${PKGS[@]}" >/dev/null 2>&1; then
  echo "== installing ${#PKGS[@]} packages (apt)"
  $SUDO apt-get update -q
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${PKGS[@]}"
fi

echo "== building (build/)"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$(nproc)"

scripts/main.sh
