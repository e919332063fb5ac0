#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan) and runs each for SECONDS (default 30), from
# seed corpora of real files: ../shared/data when present, a generated synthetic scene, the
# configs, and the seeds tests/fuzz/make_seeds.cc writes. Findings (crash-*, leak-*, timeout-*)
# stay in FUZZ_DIR/findings/<target>/; the script fails if any target found something.
#   tests/fuzz/run_fuzzers.sh [SECONDS]        (FUZZ_DIR default: build-fuzz/run)
# FUZZ_TARGETS="npy ply" runs only those targets (e.g. two halves in parallel, each with its own
# FUZZ_DIR).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
seconds=${1:-30}
build=${SG_FUZZ_BUILD_DIR:-$root/build-fuzz}
run=${FUZZ_DIR:-$build/run}
cli=${SG_BUILD_DIR:-$root/build}/supergseg
shared=${SG_SHARED_DATA:-$root/../shared/data}

CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DSG_BUILD_FUZZERS=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build "$build" -j"$(nproc)" >/dev/null

rm -rf "$run"
mkdir -p "$run"/{corpus,findings}
"$cli" synth --preset tiny --out "$run/scene" >/dev/null 2>&1
"$build/tests/fuzz/fuzz_make_seeds" "$run/scene" "$run/corpus"
seed() {  # seed TARGET FILE...: copies the files that exist into the target's corpus
  local target=$1
  shift
  mkdir -p "$run/corpus/$target"
  for f in "$@"; do
    [ -f "$f" ] && cp "$f" "$run/corpus/$target/$(echo "$f" | md5sum | cut -c1-12)_$(basename "$f")"
  done
  return 0
}
seed npy "$run"/scene/language_features/frame_0000[0-2]_[fs].npy "$run"/scene/gt/*_amodal.npy
seed config "$root"/experiments/configs/*.yaml
seed lerf_label "$run"/scene/label/*.json "$shared"/lerf_ovs_labels/*/frame_*.json
seed text_features "$run"/scene/text_features.json "$shared"/clip_text_features/text_features.json
seed blender "$shared"/lego/transforms_*.json
mkdir -p "$run/corpus/blender"
[ -n "$(ls -A "$run/corpus/blender")" ] ||
  printf '{"camera_angle_x": 0.69, "frames": [{"file_path": "./r_0", "transform_matrix": [[1,0,0,0],[0,1,0,0],[0,0,1,4],[0,0,0,1]]}]}' \
    > "$run/corpus/blender/minimal.json"
[ -d "$shared" ] || echo "fuzz: $shared absent; seeding from the synthetic scene and generated files only"

status=0
for target in ${FUZZ_TARGETS:-npy colmap_text colmap_binary blender lerf_label text_features ply scannet config checkpoint}; do
  mkdir -p "$run/findings/$target"
  log="$run/findings/$target/log.txt"
  if "$build/tests/fuzz/fuzz_$target" "$run/corpus/$target" -max_total_time="$seconds" -rss_limit_mb=2048 \
       -max_len=1048576 -artifact_prefix="$run/findings/$target/" -print_final_stats=1 >"$log" 2>&1; then
    echo "fuzz $target: $(grep -m1 -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$') executions in ${seconds}s, no finding"
  else
    echo "fuzz $target: FINDING, see $log"; grep -m3 -E "ERROR|runtime error|uncaught|==[0-9]+==" "$log" || true
    status=1
  fi
done
exit $status
