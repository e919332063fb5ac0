title: Training and query efficiency (paper appendix)
description: >
  Wall time and peak resident memory of each stage (each stage runs as its own process), and
  the time from a text query to its mask at one view. The paper's numbers are GPU time and GPU
  memory on LERF-OVS scenes at full resolution and iteration counts; ours are a 2-core CPU on the
  synthetic scene at the demo config.
paper_source: paper appendix Table "time and GPU memory" (S1 90 min / 18 GB, S2 85 min / 14 GB, S3 30 min / 4 GB, query 0.56 s / 4 GB)
base: default
metrics: [stage1_seconds, stage1_peak_mb, stage2_seconds, stage2_peak_mb, stage3_seconds, stage3_peak_mb, query_ms,
          scene_state_mb, eval_peak_mb]
variants:
  - name: SuperGSeg (demo config)
    paper: {stage1_seconds: 5400, stage1_peak_mb: 18432, stage2_seconds: 5100, stage2_peak_mb: 14336,
            stage3_seconds: 1800, stage3_peak_mb: 4096, query_ms: 560, eval_peak_mb: 4096}
  - name: registration stage 3
    set: {stage3.method: registration}
