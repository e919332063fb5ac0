# Main demo: the embedded synthetic scene (scene.path empty), with iteration counts and SuperG count
# reduced from the paper's settings so that all three stages finish in minutes on a 2-core CPU.
# The paper's full settings are in paper.yaml. Every key not written here keeps its default from
# core/config/default_schema.cc; `supergseg ... --set key=value` overrides any key, and the resolved
# config (every key) is saved with each run.

scene:
  path: ""              # empty: generate the synthetic scene described by synth.*

synth:
  preset: default
  seed: 0

stage1:
  # Plugin names, listed so a reader sees them (these are the defaults).
  losses: [photometric, instance_contrastive, hierarchical_contrastive]
  iterations: 3000      # paper: 30000
  # Anchor growing/pruning window scaled with the iteration count (Scaffold-GS: 500, 1500..15000,
  # every 100).
  densify_stats_start: 100
  densify_from: 300
  densify_until: 1500
  densify_interval: 50
  prune_min_visits: 40  # Scaffold-GS ties this to 0.8 x densify_interval
  checkpoint_every: 0   # final checkpoint only

stage2:
  clustering: learned
  num_superg: 1000      # paper: 1000
  iterations: 500       # paper: 30000
  anchor_batch: 2048    # anchors per Adam step (the paper trains on all of them)

stage3:
  method: learned
  # The cosine loss is flat along what tells the CLIP targets apart (they share the modality gap),
  # so from a random start 10k steps are needed; fitting the field to the averaged targets first
  # (stage3.method: average) and then training with the loss gets there in far fewer.
  init: average         # paper: random
  init_iterations: 300
  iterations: 1000      # paper: 10000
  lr_final_factor: 0.1  # paper: 0.001 over 10000; a shorter run anneals less

query:
  # Average linkage on the SuperG graph instead of the paper's connected components: a SuperG that
  # straddles two objects no longer merges them (README, stage 2).
  grouping_linkage: mean
