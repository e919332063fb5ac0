// The project's configuration schema: every key, its type, default, range or choices and a one-line
// doc naming where the default comes from. This is the one place defaults live; code reads them
// through Config, and experiments/configs/*.yaml only state what differs.
//
// Plugin-name keys (stage1.losses, stage2.clustering, stage3.method) carry no choices: core cannot
// depend on the plugin libraries, so the CLI checks them against the registries.
#include <string>
#include <utility>
#include <vector>

#include "core/config/config.h"

namespace sg {
namespace {

constexpr double kInf = 1e300;  // ConfigKey's "no bound"
constexpr double kMaxIterations = 1e9;

class SchemaBuilder {
 public:
  explicit SchemaBuilder(ConfigSchema* schema) : schema_(schema) {}

  void Bool(const std::string& key, bool value, const std::string& doc) {
    Add(key, ConfigType::kBool, value ? "true" : "false", -kInf, kInf, {}, 0, doc);
  }
  void Int(const std::string& key, int64_t value, double min, double max, const std::string& doc) {
    Add(key, ConfigType::kInt, std::to_string(value), min, max, {}, 0, doc);
  }
  // The default is YAML text so that it reads exactly as written here ("0.0075", "2e-5").
  void Double(const std::string& key, const std::string& value, double min, double max,
              const std::string& doc) {
    Add(key, ConfigType::kDouble, value, min, max, {}, 0, doc);
  }
  void String(const std::string& key, const std::string& value, const std::string& doc) {
    Add(key, ConfigType::kString, "\"" + value + "\"", -kInf, kInf, {}, 0, doc);
  }
  void Choice(const std::string& key, const std::string& value, std::vector<std::string> choices,
              const std::string& doc) {
    Add(key, ConfigType::kString, "\"" + value + "\"", -kInf, kInf, std::move(choices), 0, doc);
  }
  void StringList(const std::string& key, const std::string& value, const std::string& doc) {
    Add(key, ConfigType::kStringList, value, -kInf, kInf, {}, 0, doc);
  }
  void DoubleList(const std::string& key, const std::string& value, double min, double max,
                  int size, const std::string& doc) {
    Add(key, ConfigType::kDoubleList, value, min, max, {}, size, doc);
  }

 private:
  void Add(const std::string& key, ConfigType type, std::string value, double min, double max,
           std::vector<std::string> choices, int list_size, const std::string& doc) {
    ConfigKey k;
    k.key = key;
    k.type = type;
    k.default_value = std::move(value);
    k.min = min;
    k.max = max;
    k.choices = std::move(choices);
    k.list_size = list_size;
    k.doc = doc;
    schema_->Add(std::move(k));
  }

