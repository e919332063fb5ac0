title: SuperG ablation (paper Table 4)
description: >
  What the SuperGs need: a) no SuperGs (every anchor its own), b) learned SuperGs on coordinates
  and geometry only, c) plus instance features, d) plus hierarchical features instead, e) K-means
  on coordinates, geometry and both segmentation features, f) the full learned clustering on the
  decoded instance and hierarchical features (the demo config's choice), and f') the same on f^s,
  from which both are decoded.
paper_source: paper Table 4, teatime scene of LERF-OVS (GPU, real data)
base: default
metrics: [selection_miou, selection_macc, semantic_miou, semantic_macc, superg, superg_purity]
variants:
  - name: a) per-anchor
    set: {stage2.clustering: per_anchor}
    paper: {selection_miou: 10.12, selection_macc: 14.49}
  - name: b) learned, x + f^g
    set: {stage2.features: xyz_geometry}
    paper: {selection_miou: 12.08, selection_macc: 16.95}
  - name: c) learned, + instance
    set: {stage2.features: plus_instance}
    paper: {selection_miou: 53.91, selection_macc: 64.41}
  - name: d) learned, + hierarchical
    set: {stage2.features: plus_hierarchical}
    paper: {selection_miou: 49.04, selection_macc: 66.10}
  - name: e) K-means, instance + hierarchical
    set: {stage2.clustering: kmeans}
    paper: {selection_miou: 53.77, selection_macc: 67.80}
  - name: f) learned, instance + hierarchical (full)
    paper: {selection_miou: 55.31, selection_macc: 77.97}
  - name: f') learned, f^s
    set: {stage2.features: all}
