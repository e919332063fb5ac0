#!/usr/bin/env bash
# The scale benchmark: on a LERF-OVS-sized scene (by default `supergseg synth --preset lerf`,
# generated when missing), short runs of every stage with 1 and 2 threads, each under the paper's
# settings (full resolution, every pixel in the contrastive losses) and under real.yaml's. From
# each stage's metrics.json it collects the milliseconds per step by phase, the evaluation's time
# per text query and the peak memory, into OUT/scale.md (Markdown tables for docs/benchmarks.md)
# and OUT/scale.json. Run it alone on the machine: its numbers are wall times.
#   experiments/benchmarks/bench_scale.sh [--scene DIR] [--out DIR] [--threads "1 2"]
#                                         [--iterations N] [--binary build/supergseg]
set -euo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)
scene="" out=/tmp/bench_scale threads="1 2" iterations=20 binary="$here/build/supergseg"
while [ $# -gt 0 ]; do
  case "$1" in
    --scene) scene=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --iterations) iterations=$2; shift 2 ;;
    --binary) binary=$2; shift 2 ;;
    *) echo "bench_scale.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[ -x "$binary" ] || { echo "bench_scale.sh: $binary: not built (run experiments/scripts/build.sh)" >&2; exit 2; }
command -v python3 >/dev/null || { echo "bench_scale.sh: needs python3 for the tables" >&2; exit 2; }
mkdir -p "$out"
if [ -z "$scene" ]; then
  scene="$out/lerf_synth/tabletop"
  [ -d "$scene" ] || "$binary" synth --preset lerf --out "$out/lerf_synth"
fi
[ -d "$scene" ] || { echo "bench_scale.sh: $scene: scene folder not found" >&2; exit 2; }

# Variants: the paper's settings, and real.yaml's (iteration counts aside).
declare -A config=([paper]="$here/experiments/configs/paper.yaml" [real]="$here/experiments/configs/real.yaml")
s3=$((iterations * 5))
for variant in paper real; do
  for t in $threads; do
    run="$out/runs/$variant-t$t"
    rm -rf "$run"
    echo "== $variant, $t thread(s): stage 1 ($iterations steps)" >&2
    "$binary" train --stage 1 --threads "$t" --data "$scene" --out "$run" --config "${config[$variant]}" \
      --set stage1.iterations="$iterations" --set stage1.checkpoint_every=0 >/dev/null
    echo "== $variant, $t thread(s): stage 2 (5 steps on all anchors, then 20 on batches of 2048)" >&2
    "$binary" train --stage 2 --threads "$t" --out "$run" --set stage2.iterations=5 \
      --set stage2.anchor_batch=0 >/dev/null
    cp "$run/stage2/metrics.json" "$run/stage2_all.json"
    "$binary" train --stage 2 --threads "$t" --out "$run" --set stage2.iterations=20 \
      --set stage2.anchor_batch=2048 >/dev/null
    echo "== $variant, $t thread(s): stage 3 ($s3 steps) and the LERF-OVS evaluation" >&2
    "$binary" train --stage 3 --threads "$t" --out "$run" --set stage3.iterations="$s3" \
      --set stage3.init=random >/dev/null
    "$binary" eval --threads "$t" --run "$run" --protocol lerf-ovs >/dev/null
  done
done

python3 - "$out" "$threads" <<'PY'
import json, os, sys
out, threads = sys.argv[1], sys.argv[2].split()
def load(path):
    with open(path) as f:
        return json.load(f)
rows, result = [], {}
for variant in ("paper", "real"):
    for t in threads:
        run = os.path.join(out, "runs", f"{variant}-t{t}")
        s1 = load(os.path.join(run, "stage1", "metrics.json"))
        s2a = load(os.path.join(run, "stage2_all.json"))
        s2b = load(os.path.join(run, "stage2", "metrics.json"))
        s3 = load(os.path.join(run, "stage3", "metrics.json"))
        ev = load(os.path.join(run, "eval", "lerf-ovs", "metrics.json"))
        result[f"{variant}-t{t}"] = {"stage1": s1, "stage2_all": s2a, "stage2_batch": s2b,
                                     "stage3": s3, "eval": ev}
lines = []
phases = sorted({p for r in result.values() for p in r["stage1"]["phase_ms_per_step"]
                 if p not in ("steps", "total", "checkpoint")},
                key=lambda p: -max(r["stage1"]["phase_ms_per_step"].get(p, 0) for r in result.values()))
keys = list(result)
lines.append("| stage-1 phase (ms / step) | " + " | ".join(keys) + " |")
lines.append("|---|" + "---|" * len(keys))
for p in phases:
    lines.append(f"| {p} | " + " | ".join(f"{result[k]['stage1']['phase_ms_per_step'].get(p, 0):.1f}" for k in keys) + " |")
def step(r):  # the checkpoint is taken once, not every step
    p = r["stage1"]["phase_ms_per_step"]
    return p["total"] - p.get("checkpoint", 0)
lines.append("| **step, without the checkpoint** | " + " | ".join(f"**{step(result[k]):.1f}**" for k in keys) + " |")
lines.append("")
lines.append("| | " + " | ".join(keys) + " |")
lines.append("|---|" + "---|" * len(keys))
def row(name, f):
    lines.append(f"| {name} | " + " | ".join(f(result[k]) for k in keys) + " |")
row("anchors", lambda r: f"{r['stage1']['anchors']}")
row("stage-2 step, all anchors (ms)", lambda r: f"{r['stage2_all']['phase_ms_per_step'].get('total', 0):.0f}")
row("stage-2 step, batch of 2048 (ms)", lambda r: f"{r['stage2_batch']['phase_ms_per_step'].get('total', 0):.0f}")
row("stage-3 step (ms)", lambda r: f"{r['stage3']['phase_ms_per_step'].get('total', 0):.1f}")
row("text query to mask (ms)", lambda r: f"{1000 * r['eval'].get('seconds_per_query', 0):.1f}")
row("peak memory, stage 1 (MB)", lambda r: f"{r['stage1']['peak_rss_mb']:.0f}")
row("peak memory, stage 2 (MB)", lambda r: f"{max(r['stage2_all']['peak_rss_mb'], r['stage2_batch']['peak_rss_mb']):.0f}")
row("peak memory, stage 3 (MB)", lambda r: f"{r['stage3']['peak_rss_mb']:.0f}")
row("peak memory, eval (MB)", lambda r: f"{r['eval'].get('peak_rss_mb', 0):.0f}")
with open(os.path.join(out, "scale.md"), "w") as f:
    f.write("\n".join(lines) + "\n")
with open(os.path.join(out, "scale.json"), "w") as f:
    json.dump(result, f, indent=1)
print("\n".join(lines))
PY
