title: Number of SuperGs S and neighbours k (paper appendix)
description: >
  S SuperGs (farthest-point initialised) and the k nearest SuperGs each anchor is associated
  with; the default is S = 1000, k = 3.
paper_source: paper appendix table "parameter choices", mean over the four LERF-OVS scenes
base: default
seeds: [0, 1, 2]
metrics: [selection_miou, selection_macc, semantic_miou, semantic_macc, superg_purity, stage2_seconds]
variants:
  - name: S=250
    set: {stage2.num_superg: 250}
    paper: {selection_miou: 25.75, selection_macc: 39.42}
  - name: S=500
    set: {stage2.num_superg: 500}
    paper: {selection_miou: 34.05, selection_macc: 50.03}
  - name: S=1000, k=3
    paper: {selection_miou: 35.94, selection_macc: 52.02}
  - name: S=2000
    set: {stage2.num_superg: 2000}
    paper: {selection_miou: 27.61, selection_macc: 40.60}
  - name: k=5
    set: {stage2.k: 5}
    paper: {selection_miou: 33.70, selection_macc: 46.76}
  - name: k=10
    set: {stage2.k: 10}
    paper: {selection_miou: 33.81, selection_macc: 46.88}
plots:
  - {x: stage2.num_superg, y: selection_miou, file: miou_vs_superg_count.png, log_x: true,
     variants: [S=250, S=500, "S=1000, k=3", S=2000]}
  - {x: stage2.k, y: selection_miou, file: miou_vs_k.png, variants: ["S=1000, k=3", k=5, k=10]}
