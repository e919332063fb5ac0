#!/usr/bin/env bash
# Installs the Debian packages the build needs (when missing; needs root), then configures and
# builds the project in Release. Extra arguments go to cmake's configure step.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
build_dir=${SG_BUILD_DIR:-$root/build}

packages=(build-essential cmake pkg-config
          libceres-dev libeigen3-dev libsuitesparse-dev libgoogle-glog-dev libgflags-dev
          libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev
          libyaml-cpp-dev nlohmann-json3-dev libtbb-dev libnanoflann-dev libpcl-dev libgtest-dev libbenchmark-dev
          slurm-wlm munge  # the Slurm backend of `supergseg table` and its test
          clang            # the readers' fuzz targets (libFuzzer)
          chromium)        # the viewer's browser test (headless, software WebGL)
# Node and npm bundle the browser viewer of `supergseg view` (npm ci, esbuild): Debian's packages
# unless a node with npm is installed already (NodeSource's nodejs holds npm and conflicts with
# Debian's npm package).
command -v node >/dev/null && command -v npm >/dev/null || packages+=(nodejs npm)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  if [ "$(id -u)" -ne 0 ]; then
    echo "error: missing Debian packages: ${missing[*]} (run as root, or apt-get install them)" >&2
    exit 1
  fi
  echo "installing: ${missing[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

cmake -S "$root" -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$build_dir" -j"$(nproc)"
