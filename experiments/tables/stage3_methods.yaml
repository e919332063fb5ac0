title: Stage-3 language methods on frozen SuperGs
description: >
  The paper's learned field (latent + F_L trained with the cosine loss, from a random start and
  from the registration solution) against the two training-free methods that write SuperG
  features directly: the closed-form registration (CHOLMOD) and the visibility-weighted average
  (the registration's lambda -> infinity limit). The demo config starts the learned field from the
  average. Stages 1 and 2 are shared by all rows.
base: default
seeds: [0, 1, 2]
metrics: [selection_miou, selection_macc, semantic_miou, semantic_macc, stage3_seconds, stage3_peak_mb]
variants:
  - name: registration
    set: {stage3.method: registration}
  - name: weighted average
    set: {stage3.method: average}
  - name: learned (random start)
    set: {stage3.method: learned, stage3.init: random}
  - name: learned from registration
    set: {stage3.method: learned, stage3.init: registration}
  - name: learned from average (demo config)
    set: {stage3.method: learned, stage3.init: average}
