title: Stage-1 feature fields and the hierarchical temperature
description: >
  The instance and hierarchical feature fields of stage 1 under the loss settings that decide
  whether parts come apart: L_Hier's temperatures clipped at OmniSeg3D's 0.1 (the default) or at
  the 0.5 of its Gaussian ports' single-level loss, without L_Ins, and with L_Hier weighted 3.
  Stages 2 and 3 follow, so the table also shows what the sharper part features do downstream.
paper_source: none (the paper gives no temperatures; OmniSeg3D's hierarchical loss clips at 0.1)
base: default
seeds: [0, 1, 2]
metrics: [part_ari, instance_ari, stage1_psnr, anchors, stage1_seconds, superg_ari, selection_miou, selection_macc]
variants:
  - name: clip 0.1 (demo)
  - name: clip 0.5
    set: {stage1.hier_temperature_min: 0.5}
  - name: clip 0.5, graph k 4
    set: {stage1.hier_temperature_min: 0.5, query.graph_k: 4}
  - name: clip 0.1, no L_Ins
    set: {stage1.lambda_ins: 0.0}
  - name: clip 0.1, lambda_Hier 3
    set: {stage1.lambda_hier: 3.0}
