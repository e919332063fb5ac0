#include "experiments/cli/commands.h"

#include <glog/logging.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cstring>
#include <iostream>
#include <optional>
#include <set>

#include "core/error.h"
#include "experiments/cli/command.h"
#include "experiments/cli/flags.h"

namespace sg::cli {
namespace {

const Command* FindCommand(const std::string& name) {
  for (const Command& c : Commands())
    if (c.name == name) return &c;
  return nullptr;
}

void PrintOverview() {
  std::cout << "supergseg: open-vocabulary 3D segmentation with Super-Gaussians\n\n"
               "usage: supergseg <command> [flags]   (supergseg <command> --help for its flags)\n\n"
               "commands:\n";
  for (const Command& c : Commands()) {
    std::string name = c.name;
    name.resize(16, ' ');
    std::cout << "  " << name << c.summary << "\n";
  }
}

void PrintCommandHelp(const Command& c) {
  std::cout << "usage: supergseg " << c.name << " " << c.usage << "\n\n" << c.summary << "\n\n";
  if (!c.flags.empty()) std::cout << "flags:\n";
  for (const std::string& flag : c.flags) {
    if (flag == "set") {
      std::cout << "  --set KEY=VALUE   override a config key (repeatable), e.g. --set "
                   "stage2.num_superg=500\n";
      continue;
    }
    gflags::CommandLineFlagInfo info;
    if (!gflags::GetCommandLineFlagInfo(flag.c_str(), &info)) continue;
    std::string name = "--" + flag;
    std::replace(name.begin(), name.end(), '_', '-');
    std::cout << "  " << name << "  " << info.description
              << " (default: " << (info.default_value.empty() ? "none" : info.default_value)
              << ")\n";
  }
  std::cout << "  --threads N  worker threads of all parallel loops, any command (default: every "
               "hardware thread)\n";
}

// Pulls out --set values (repeatable, which gflags flags are not) and spells --a-b as --a_b.
std::vector<char*> Preprocess(int argc, char** argv, Invocation* inv,
                              std::vector<std::string>* storage) {
  storage->reserve(argc);
  std::vector<char*> out;
  for (int i = 0; i < argc; ++i) {
    std::string arg = argv[i];
    if (arg == "--set" || arg == "-set") {
      if (i + 1 >= argc) throw Error("--set", "expects KEY=VALUE");
      inv->overrides.push_back(argv[++i]);
      continue;
    }
    if (arg.rfind("--set=", 0) == 0) {
      inv->overrides.push_back(arg.substr(6));
      continue;
    }
    if (i > 0 && arg.rfind("--", 0) == 0) {
      const size_t end = std::min(arg.find('='), arg.size());
      std::replace(arg.begin() + 2, arg.begin() + static_cast<long>(end), '-', '_');
    }
    storage->push_back(arg);
    out.push_back(storage->back().data());
  }
  return out;
}

}  // namespace

const std::vector<Command>& Commands() {
  static const std::vector<Command> commands = {
      {"demo",
       "main job: synthetic scene -> readers -> summary and preview PNGs",
       "--out RUN [--preset NAME] [--seed N] [--config FILE] [--set KEY=VALUE]... [--overwrite]",
       {"out", "preset", "seed", "config", "overwrite", "set"},
       &RunDemo},
      {"synth",
       "write the synthetic benchmark scene in the real data formats",
       "--out DIR [--seed N] [--preset NAME] [--layout scene|scannet] [--overwrite]",
       {"out", "seed", "preset", "layout", "overwrite"},
       &RunSynth},
      {"inspect",
       "load a scene through the readers and describe it",
       "--data DIR [--config FILE] [--set scene.KEY=VALUE]...",
       {"data", "config", "set"},
       &RunInspect},
      {"plugins",
       "list the registered plugins (losses, clustering methods, scene presets)",
       "",
       {},
       &RunPlugins},
      {"config",
       "print the resolved config (validates files and overrides)",
       "[--config FILE] [--set KEY=VALUE]...",
       {"config", "set"},
       &RunConfig},
      {"train",
       "train a stage (1: Gaussians + features, 2: SuperGs, 3: language)",
       "--stage N --out RUN [--data DIR] [--config FILE] [--set KEY=VALUE]... [--resume | "
       "--overwrite]",
       {"stage", "data", "out", "config", "set", "resume", "overwrite"},
       &RunTrain},
      {"fit-gaussians",
       "vanilla 3DGS fit of a scene: PLY, test renders, PSNR",
       "--data DIR --out RUN [--config FILE] [--set gaussians.KEY=VALUE]... [--overwrite]",
       {"data", "out", "config", "set", "overwrite"},
       &RunFitGaussians},
      {"render",
       "render a 3DGS PLY at a scene's test views (PNG + PSNR)",
       "--ply FILE --data DIR --out DIR [--config FILE] [--set scene.KEY=VALUE]...",
       {"ply", "data", "out", "config", "set", "overwrite"},
       &RunRender},
      {"click",
       "select an instance or part by a click and render it in every test view",
       "--run RUN --view V --pixel X,Y --level instance|part [--tau-ins T] [--tau-hier T] "
       "[--out DIR] [--export DIR] [--set KEY=VALUE]...",
       {"run", "view", "pixel", "level", "tau_ins", "tau_hier", "out", "export", "set"},
       &RunClick},
      {"query",
       "open-vocabulary text query in 3D, overlay PNGs",
       "--run RUN --text \"...\" [--all-above R] [--tau-ins T] [--tau-hier T] [--text-features "
       "FILE] "
       "[--size WxH] [--out DIR] [--export DIR] "
       "[--set query.KEY=VALUE]...",
       {"run", "text", "all_above", "tau_ins", "tau_hier", "text_features", "size", "out", "export",
        "set"},
       &RunQuery},
      {"eval",
       "LERF-OVS, semantic-segmentation or ScanNet (2D, 3D) evaluation (JSON + Markdown)",
       "--run RUN --protocol lerf-ovs|semantic|scannet|scannet-3d [--text-features FILE] [--set "
       "KEY=VALUE]...",
       {"run", "protocol", "text_features", "set"},
       &RunEval},
      {"report",
       "write RUN/report.md and a self-contained report.html (renders, SuperGs, queries, tables)",
       "--run RUN",
       {"run"},
       &RunReport},
      {"view",
       "write a static browser page of a run: splats, text queries, clicks, regrouping",
       "--run RUN [--out DIR] [--set KEY=VALUE]...",
       {"run", "out", "set"},
       &RunView},
      {"table",
       "run an ablation table file: its variants, shared stages once, Markdown/CSV tables and "
       "plots",
       "experiments/tables/NAME.yaml [--out DIR] [--scenes DIR,...] [--seeds N,...] [--set "
       "KEY=VALUE]... "
       "[--resume | --overwrite] [--dry-run] [--backend local|slurm [--partition P] [--time T] "
       "[--cpus C] [--mem M]]",
       {"out", "scenes", "seeds", "set", "resume", "overwrite", "dry_run", "backend", "partition",
        "time", "cpus", "mem", "step", "merge"},
       &RunTable},
  };
  return commands;
}

int Main(int argc, char** argv) {
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  gflags::SetUsageMessage("supergseg <command> [flags]; supergseg --help lists the commands");
  try {
    if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "help") == 0 ||
        std::strcmp(argv[1], "-h") == 0) {
      PrintOverview();
      return argc < 2 ? 1 : 0;
    }
    const Command* command = FindCommand(argv[1]);
    if (!command) {
      std::string names;
      for (const Command& c : Commands()) names += (names.empty() ? "" : ", ") + c.name;
      throw Error(argv[1], "unknown command (valid: " + names + ")");
    }
    Invocation inv;
    std::vector<std::string> storage;
    std::vector<char*> args = Preprocess(argc - 1, argv + 1, &inv, &storage);
    for (char* a : args)
      if (std::strcmp(a, "--help") == 0 || std::strcmp(a, "-h") == 0 ||
          std::strcmp(a, "--helpfull") == 0) {
        PrintCommandHelp(*command);
        return 0;
      }
    int n = static_cast<int>(args.size());
    char** p = args.data();
    gflags::ParseCommandLineNonHelpFlags(&n, &p, /*remove_flags=*/true);
    for (int i = 1; i < n; ++i) inv.positional.emplace_back(p[i]);

