#!/usr/bin/env bash
# Installs what is missing (Debian 12 packages), configures and builds mxr.
#   scripts/setup.sh [BUILD_DIR] [extra cmake args...]
# Idempotent: with everything installed and built it only checks, in seconds.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  cmake g++ make pkg-config
  libopencv-dev libopencv-contrib-dev libtbb-dev libeigen3-dev nlohmann-json3-dev
  doctest-dev libcli11-dev libbenchmark-dev
  libspdlog-dev
  libglfw3-dev libglm-dev libgl-dev libopengl-dev libegl-dev libgl1-mesa-dri libegl-mesa0 libtinyobjloader-dev
  libapriltag-dev
  xvfb xauth
  libcpp-httplib-dev chromium
  clang-14 libclang-rt-14-dev
  python3 python3-dev pybind11-dev python3-numpy python3-pytest
)
# The editor's front end (web/) builds with Node and npm. Debian's nodejs and npm only
# where either is missing: a nodesource nodejs bundles npm, and Debian's npm conflicts
# with it.
command -v node >/dev/null && command -v npm >/dev/null || packages+=(nodejs npm)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}" >&2
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

build=${1:-build}
shift || true
jobs=$(nproc)
# A configure that failed leaves a CMakeCache.txt but no build system: redo it then.
if [ ! -f "$build/CMakeCache.txt" ] || [ ! -f "$build/Makefile" ] || [ $# -gt 0 ]; then
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
fi
cmake --build "$build" -j"$jobs" ${MXR_TARGETS:+--target $MXR_TARGETS}

# The editor's front end (web/dist, served by graphrun serve): installed from
# web/package-lock.json when that changed, built when a source is newer than the build.
if [ ! -f web/node_modules/.package-lock.json ] || [ web/package-lock.json -nt web/node_modules/.package-lock.json ]; then
  echo "setup: npm ci in web/" >&2
  (cd web && npm ci --no-audit --no-fund --loglevel=error)
fi
if [ ! -f web/dist/index.html ] || [ -n "$(find web/src web/index.html web/vite.config.js web/package-lock.json -newer web/dist/index.html | head -1)" ]; then
  echo "setup: building the editor (web/dist)" >&2
  (cd web && npm run --silent build -- --logLevel warn)
fi
