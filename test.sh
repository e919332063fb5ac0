#!/usr/bin/env bash
# Build everything (installing missing packages), then run all tests.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
"$root/experiments/scripts/build.sh"
build_dir=${SG_BUILD_DIR:-$root/build}
ctest --test-dir "$build_dir" --output-on-failure -j"$(nproc)" "$@"
