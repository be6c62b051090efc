#!/usr/bin/env bash
# Installs flexvo's Debian 12 build dependencies when missing (as root; otherwise prints the
# apt-get line to run), then configures and builds into build/ (or $FLEXVO_BUILD_DIR).
# chromium is only for the viewer's browser test (tests/cli_view.cpp): about 560 MB installed
# with the libraries it pulls in, the largest package here.
# Usage: tools/setup.sh [extra cmake -D options...]; FLEXVO_EXTRA_PACKAGES adds Debian packages
# to install (tools/test.sh: clang for the sanitizer and fuzzer build).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
packages=(cmake ninja-build g++ pkg-config libvulkan-dev mesa-vulkan-drivers
  vulkan-validationlayers glslang-tools spirv-tools libeigen3-dev libopencv-dev libpng-dev
  libjpeg62-turbo-dev libopencv-videoio-dev gstreamer1.0-plugins-base librosbag-storage-dev
  libsensor-msgs-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libgtest-dev libgmock-dev
  libbenchmark-dev
  python3-matplotlib python3-numpy python3-dev pybind11-dev python3-pytest
  libcpp-httplib-dev libjs-three chromium ${FLEXVO_EXTRA_PACKAGES:-})
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  if [ "$(id -u)" = 0 ]; then
    echo "flexvo setup: installing ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  else
    echo "flexvo setup: missing Debian packages; run as root:" >&2
    echo "  apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
fi
build="${FLEXVO_BUILD_DIR:-$here/build}"
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$build" -j"$(nproc)"