  ConfigSchema* schema_;
};

void AddScene(SchemaBuilder& b) {
  b.String("scene.path", "",
           "scene folder (COLMAP sparse/0 + images/, or NeRF transforms_*.json); empty: generate "
           "the embedded synthetic scene from synth.*");
  b.Choice("scene.format", "auto", {"auto", "colmap", "blender", "scannet"},
           "scene layout; auto detects transforms_train.json (Blender), sparse/ (COLMAP) or "
           "color/, pose/ and intrinsic/ (ScanNet's exported frames)");
  b.String("scene.images", "images", "image folder inside the scene (COLMAP/3DGS convention)");
  b.String("scene.language_features", "language_features",
           "folder of LangSplat preprocessing output <stem>_s.npy / <stem>_f.npy inside the scene");
  b.String("scene.text_features", "text_features.json",
           "text query embeddings, OpenGaussian text_features.json style; relative to the scene");
  b.String("scene.labels", "",
           "LERF-OVS label JSON folder; empty: <scene>/label, or else the release layout's "
           "../label/<scene name> when present");
  b.String("scene.semantic", "semantic",
           "folder of per-pixel semantic label PNGs and classes.json inside the scene (ScanNet "
           "protocol); absent folder: no semantic ground truth");
  b.DoubleList("scene.background", "[1, 1, 1]", 0.0, 1.0, 3,
               "RGB composited behind RGBA images and behind renders (3DGS/NeRF-synthetic white)");
  b.Int("scene.image_downscale", 1, 1, 64,
        "integer image downscale factor (3DGS -r option; 1 = full resolution); masks at the "
        "full resolution are downscaled to match by nearest neighbour");
  b.Int("scene.test_every", 0, 0, 1e6,
        "hold out every n-th image for testing (3DGS/Mip-NeRF 360 use 8); 0: none; ignored when a "
        "split file or labels exist (LERF-OVS evaluates its labelled frames: "
        "scene.hold_out_labelled)");
  b.Bool("scene.hold_out_labelled", false,
         "with LERF labels and no split file, hold the labelled frames out of training (novel-view "
         "evaluation); false: every image trains and the labelled frames are evaluated, as "
         "LangSplat and OpenGaussian run LERF-OVS");
  b.String("scene.split_file", "",
           "JSON {\"train\": [...], \"test\": [...]} of view names; empty: <scene>/split.json when "
           "present");
  b.Int("scene.scannet_train_every", 20, 1, 1e6,
        "ScanNet: frames whose index is a multiple of n train, the frames in between are test "
        "(SuperGSeg paper: 20)");
  b.Int(
      "scene.scannet_test_every", 1, 1, 1e6,
      "ScanNet: keep every n-th test frame, in frame order (1: all, as the paper; a real scan has "
      "thousands, each image held in memory, so 10 or more on a CPU)");
  b.String("scene.scannet_labels_tsv", "",
           "ScanNet: scannetv2-labels.combined.tsv mapping label-filt's raw ids to NYU40 ids; "
           "empty: <scene>/scannetv2-labels.combined.tsv, else the one beside the scene folder");
}

void AddStage1(SchemaBuilder& b) {
  b.Int("stage1.iterations", 30000, 0, kMaxIterations,
        "stage-1 Adam steps, one random training view each (paper: 30k)");
  b.StringList("stage1.losses", "[photometric, instance_contrastive, hierarchical_contrastive]",
               "loss plugins summed in stage 1 (paper eq. 2); names are checked against the loss "
               "registry by the CLI, not by the schema");
  b.Double("stage1.lambda_ins", "1.0", 0.0, 1e6,
           "weight of L_Ins (paper eq. 2; the paper gives no value, 1 weighs it as L_RGB)");
  b.Double("stage1.lambda_hier", "1.0", 0.0, 1e6,
           "weight of L_Hier (paper eq. 2; the paper gives no value, 1 weighs it as L_RGB)");
  b.Double("stage1.lambda_ssim", "0.2", 0.0, 1.0,
           "D-SSIM weight in L_RGB = (1 - w) L1 + w (1 - SSIM) (3DGS / Scaffold-GS lambda_dssim)");
  b.Double("stage1.lambda_volume", "0.01", 0.0, 1e6,
           "weight of the mean anchor-scaling volume term in L_RGB (Scaffold-GS, 0.01)");
  b.Double("stage1.voxel_size", "0.0", 0.0, 1e6,
           "anchor voxel size in scene units; 0: the median nearest-neighbour distance of the seed "
           "points (Scaffold-GS rule for voxel_size <= 0)");
  b.Int("stage1.num_offsets", 10, 1, 64,
        "neural Gaussians k per anchor (Scaffold-GS n_offsets 10)");
  b.Int("stage1.geometry_feature_dim", 32, 1, 1024,
        "anchor geometry feature f^g size (paper appendix, Scaffold-GS feat_dim 32)");
  b.Int("stage1.segmentation_feature_dim", 32, 1, 1024,
        "anchor segmentation feature f^s size (paper appendix: 32)");
  b.Int("stage1.instance_dim", 16, 1, 1024,
        "instance feature g per neural Gaussian (paper appendix, OmniSeg3D: 16)");
  b.Int("stage1.hier_dim", 16, 1, 1024,
        "hierarchical feature h per neural Gaussian (paper appendix, OmniSeg3D: 16)");
  b.Int("stage1.mlp_hidden", 32, 1, 4096,
        "hidden width of every stage-1 MLP, one hidden layer with ReLU (paper appendix: 32)");

  // Scaffold-GS learning rates; "final" values are reached by exponential decay over the stage.
  b.Double("stage1.lr_offset", "0.01", 0.0, 10.0,
           "offset learning rate x scene extent, initial (Scaffold-GS offset_lr_init)");
  b.Double("stage1.lr_offset_final", "0.0001", 0.0, 10.0,
           "offset learning rate x scene extent, final (Scaffold-GS offset_lr_final)");
  b.Double("stage1.lr_anchor_feature", "0.0075", 0.0, 10.0,
           "anchor geometry feature f^g learning rate (Scaffold-GS feature_lr)");
  b.Double("stage1.lr_scaling", "0.007", 0.0, 10.0,
           "anchor log-scaling learning rate (Scaffold-GS scaling_lr)");
  b.Double("stage1.lr_mlp_opacity", "0.002", 0.0, 10.0,
           "opacity MLP learning rate, initial (Scaffold-GS mlp_opacity_lr_init)");
  b.Double("stage1.lr_mlp_opacity_final", "0.00002", 0.0, 10.0,
           "opacity MLP learning rate, final (Scaffold-GS mlp_opacity_lr_final)");
  b.Double("stage1.lr_mlp_cov", "0.004", 0.0, 10.0,
           "covariance MLP learning rate, constant (Scaffold-GS mlp_cov_lr init = final)");
  b.Double("stage1.lr_mlp_color", "0.008", 0.0, 10.0,
           "colour MLP learning rate, initial (Scaffold-GS mlp_color_lr_init)");
  b.Double("stage1.lr_mlp_color_final", "0.00005", 0.0, 10.0,
           "colour MLP learning rate, final (Scaffold-GS mlp_color_lr_final)");
  b.Double("stage1.lr_segmentation", "0.01", 0.0, 10.0,
           "instance/hierarchical decoder F_I, F_H learning rate, initial (paper appendix: 0.01)");
  b.Double("stage1.lr_segmentation_final_factor", "0.001", 0.0, 1.0,
           "final / initial rate of the segmentation decoders (paper appendix: exponential "
           "annealing to 0.001x, Plenoxels schedule)");
  b.Double("stage1.lr_segmentation_feature", "0.0075", 0.0, 10.0,
           "anchor segmentation feature f^s learning rate (paper silent; Scaffold-GS feature_lr, "
           "as f^s is an anchor feature like f^g)");

  // Scaffold-GS anchor growing and pruning.
  b.Int("stage1.densify_stats_start", 500, 0, kMaxIterations,
        "iteration from which gradient and opacity statistics accumulate (Scaffold-GS start_stat)");
  b.Int("stage1.densify_interval", 100, 1, kMaxIterations,
        "iterations between anchor growing/pruning steps (Scaffold-GS update_interval)");
  b.Int("stage1.densify_from", 1500, 0, kMaxIterations,
        "first iteration that grows or prunes anchors (Scaffold-GS update_from)");
  b.Int("stage1.densify_until", 15000, 0, kMaxIterations,
        "last iteration that grows or prunes anchors (Scaffold-GS update_until)");
  b.Double("stage1.densify_grad_threshold", "0.0002", 0.0, 1e6,
           "mean view-space gradient that grows anchors, x 2^level (Scaffold-GS)");
  b.Int("stage1.densify_levels", 3, 1, 16,
        "growing levels, voxel size eps * 16 / 4^level (Scaffold-GS update_depth)");
  b.Double("stage1.prune_min_opacity", "0.005", 0.0, 1.0,
           "prune anchors whose accumulated opacity < this x visits (Scaffold-GS min_opacity)");
  b.Int("stage1.prune_min_visits", 80, 0, kMaxIterations,
        "anchors are only pruned once seen this often (Scaffold-GS 0.8 x update_interval)");

  // Contrastive losses (OmniSeg3D).
  // OmniSeg3D clips its hierarchical (patch) loss's temperatures to [0.1, 1] and the single-level
  // mask loss of its Gaussian ports to [0.5, 1]. At 0.5 the patch logits span only [-2, 2], too
  // little to pull sibling parts apart: part ARI 0.531 against 0.776 at 0.1 (docs/results.md, stage
  // 1).
  b.Double("stage1.ins_temperature_min", "0.5", 1e-6, 100.0,
           "lower clip of the per-mask temperature tau_p of L_Ins (paper eq. 1; OmniSeg3D's "
           "single-level loss, 0.5)");
  b.Double("stage1.ins_temperature_max", "1.0", 1e-6, 100.0,
           "upper clip of the per-mask temperature tau_p of L_Ins (OmniSeg3D)");
  b.Double(
      "stage1.hier_temperature_min", "0.1", 1e-6, 100.0,
      "lower clip of the per-patch temperature of L_Hier (OmniSeg3D's hierarchical loss, 0.1)");
  b.Double("stage1.hier_temperature_max", "1.0", 1e-6, 100.0,
           "upper clip of the per-patch temperature of L_Hier (OmniSeg3D)");
  b.Double("stage1.hier_level_weight_base", "5.0", 1.0, 1e6,
           "L_Hier level l weighted base^-l (paper appendix lambda^(d-1); OmniSeg3D 5^-l)");
  b.Int("stage1.contrastive_pixels", 0, 0, 1e9,
        "pixels of each view sampled afresh every step for L_Ins and L_Hier (prototypes, "
        "temperatures and averages over them; the feature maps are rendered there alone); 0: "
        "every pixel, as the paper");
  b.Int("stage1.hier_min_patch_pixels", 20, 0, 1e9,
        "part patches with fewer pixels are ignored (OmniSeg3D Gaussian port: 20)");
  b.Double("stage1.mask_merge_coverage", "0.9", 0.0, 1.0,
           "a smaller SAM mask covered more than this by a larger one merges into it (OmniSeg3D)");

  b.Choice("stage1.contrastive_precision", "float", {"float", "double"},
           "arithmetic of L_Ins and L_Hier (project choice: float, the render's precision; double "
           "converts the rendered features and their gradient)");
  b.Int("stage1.checkpoint_every", 5000, 0, kMaxIterations,
        "iterations between intermediate checkpoints; 0: final checkpoint only (project choice)");
  b.Int("stage1.keep_checkpoints", 3, 0, 1e6,
        "intermediate checkpoints kept, the newest; 0: all (project choice: a real scene's "
        "checkpoint holds every anchor with its Adam moments, hundreds of MB)");
  b.Int(
      "stage1.random_init_points", 10000, 1, 1e8,
      "scenes without seed points (NeRF-synthetic): anchors start from this many random points in "
      "3DGS's [-1.3, 1.3]^3 cube");
  b.Int("stage1.seed", 0, 0, 4294967295.0, "random seed of view sampling and initialisation");
  b.Int("stage1.threads", 0, 0, 1024, "worker threads; 0: all hardware threads");
  b.Int("stage1.eval_min_object_pixels", 20, 1, 1e9,
        "the test-view part ARI counts an object only where it covers this many pixels "
        "(project choice: fewer give a score dominated by boundary pixels)");
}

void AddStage2(SchemaBuilder& b) {
  b.String("stage2.clustering", "learned",
           "clustering plugin (learned | kmeans | vccs | per_anchor: paper Table 4 and the "
           "clustering-method ablation); checked against the clustering registry by the CLI, not "
           "by the schema");
  b.Int("stage2.num_superg", 1000, 1, 1e7,
        "number S of Super-Gaussians, farthest-point initialised (paper: S = 1000)");
  b.Int("stage2.k", 3, 1, 100, "nearest SuperGs N_i per anchor (paper: k = 3)");
  b.Int("stage2.unrolled_iterations", 4, 1, 100,
        "association updates (paper eq. 4) unrolled and backpropagated per step (SPNet)");
  b.Int("stage2.iterations", 30000, 0, kMaxIterations,
        "stage-2 Adam steps of the clustering network (paper: 30k)");
  b.Double("stage2.lr", "0.01", 0.0, 10.0,
           "clustering MLP learning rate, initial (paper appendix: 0.01)");
  b.Double("stage2.lr_final_factor", "0.001", 0.0, 1.0,
           "final / initial learning rate, exponential annealing (paper appendix: 0.001x)");
  b.Int("stage2.mlp_hidden", 32, 1, 4096,
        "hidden width of F_phi, F_varphi, F_psi and F_sg (paper appendix: 32)");
  b.Bool("stage2.use_f_phi", true,
         "use the coordinate-difference MLP F_phi (paper appendix, ablation of the network "
         "components)");
  b.Bool(
      "stage2.use_f_varphi", true,
      "use the segmentation-feature-difference MLP F_varphi (paper appendix, components ablation)");
  b.Bool("stage2.use_f_psi", true,
         "use the geometry-feature-difference MLP F_psi (paper appendix, components ablation)");
  b.Choice(
      "stage2.features", "all",
      {"xyz_geometry", "plus_instance", "plus_hierarchical", "instance_hierarchical", "all"},
      "anchor attributes used for clustering, paper Table 4: b {x, f^g}, c + instance, "
      "d + hierarchical, f all (f^s, paper section 3.3) or instance_hierarchical (both decoded "
      "features side by side)");
  b.Double("stage2.lambda_compact", "1.0", 0.0, 1e6,
           "weight of L_compact (paper eq. 6; no value given, 1)");
  b.Double("stage2.lambda_recon_x", "1.0", 0.0, 1e6,
           "weight of L_recon on positions x (paper eq. 5; no value given, 1)");
  b.Double("stage2.lambda_recon_geometry", "1.0", 0.0, 1e6,
           "weight of L_recon on geometry features f^g (paper eq. 5; no value given, 1)");
  b.Double("stage2.lambda_recon_segmentation", "1.0", 0.0, 1e6,
           "weight of L_recon on segmentation features f^s (paper eq. 5; no value given, 1)");
  b.Choice("stage2.optimizer", "adam", {"adam", "lbfgs"},
           "adam: stage2.iterations Adam steps (the paper); lbfgs: up to stage2.iterations "
           "line-search L-BFGS iterations on all anchors (Ceres GradientProblemSolver)");
  b.Choice("stage2.precision", "float", {"float", "double"},
           "arithmetic of the learned clustering's Adam steps (project choice: float; L-BFGS "
           "always runs in double)");
  b.Int("stage2.anchor_batch", 0, 0, 1e9,
        "anchors sampled per Adam step; 0: all anchors (project choice)");
  b.Int("stage2.seed", 0, 0, 4294967295.0, "random seed of sampling and initialisation");
  b.Int("stage2.checkpoint_every", 5000, 0, kMaxIterations,
        "iterations of the learned clustering between intermediate checkpoints, for --resume; "
        "0: none (project choice)");
  b.Int("stage2.keep_checkpoints", 2, 0, 1e6,
        "intermediate stage-2 checkpoints kept, the newest; 0: all (project choice)");
}

void AddStage3(SchemaBuilder& b) {
  b.String("stage3.method", "learned",
           "language-field plugin; checked against its registry by the CLI, not by the schema");
  b.Int("stage3.iterations", 10000, 0, kMaxIterations,
        "stage-3 steps distilling CLIP features onto SuperGs (paper: 10k)");
  b.Int("stage3.latent_dim", 32, 1, 4096,
        "latent language feature per SuperG (paper silent; 32 like f^g and f^s)");
  b.Int("stage3.mlp_hidden", 32, 1, 4096,
        "hidden width of the language decoder F_L (paper appendix: 32)");
  b.Double("stage3.lr", "0.01", 0.0, 10.0,
           "latent and F_L learning rate, initial (paper appendix: 0.01)");
  b.Double("stage3.lr_final_factor", "0.001", 0.0, 1.0,
           "final / initial learning rate, exponential annealing (paper appendix: 0.001x)");
  b.Choice("stage3.init", "random", {"random", "average", "registration"},
           "learned field's start: random (paper), or first fitted to the averaged targets of the "
           "`average` "
           "method, or to the registration solution (project options)");
  b.Int("stage3.init_iterations", 300, 1, kMaxIterations,
        "full-batch Adam steps fitting the field to the initial features (stage3.init other than "
        "random)");
  b.Double("stage3.init_lr", "0.01", 0.0, 10.0, "constant learning rate of those steps");
  b.Double("stage3.registration_lambda", "0.001", 0.0, 1e6,
           "prior weight of stage3.method / init registration, per supervised pixel: pulls each "
           "SuperG towards "
           "the averaged targets (project choice; must be > 0)");
  b.Choice("stage3.association", "soft", {"soft", "hard"},
           "how Gaussians reach SuperGs in the language map: each anchor's soft association A "
           "over its k candidate SuperGs (paper section 3.4), or its hard assignment; a "
           "clustering without an association is hard either way");
  b.Int("stage3.seed", 0, 0, 4294967295.0, "random seed of the latent initialisation");
  b.Int("stage3.checkpoint_every", 5000, 0, kMaxIterations,
        "iterations of a learned language field between intermediate checkpoints, for --resume; "
        "0: none (project choice)");
  b.Int("stage3.keep_checkpoints", 2, 0, 1e6,
        "intermediate stage-3 checkpoints kept, the newest; 0: all (project choice)");
}

void AddQuery(SchemaBuilder& b) {
  b.Int("query.graph_k", 3, 1, 100,
        "SuperG graph edges to the k nearest neighbours (paper appendix: k = 3)");
  b.Double("query.tau_ins", "0.8", -1.0, 1.0,
           "instance-feature similarity that links SuperGs into instances (paper: 0.8)");
  b.Double("query.tau_hier", "0.9", -1.0, 1.0,
           "hierarchical-feature similarity that links SuperGs into parts (paper: 0.9)");
  b.Choice("query.grouping_linkage", "single", {"single", "mean"},
           "SuperG graph grouping: single = connected components (paper); mean = average linkage "
           "on the same "
           "graph, merging while the groups' mean features pass tau (project option)");
  b.Double("query.alpha_threshold", "0.7", 0.0, 1.0,
           "rendered alpha above which a pixel belongs to the selection (OpenGaussian: 0.7)");
  b.StringList("query.relevance_negatives", "[object, things, stuff, texture]",
               "canonical negative phrases of the relevance score (LERF, LangSplat)");
  b.Double("query.relevance_temperature", "10", 0.0, 1000.0,
           "scale of the cosines in the relevance softmax (LangSplat: 10)");
  b.Choice("query.selection", "superg", {"superg", "instance"},
           "text selection: superg = the most relevant SuperG and its instance group (OpenGaussian "
           "protocol, "
           "paper); instance = the group of highest support-weighted mean relevance, shrunk "
           "towards 0.5 by "
           "query.selection_prior_support (project option)");
  b.Double("query.selection_prior_support", "1.0", 1e-6, 1e6,
           "query.selection instance: the prior's weight, in median SuperG stage-3 supports");
}

void AddEval(SchemaBuilder& b) {
  b.Choice("eval.protocol", "lerf-ovs", {"lerf-ovs", "semantic", "scannet", "scannet-3d"},
           "lerf-ovs: 3D object selection IoU; semantic: 2D per-pixel segmentation; scannet: the "
           "same on a ScanNet scene's label-filt (SuperGSeg); scannet-3d: mesh vertex labels "
           "(OpenGaussian)");
  b.Double("eval.acc_iou_threshold", "0.25", 0.0, 1.0,
           "IoU above which a (frame, query) pair counts for mAcc (OpenGaussian: 0.25)");
}

void AddSynth(SchemaBuilder& b) {
  b.Choice("synth.preset", "default", {"default", "large", "tiny"},
           "size of the embedded synthetic scene (tiny is for tests)");
  b.Int("synth.seed", 0, 0, 4294967295.0, "seed of the synthetic scene generator");
}

// Vanilla 3DGS (`supergseg fit-gaussians`): the defaults of 3DGS's arguments/__init__.py.
void AddGaussians(SchemaBuilder& b) {
  b.Int("gaussians.iterations", 30000, 0, kMaxIterations,
        "Adam steps, one random training view each (3DGS: 30k)");
  b.Int("gaussians.sh_degree", 3, 0, 3, "maximum spherical-harmonics degree (3DGS sh_degree)");
  b.Int("gaussians.sh_increase_every", 1000, 1, kMaxIterations,
        "raise the active SH degree every n steps (3DGS: 1000)");
  b.Double("gaussians.lr_position", "0.00016", 0, 1,
           "initial mean learning rate x scene extent (3DGS position_lr_init)");
  b.Double("gaussians.lr_position_final", "0.0000016", 0, 1,
           "final mean learning rate x scene extent (3DGS position_lr_final)");
  b.Double("gaussians.lr_feature", "0.0025", 0, 1,
           "SH DC learning rate; the rest use 1/20 (3DGS feature_lr)");
  b.Double("gaussians.lr_opacity", "0.05", 0, 1, "opacity-logit learning rate (3DGS opacity_lr)");
  b.Double("gaussians.lr_scaling", "0.005", 0, 1, "log-scale learning rate (3DGS scaling_lr)");
  b.Double("gaussians.lr_rotation", "0.001", 0, 1, "quaternion learning rate (3DGS rotation_lr)");
  b.Double("gaussians.lambda_ssim", "0.2", 0, 1, "weight of D-SSIM against L1 (3DGS lambda_dssim)");
  b.Int("gaussians.densify_from", 500, 0, kMaxIterations,
        "first densification step (3DGS densify_from_iter)");
  b.Int("gaussians.densify_until", 15000, 0, kMaxIterations,
        "last densification step (3DGS densify_until_iter)");
  b.Int("gaussians.densify_every", 100, 1, kMaxIterations,
        "densification interval (3DGS densification_interval)");
  b.Int("gaussians.opacity_reset_every", 3000, 1, kMaxIterations,
        "opacity reset interval (3DGS opacity_reset_interval)");
  b.Double("gaussians.densify_grad_threshold", "0.0002", 0, 1,
           "view-space gradient that triggers clone/split (3DGS)");
  b.Double("gaussians.percent_dense", "0.01", 0, 1,
           "clone below, split above this x extent (3DGS percent_dense)");
  b.Double("gaussians.prune_opacity", "0.005", 0, 1, "prune Gaussians with opacity below (3DGS)");
  b.Int("gaussians.random_init_points", 100000, 1, 1e8,
        "random points in [-1.3, 1.3]^3 when the scene has no seed points (3DGS, NeRF-synthetic)");
  b.Int("gaussians.max_gaussians", 3000000, 1, 1e9,
        "densification stops adding beyond this count (memory guard)");
  b.Int("gaussians.seed", 0, 0, 4294967295.0,
        "seed of view sampling, random init and split samples");
}

ConfigSchema BuildDefault() {
  ConfigSchema schema;
  SchemaBuilder b(&schema);
  AddScene(b);
  AddStage1(b);
  AddStage2(b);
  AddStage3(b);
  AddQuery(b);
  AddEval(b);
  AddSynth(b);
  AddGaussians(b);
  return schema;
}

}  // namespace

const ConfigSchema& ConfigSchema::Default() {
  static const ConfigSchema schema = BuildDefault();
  return schema;
}

}  // namespace sg
