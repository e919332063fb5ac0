#include "experiments/cli/flags.h"

DEFINE_string(out, "", "output folder");
DEFINE_string(data, "", "scene folder (COLMAP, NeRF/Blender or ScanNet layout)");
DEFINE_string(run, "", "run folder written by an earlier command");
DEFINE_string(config, "", "YAML config (default: experiments/configs/default.yaml)");
DEFINE_string(preset, "default", "synthetic scene preset (see `supergseg plugins`)");
DEFINE_int64(seed, 0, "random seed of the synthetic scene layout");
DEFINE_bool(overwrite, false, "replace a non-empty output folder");
DEFINE_int32(threads, 0,
             "every command: worker threads of all parallel loops (0: every hardware thread); "
             "results do not depend on it");
DEFINE_int32(stage, 1, "training stage: 1, 2 or 3");
DEFINE_string(text, "", "text query");
DEFINE_string(text_features, "", "text_features.json with the query embeddings");
DEFINE_int32(view, 0, "view index");
DEFINE_string(size, "", "render size WxH (default: the views' own)");
DEFINE_double(tau_ins, 0.8, "click, query: regroup the instances at this cosine (query.tau_ins)");
DEFINE_double(tau_hier, 0.9, "click, query: regroup the parts at this cosine (query.tau_hier)");
DEFINE_double(all_above, 0.5,
              "query: every instance group whose relevance passes this, not only the best");
DEFINE_string(export, "",
              "query, click: also write the selection as PLYs (object, scene without it) and its "
              "masks in every view into this folder");
DEFINE_string(pixel, "", "pixel as X,Y");
DEFINE_string(level, "instance", "click level: instance or part");
DEFINE_string(protocol, "lerf-ovs",
              "evaluation protocol: lerf-ovs, semantic, scannet (2D, SuperGSeg) or scannet-3d "
              "(mesh vertices, OpenGaussian)");
DEFINE_string(layout, "scene",
              "synth: scene (COLMAP, semantic/; the lerf preset: the LERF-OVS release) or scannet "
              "(ScanNet's exported frames)");
DEFINE_string(ply, "", "3DGS PLY file");
DEFINE_bool(resume, false,
            "continue interrupted work (train: from the latest checkpoint; table: skipping "
            "finished steps)");
DEFINE_string(scenes, "", "real scene folders, comma-separated (default: the config's scene)");
DEFINE_string(seeds, "", "seeds, comma-separated (default: the table's)");
DEFINE_bool(dry_run, false,
            "print the steps and their commands (or the sbatch scripts) without running them");
DEFINE_string(
    backend, "local",
    "where a table's steps run: local (this machine, in order) or slurm (sbatch job arrays)");
DEFINE_string(partition, "", "slurm: partition of the jobs (default: the cluster's)");
DEFINE_string(time, "", "slurm: time limit per task, e.g. 4:00:00 (default: the partition's)");
DEFINE_int32(cpus, 0, "slurm: CPUs per task (default: the cluster's)");
DEFINE_string(mem, "", "slurm: memory per task, e.g. 16G (default: the cluster's)");
DEFINE_string(step, "", "run one step of the table's plan (what a slurm task does)");
DEFINE_bool(merge, false,
            "only write the table from the steps that have finished (the slurm merge job)");
