title: SuperG clustering approaches (paper appendix)
description: >
  The clustering plugin of stage 2, everything else at the demo config (so every method sees the
  same anchor features, stage2.features): K-means on the block-normalised features with k = S,
  PCL's VCCS supervoxels (seed resolution searched towards S), and the learned clustering network.
paper_source: paper appendix table "SuperG clustering approaches", teatime scene of LERF-OVS
base: default
seeds: [0, 1, 2]
metrics: [selection_miou, selection_macc, semantic_miou, semantic_macc, superg, superg_purity, superg_ari, stage2_seconds]
variants:
  - name: K-means
    set: {stage2.clustering: kmeans}
    paper: {selection_miou: 53.77, selection_macc: 67.80}
  - name: VCCS
    set: {stage2.clustering: vccs}
    paper: {selection_miou: 0.45, selection_macc: 0.00}
  - name: ours (learned)
    paper: {selection_miou: 55.31, selection_macc: 77.97}
