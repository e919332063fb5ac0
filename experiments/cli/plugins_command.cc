#include <iostream>

#include "clustering/clustering_method.h"
#include "core/synthetic/scene_layout.h"
#include "experiments/cli/command.h"
#include "experiments/language/language_method.h"
#include "losses/plugins/loss_registry.h"

namespace sg::cli {
namespace {

template <typename R>
void List(const R& registry, const std::string& title, const std::string& config_key) {
  std::cout << title << " (" << config_key << "):\n";
  for (const auto& e : registry.entries()) {
    std::string name = e.name;
    name.resize(26, ' ');
    std::cout << "  " << name << e.description << "\n";
  }
}

}  // namespace

int RunPlugins(const Invocation&) {
  List(Losses(), "losses", "stage1.losses");
  List(ClusteringMethods(), "clustering methods", "stage2.clustering");
  List(LanguageMethods(), "language methods", "stage3.method");
  List(synthetic::Presets(), "scene presets", "--preset");
  return 0;
}

}  // namespace sg::cli
