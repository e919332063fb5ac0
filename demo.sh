#!/usr/bin/env bash
# The main job: build everything (installing missing packages), then run the demo on the embedded
# synthetic scene. Output: runs/demo (override with --out DIR; further flags go to `supergseg demo`).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
"$root/experiments/scripts/build.sh"
build_dir=${SG_BUILD_DIR:-$root/build}
cd "$root"
exec "$build_dir/supergseg" demo --out runs/demo --overwrite "$@"
