# The paper's full settings (SuperGSeg appendix "Additional Technical Details", "SuperG graph", and
# the S / k ablation): 30k stage-1 and 30k stage-2 iterations, 10k stage-3 iterations, S = 1000
# SuperGs, k = 3, tau_Ins = 0.8, tau_Hier = 0.9, with the Scaffold-GS and OmniSeg3D defaults where the
# paper is silent. These equal the schema defaults; they are written out so the file documents a run
# of the paper's protocol. Point it at a scene with --set scene.path=<folder> (and scene.labels for
# evaluation). Expect GPU-scale run times: on a CPU this takes days per scene.

scene:
  path: ""
  test_every: 0         # LERF-OVS evaluates on labelled frames; every image trains (LangSplat)
  hold_out_labelled: false  # every image trains, the labelled frames are evaluated (LangSplat)
  image_downscale: 1

stage1:
  losses: [photometric, instance_contrastive, hierarchical_contrastive]
  iterations: 30000
  lambda_ins: 1.0
  lambda_hier: 1.0
  lambda_ssim: 0.2
  lambda_volume: 0.01
  voxel_size: 0.0       # automatic (median nearest-neighbour distance of the seed points)
  num_offsets: 10
  geometry_feature_dim: 32
  segmentation_feature_dim: 32
  instance_dim: 16
  hier_dim: 16
  mlp_hidden: 32
  lr_segmentation: 0.01
  lr_segmentation_final_factor: 0.001
  densify_stats_start: 500
  densify_interval: 100
  densify_from: 1500
  densify_until: 15000
  densify_grad_threshold: 0.0002
  prune_min_opacity: 0.005
  prune_min_visits: 80
  checkpoint_every: 5000

stage2:
  clustering: learned
  num_superg: 1000
  k: 3
  unrolled_iterations: 4
  iterations: 30000
  lr: 0.01
  lr_final_factor: 0.001
  use_f_phi: true
  use_f_varphi: true
  use_f_psi: true
  features: all

stage3:
  method: learned
  iterations: 10000
  mlp_hidden: 32
  lr: 0.01
  lr_final_factor: 0.001
  init: random

query:
  graph_k: 3
  tau_ins: 0.8
  tau_hier: 0.9
  alpha_threshold: 0.7
  relevance_negatives: [object, things, stuff, texture]

eval:
  protocol: lerf-ovs
  acc_iou_threshold: 0.25
