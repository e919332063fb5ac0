#include "experiments/sweep/table_spec.h"

#include <yaml-cpp/yaml.h>

#include <set>

#include "core/config/config.h"
#include "core/error.h"
#include "experiments/sweep/metrics.h"

namespace fs = std::filesystem;

namespace sg::sweep {
namespace {

class Reader {
 public:
  explicit Reader(const fs::path& file) : file_(file.string()) {}

  std::string At(const YAML::Node& n) const {
    return n.Mark().line >= 0 ? file_ + ":" + std::to_string(n.Mark().line + 1) : file_;
  }
  [[noreturn]] void Fail(const YAML::Node& n, const std::string& what) const {
    throw Error(At(n), what);
  }

  void CheckKeys(const YAML::Node& map, const std::set<std::string>& allowed,
                 const std::string& what) const {
    if (!map.IsMap()) Fail(map, what + " must be a map");
    for (const auto& kv : map) {
      const std::string key = kv.first.as<std::string>();
      if (!allowed.count(key)) {
        std::string names;
        for (const std::string& a : allowed) names += (names.empty() ? "" : ", ") + a;
        Fail(kv.first, "unknown key '" + key + "' in " + what + " (valid: " + names + ")");
      }
    }
  }
  std::string Scalar(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) Fail(n, key + " must be a single value");
    return n.as<std::string>();
  }
  std::vector<std::string> Strings(const YAML::Node& n, const std::string& key) const {
    if (!n.IsSequence()) Fail(n, key + " must be a list");
    std::vector<std::string> out;
    for (const YAML::Node& e : n) out.push_back(Scalar(e, key));
    return out;
  }
  // A {config.key: value} map as "key=value" overrides; values keep their YAML form (lists too).
  std::vector<std::string> Overrides(const YAML::Node& n, const std::string& key) const {
    if (!n.IsMap()) Fail(n, key + " must be a map of config keys to values");
    std::vector<std::string> out;
    for (const auto& kv : n) {
      YAML::Emitter e;
      e << YAML::Flow << kv.second;
      out.push_back(kv.first.as<std::string>() + "=" + e.c_str());
    }
    return out;
  }
  double Number(const YAML::Node& n, const std::string& key) const {
    try {
      return n.as<double>();
    } catch (const YAML::Exception&) {
      Fail(n, key + " must be a number");
    }
  }

 private:
  std::string file_;
};

}  // namespace

