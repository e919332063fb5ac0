#include "experiments/sweep/table_plan.h"

#include <cstdint>
#include <cstdio>
#include <map>

#include "core/config/config.h"
#include "core/error.h"

namespace fs = std::filesystem;

namespace sg::sweep {
namespace {

uint64_t Fnv1a(const std::string& text) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string Hex8(uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return std::string(buf, 8);
}

std::string Slug(const std::string& s) {
  std::string out;
  for (char c : s)
    out += std::isalnum(static_cast<unsigned char>(c)) ? static_cast<char>(std::tolower(c)) : '-';
  return out;
}

}  // namespace

const std::vector<std::string>& StageSections(TableStage stage) {
  static const std::vector<std::string> sections[kTableStages] = {
      {"scene", "synth", "stage1"},
      {"scene", "synth", "stage1", "stage2", "query"},
      {"scene", "synth", "stage1", "stage2", "query", "stage3"},
      {"scene", "synth", "stage1", "stage2", "query", "stage3", "eval"},
  };
  return sections[static_cast<int>(stage)];
}

RunFolders FoldersOf(const TablePlan& plan, const TableRun& run) {
  RunFolders f;
  for (int s = 0; s < kTableStages; ++s)
    if (run.steps[s] >= 0) f.steps[s] = plan.steps[run.steps[s]].dir;
  f.run = f.steps[kTableStages - 1];
  return f;
}

TablePlan MakeTablePlan(const TableSpec& spec, const TableOptions& options) {
  TablePlan plan;
  plan.spec = spec;
  plan.options = options;
  if (plan.options.seeds.empty()) plan.options.seeds = spec.seeds;
  if (plan.options.steps_dir.empty()) plan.options.steps_dir = options.out.parent_path() / "steps";
  const Config base = Config::FromFile(spec.base);
  Config shared = base;  // what every variant has in common, for naming the scene
  shared.ApplyOverrides(spec.overrides);
  shared.ApplyOverrides(options.overrides);
  const bool synthetic = options.scenes.empty() && shared.GetString("scene.path").empty();
  std::vector<std::pair<std::string, fs::path>> scenes;  // name, folder (empty: from the config)
  if (options.scenes.empty()) {
    scenes.emplace_back(synthetic ? "synthetic-" + shared.GetString("synth.preset")
                                  : fs::path(shared.GetString("scene.path")).filename().string(),
                        fs::path());
  } else {
    for (const fs::path& s : options.scenes) {
      if (!fs::is_directory(s)) throw Error(s, "--scenes: not a scene folder");
      scenes.emplace_back(fs::absolute(s).lexically_normal().filename().string(), fs::absolute(s));
    }
  }
  std::map<std::string, int> step_of_id;
  for (const auto& [scene_name, scene_dir] : scenes) {
    plan.scene_names.push_back(scene_name);
    for (int64_t seed : plan.options.seeds) {
      for (size_t v = 0; v < spec.variants.size(); ++v) {
        const TableVariant& variant = spec.variants[v];
        // Seeds vary the training (and the synthetic scene itself); a --set of them wins.
        std::vector<std::string> seed_sets;
        for (const char* key : {"stage1.seed", "stage2.seed", "stage3.seed"})
          seed_sets.push_back(std::string(key) + "=" + std::to_string(seed));
        if (synthetic) seed_sets.push_back("synth.seed=" + std::to_string(seed));
        Config config = base;
        config.ApplyOverrides(seed_sets);
        config.ApplyOverrides(spec.overrides);
        config.ApplyOverrides(variant.overrides);
        config.ApplyOverrides(options.overrides);

        TableRun run;
        run.scene = scene_name;
        run.seed = seed;
        run.variant = static_cast<int>(v);
        int parent = -1;
        for (int s = 0; s < kTableStages; ++s) {
          const TableStage stage = static_cast<TableStage>(s);
          // The step's identity: the scene, and every key of its sections; its commands carry
          // the keys that differ from the base config.
          std::string identity = "scene " + scene_dir.string() + "\n";
          std::vector<std::string> sets;
          for (const std::string& section : StageSections(stage))
            for (const std::string& key : config.schema().KeysUnder(section)) {
              identity += key + ": " + config.GetYaml(key) + "\n";
              if (config.GetYaml(key) != base.GetYaml(key))
                sets.push_back(key + "=" + config.GetYaml(key));
            }
          if (stage == TableStage::kEval)
            for (const std::string& p : spec.protocols) identity += "protocol " + p + "\n";
          const std::string id = std::string(TableStageName(stage)) + "-" + Hex8(Fnv1a(identity));
          const auto found = step_of_id.find(scene_name + "/" + id);
          if (found != step_of_id.end()) {
            run.steps[s] = parent = found->second;
            continue;
          }
          TableStep step;
          step.id = id;
          step.stage = stage;
          step.dir = plan.options.steps_dir / Slug(scene_name) / id;
          step.parent = parent;
          step.label = scene_name + ", seed " + std::to_string(seed) + ", " + variant.name;
          auto with_sets = [&](std::vector<std::string> args) {
            for (const std::string& kv : sets) {
              args.push_back("--set");
              args.push_back(kv);
            }
            return args;
          };
          const std::string dir = step.dir.string();
          switch (stage) {
            case TableStage::kStage1: {
              std::vector<std::string> args{
                  "train",    "--stage",          "1",          "--out", dir,
                  "--config", spec.base.string(), "--overwrite"};
              if (!scene_dir.empty()) {
                args.push_back("--data");
                args.push_back(scene_dir.string());
              }
              step.commands.push_back(with_sets(args));
              break;
            }
            case TableStage::kStage2:
            case TableStage::kStage3:
              step.commands.push_back(
                  with_sets({"train", "--stage", std::to_string(s + 1), "--out", dir}));
              break;
            case TableStage::kEval:
              for (const std::string& p : spec.protocols)
                step.commands.push_back(with_sets({"eval", "--run", dir, "--protocol", p}));
              break;
          }
          plan.steps.push_back(std::move(step));
          parent = static_cast<int>(plan.steps.size()) - 1;
          step_of_id[scene_name + "/" + id] = parent;
          run.steps[s] = parent;
        }
        plan.runs.push_back(run);
      }
    }
  }
  return plan;
}

}  // namespace sg::sweep
