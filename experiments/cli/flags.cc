#include "experiments/cli/flags.h"

DEFINE_string(out, "", "output folder");
DEFINE_string(data, "", "scene folder (COLMAP or NeRF/Blender layout)");
DEFINE_string(run, "", "run folder written by an earlier command");
DEFINE_string(config, "", "YAML config (default: experiments/configs/default.yaml)");
DEFINE_string(preset, "default", "synthetic scene preset (see `supergseg plugins`)");
DEFINE_int64(seed, 0, "random seed of the synthetic scene layout");
DEFINE_bool(overwrite, false, "replace a non-empty output folder");
DEFINE_int32(stage, 1, "training stage: 1, 2 or 3");
DEFINE_string(text, "", "text query");
DEFINE_string(text_features, "", "text_features.json with the query embeddings");
DEFINE_int32(view, 0, "view index");
DEFINE_string(size, "", "render size WxH (default: the views' own)");
DEFINE_string(pixel, "", "pixel as X,Y");
DEFINE_string(level, "instance", "click level: instance or part");
DEFINE_string(protocol, "lerf-ovs", "evaluation protocol: lerf-ovs or semantic");
DEFINE_string(ply, "", "3DGS PLY file");
DEFINE_bool(resume, false, "continue interrupted work (train: from the latest checkpoint; table: skipping finished steps)");
DEFINE_string(scenes, "", "real scene folders, comma-separated (default: the config's scene)");
DEFINE_string(seeds, "", "seeds, comma-separated (default: the table's)");
DEFINE_bool(dry_run, false, "print the steps and their commands without running them");

