title: Stage-3 association, soft against hard
description: >
  The language map rendered through each anchor's soft association A over its k candidate SuperGs
  (the paper), against the hard assignment alone. Stages 1 and 2 are shared by both rows.
base: default
seeds: [0, 1, 2]
metrics: [selection_miou, selection_macc, semantic_miou, semantic_macc, stage3_seconds, stage3_peak_mb]
variants:
  - name: soft (paper)
    set: {stage3.association: soft}
  - name: hard
    set: {stage3.association: hard}
