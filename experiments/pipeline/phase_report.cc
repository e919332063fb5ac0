#include "experiments/pipeline/phase_report.h"

#include <sys/resource.h>

#include <algorithm>

namespace sg {

nlohmann::json PhaseMetrics(const PhaseProfile& phases, int64_t steps) {
  nlohmann::json j{{"steps", steps}};
  if (steps <= 0) return j;
  j["total"] = phases.TotalMilliseconds() / steps;
  for (const PhaseProfile::Phase& p : phases.phases()) j[p.name] = p.milliseconds / steps;
  return j;
}

void AddPhaseTable(const PhaseProfile& phases, int64_t steps, Document* doc) {
  if (steps <= 0 || phases.phases().empty()) return;
  std::vector<PhaseProfile::Phase> sorted = phases.phases();
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const auto& a, const auto& b) { return a.milliseconds > b.milliseconds; });
  const double total = phases.TotalMilliseconds();
  std::vector<Document::Row> rows;
  for (const PhaseProfile::Phase& p : sorted)
    rows.push_back({p.name, Fixed(p.milliseconds / steps, 2),
                    Fixed(total > 0 ? 100.0 * p.milliseconds / total : 0.0, 1)});
  rows.push_back({"**step**", Fixed(total / steps, 2), "100.0"});
  doc->Heading("Time per step");
  doc->Text("Wall time of the " + std::to_string(steps) +
            " steps of this run by phase, in milliseconds per step (nested phases are not "
            "counted in the phase around them).");
  doc->Table({"phase", "ms / step", "%"}, rows);
}

double PeakResidentMb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;  // kilobytes on Linux
}

}  // namespace sg
