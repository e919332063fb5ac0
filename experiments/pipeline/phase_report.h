// What a stage costs: the phase times of its training steps (core/phase_profile.h) as
// metrics.json entries and as a Markdown table of its summary (milliseconds per step and share of
// the step), and the process's peak memory.
#pragma once

#include <nlohmann/json.hpp>

#include "core/phase_profile.h"
#include "experiments/pipeline/document.h"

namespace sg {

// {"steps": n, "total": ms per step, "<phase>": ms per step, ...}; the checkpoints' time is
// divided by the steps too, as it is spent once every so many of them.
nlohmann::json PhaseMetrics(const PhaseProfile& phases, int64_t steps);

// A "time per step" section, phases by decreasing time; nothing when no step was profiled.
void AddPhaseTable(const PhaseProfile& phases, int64_t steps, Document* doc);

// Peak resident memory of this process so far (MB).
double PeakResidentMb();

}  // namespace sg
