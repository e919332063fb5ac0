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
  iterations: 200       # paper: 30000
  # Every step sees all anchors, as in the paper. With batches, each centre refinement (eq. 4)
  # averages only the batch's share of its anchors, unlike the final assignment, which sees all:
  # purity 0.950 with batches of 2048 against 0.961 with all anchors (docs/results.md, stage 2).
  anchor_batch: 0
  # The clustering reads the decoded instance and hierarchical features (paper Table 4 f: "w/ ins,
  # w/ hier") rather than f^s, from which both are decoded: purity 0.977 against 0.961.
  features: instance_hierarchical

stage3:
  method: learned
  # The cosine loss is flat along what tells the CLIP targets apart (they share the modality gap),
  # so from a random start 10k steps are needed; fitting the field to the averaged targets first
  # (stage3.method: average) and then training with the loss gets there in far fewer.
  init: average         # paper: random
  init_iterations: 300
  # paper: 10000. At 1000 the field still blurs near-identical targets (the red and the green apple
  # get one feature); 2000 separates them with a hidden layer of 64 (docs/results.md, stage 3).
  iterations: 2000
  mlp_hidden: 64        # paper: 32, with which the two apples share a feature on 2 of 3 scene seeds
  lr_final_factor: 0.1  # paper: 0.001 over 10000; a shorter run anneals less

query:
  # Average linkage on the SuperG graph instead of the paper's connected components: a SuperG that
  # straddles two objects no longer merges them (docs/results.md, stage 2).
  grouping_linkage: mean
  # Graph edges to the 5 nearest SuperG centres (paper: 3). With fewer the graph falls apart on
  # large surfaces: pieces of the table whose mean instance features have cosine 0.97-0.99 share no
  # edge, as their nearest centres lie on the objects standing on it. Instance ARI 0.866 at k = 4
  # (the table query then fails), 0.918 at k = 5 (docs/results.md, stage 2).
  graph_k: 5
  # Text selection by the instance group's support-weighted mean relevance, not by its single
  # best SuperG (paper): a SuperG seen in a few pixels otherwise carries a query alone.
  selection: instance