    // A flag the command does not take is a mistake worth stopping for. The project's flags are
    // those defined beside --out (gflags records each flag's defining file; libraries such as
    // glog define flags of their own, which are left alone).
    const std::set<std::string> allowed(command->flags.begin(), command->flags.end());
    const std::string ours = gflags::GetCommandLineFlagInfoOrDie("out").filename;
    std::vector<gflags::CommandLineFlagInfo> all;
    gflags::GetAllFlags(&all);
    for (const auto& f : all)
      if (!f.is_default && f.filename == ours && !allowed.count(f.name) && f.name != "threads")
        throw Error("--" + f.name, "not an option of `supergseg " + command->name + "`");
    if (!inv.overrides.empty() && !allowed.count("set"))
      throw Error("--set", "not an option of `supergseg " + command->name + "`");
    if (!inv.positional.empty() && command->name != "table")
      throw Error(inv.positional.front(),
                  "unexpected argument to `supergseg " + command->name + "`");
    if (FLAGS_threads < 0) throw Error("--threads", "must be 0 (all) or a positive count");
    std::optional<tbb::global_control> thread_limit;
    if (FLAGS_threads > 0)
      thread_limit.emplace(tbb::global_control::max_allowed_parallelism,
                           static_cast<size_t>(FLAGS_threads));
    return command->run(inv);
  } catch (const Error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 3;
  }
}

}  // namespace sg::cli