TableSpec ReadTableSpec(const fs::path& file, const fs::path& config_dir) {
  if (!fs::exists(file)) throw Error(file, "not found");
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {
    throw Error(file, "invalid YAML: " + e.msg + " (line " + std::to_string(e.mark.line + 1) + ")");
  }
  const Reader r(file);
  if (!root.IsMap()) throw Error(file, "a table file is a map (title, base, variants, ...)");
  r.CheckKeys(root,
              {"title", "description", "paper_source", "base", "set", "seeds", "protocols",
               "metrics", "per_run", "variants", "plots"},
              "the table");
  TableSpec spec;
  spec.file = file;
  spec.name = file.stem().string();
  if (root["title"]) spec.title = r.Scalar(root["title"], "title");
  if (root["description"]) spec.description = r.Scalar(root["description"], "description");
  if (root["paper_source"]) spec.paper_source = r.Scalar(root["paper_source"], "paper_source");
  const std::string base = root["base"] ? r.Scalar(root["base"], "base") : "default";
  spec.base = base.find('/') == std::string::npos && fs::path(base).extension() != ".yaml"
                  ? config_dir / (base + ".yaml")
                  : file.parent_path() / base;
  if (!fs::exists(spec.base)) throw Error(file, "base config " + spec.base.string() + " not found");
  spec.base = fs::absolute(spec.base).lexically_normal();
  if (root["set"]) spec.overrides = r.Overrides(root["set"], "set");
  if (root["seeds"]) {
    spec.seeds.clear();
    if (!root["seeds"].IsSequence() || root["seeds"].size() == 0)
      r.Fail(root["seeds"], "seeds must be a non-empty list");
    for (const YAML::Node& s : root["seeds"]) {
      const double v = r.Number(s, "seeds");
      if (v < 0 || v != static_cast<double>(static_cast<int64_t>(v)))
        r.Fail(s, "seeds must be non-negative integers");
      spec.seeds.push_back(static_cast<int64_t>(v));
    }
  }
  if (root["protocols"]) {
    spec.protocols = r.Strings(root["protocols"], "protocols");
    for (const std::string& p : spec.protocols)
      if (p != "lerf-ovs" && p != "semantic" && p != "scannet" && p != "scannet-3d")
        r.Fail(root["protocols"],
               "unknown protocol '" + p + "' (valid: lerf-ovs, semantic, scannet, scannet-3d)");
  }
  if (!root["metrics"]) throw Error(file, "metrics: missing (the columns of the table)");
  spec.metrics = r.Strings(root["metrics"], "metrics");
  for (const std::string& m : spec.metrics) ResolveMetric(m, r.At(root["metrics"]));
  if (spec.metrics.empty()) r.Fail(root["metrics"], "metrics: the list is empty");
  spec.per_run = root["per_run"] ? r.Strings(root["per_run"], "per_run")
                                 : std::vector<std::string>{spec.metrics[0]};
  for (const std::string& m : spec.per_run)
    if (std::find(spec.metrics.begin(), spec.metrics.end(), m) == spec.metrics.end())
      r.Fail(root["per_run"], "per_run: '" + m + "' is not among the table's metrics");

  if (!root["variants"] || !root["variants"].IsSequence() || root["variants"].size() == 0)
    throw Error(file, "variants: missing or empty (the rows of the table)");
  const Config base_config = Config::FromFile(spec.base);
  std::set<std::string> names;
  for (const YAML::Node& v : root["variants"]) {
    r.CheckKeys(v, {"name", "set", "paper"}, "a variant");
    TableVariant variant;
    if (!v["name"]) r.Fail(v, "a variant needs a name");
    variant.name = r.Scalar(v["name"], "name");
    if (!names.insert(variant.name).second)
      r.Fail(v["name"], "variant '" + variant.name + "' appears twice");
    if (v["set"]) variant.overrides = r.Overrides(v["set"], "set");
    if (v["paper"]) {
      if (!v["paper"].IsMap()) r.Fail(v["paper"], "paper must map metrics to the paper's numbers");
      for (const auto& kv : v["paper"]) {
        const std::string metric = kv.first.as<std::string>();
        if (std::find(spec.metrics.begin(), spec.metrics.end(), metric) == spec.metrics.end())
          r.Fail(kv.first,
                 "paper number for '" + metric + "', which is not among the table's metrics");
        variant.paper[metric] = r.Number(kv.second, "paper." + metric);
      }
    }
    // The overrides must make a valid config now, not after hours of earlier variants.
    Config config = base_config;
    const std::string where = r.At(v["set"] ? v["set"] : v) + ": variant '" + variant.name + "'";
    for (const std::vector<std::string>* list : {&spec.overrides, &variant.overrides})
      for (const std::string& kv : *list) {
        const size_t eq = kv.find('=');
        config.Set(kv.substr(0, eq), kv.substr(eq + 1), where);
      }
    spec.variants.push_back(std::move(variant));
  }
  if (root["plots"]) {
    if (!root["plots"].IsSequence()) r.Fail(root["plots"], "plots must be a list");
    for (const YAML::Node& p : root["plots"]) {
      r.CheckKeys(p, {"x", "y", "file", "variants", "log_x"}, "a plot");
      TablePlot plot;
      if (!p["x"] || !p["y"]) r.Fail(p, "a plot needs x (a config key) and y (a metric)");
      plot.x = r.Scalar(p["x"], "x");
      plot.y = r.Scalar(p["y"], "y");
      if (!base_config.schema().Find(plot.x))
        r.Fail(p["x"], "x: unknown config key '" + plot.x + "'");
      if (std::find(spec.metrics.begin(), spec.metrics.end(), plot.y) == spec.metrics.end())
        r.Fail(p["y"], "y: '" + plot.y + "' is not among the table's metrics");
      plot.file = p["file"] ? r.Scalar(p["file"], "file") : plot.y + "_vs_" + plot.x + ".png";
      if (p["log_x"]) plot.log_x = p["log_x"].as<bool>();
      if (p["variants"]) plot.variants = r.Strings(p["variants"], "variants");
      for (const std::string& v : plot.variants)
        if (!names.count(v))
          r.Fail(p["variants"], "plot variant '" + v + "' is not a variant of the table");
      spec.plots.push_back(plot);
    }
  }
  return spec;
}

}  // namespace sg::sweep
