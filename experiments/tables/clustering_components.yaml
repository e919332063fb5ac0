title: Clustering-network components (paper appendix)
description: >
  The difference encoders of the clustering network switched off: with none of them the
  attribute differences go straight into F_sg (appendix); F_phi encodes coordinates, F_varphi
  segmentation features, F_psi geometry features.
paper_source: paper appendix table "clustering network and its components", teatime scene of LERF-OVS
base: default
seeds: [0, 1, 2]
metrics: [selection_miou, selection_macc, semantic_miou, semantic_macc, superg_purity, superg_ari]
variants:
  - name: none
    set: {stage2.use_f_phi: false, stage2.use_f_varphi: false, stage2.use_f_psi: false}
    paper: {selection_miou: 32.41, selection_macc: 40.68}
  - name: F_phi only
    set: {stage2.use_f_phi: true, stage2.use_f_varphi: false, stage2.use_f_psi: false}
    paper: {selection_miou: 48.29, selection_macc: 67.80}
  - name: F_varphi only
    set: {stage2.use_f_phi: false, stage2.use_f_varphi: true, stage2.use_f_psi: false}
    paper: {selection_miou: 58.07, selection_macc: 75.66}
  - name: F_psi only
    set: {stage2.use_f_phi: false, stage2.use_f_varphi: false, stage2.use_f_psi: true}
    paper: {selection_miou: 37.12, selection_macc: 62.71}
  - name: all
    paper: {selection_miou: 55.31, selection_macc: 77.97}
