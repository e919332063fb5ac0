# A real scene (LERF-OVS-sized: about 986x728, 100-300 views) on a CPU. The paper's settings
# (paper.yaml) are what this departs from; each departure says what it saves and what it costs.
# Step times are per stage-1 step on the synthetic LERF-OVS-sized scene (`supergseg synth --preset
# lerf`, 150 views, 107k anchors, 2 cores), from the phase table that every stage-1 summary holds
# (docs/benchmarks.md, "Stage 1 at LERF-OVS size"). Point it at a scene with --data and, for the
# release layout, nothing else: labels in ../label/<scene>/ are found.

scene:
  test_every: 0         # LERF-OVS evaluates on its labelled frames
  hold_out_labelled: false  # every image trains, the labelled frames are evaluated (LangSplat)
  # Half resolution (493x364): at 107k anchors the step is about 0.40 s against 0.55-0.58 s at
  # full size with the same contrastive sampling (rasterisation and the image losses scale with
  # pixels; decoding the anchors does not). Evaluation compares the labels resized to the render
  # (nearest).
  image_downscale: 2

stage1:
  losses: [photometric, instance_contrastive, hierarchical_contrastive]
  # paper: 30000. 6000 steps took 56 min (0.56 s a step as the anchors grew to 173k), and the
  # whole run with both evaluations 66 min.
  iterations: 6000
  # L_Ins and L_Hier on 32768 pixels sampled afresh every step, not all of them: at full size over
  # all 718k pixels L_Hier alone took 1.83 s of a 3.29 s step, on 65536 pixels 0.22 s. The
  # prototypes are then means over the sample (unbiased); small masks may miss a step.
  contrastive_pixels: 32768
  # The Scaffold-GS growing window (500, 1500..15000, every 100) scaled to the shorter run.
  densify_stats_start: 200
  densify_from: 600
  densify_until: 4000
  densify_interval: 100
  checkpoint_every: 500 # a run of hours resumes with `train --resume` from the last of these
  keep_checkpoints: 2   # each holds every anchor with its Adam moments: hundreds of MB here

stage2:
  clustering: learned
  num_superg: 1000
  iterations: 1000      # paper: 30000
  anchor_batch: 0       # every step on all anchors, as the paper
  features: instance_hierarchical  # as default.yaml: purity 0.977 against 0.961 on the demo

stage3:
  method: learned
  # Through the hard assignment, not the paper's soft association: soft doubles the pixel-to-SuperG
  # weights (28 against 14 SuperGs per pixel on the demo's three seeds, and stage 3's largest
  # buffer is those weights: 6.3 GB peak here with hard) and changed no 3D selection and the
  # semantic mIoU by at most 0.05 there.
  association: hard
  init: average         # as default.yaml: the fit to the averaged targets first
  init_iterations: 300
  iterations: 2000      # paper: 10000
  mlp_hidden: 64
  lr_final_factor: 0.1

query:
  grouping_linkage: mean
  graph_k: 5
  selection: instance

eval:
  protocol: lerf-ovs
