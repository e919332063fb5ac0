// Wall time per named phase of a training step (decode, rasterise, each loss, backward, Adam,
// growing), accumulated while a PhaseProfile is active, for the stage summaries and the scale
// benchmark. Phases are timed on the thread that orchestrates the step (the parallel loops run
// inside them). A phase nested in another is taken out of the outer one's time, so the phases
// add up to the wall time of what they cover. Without an active profile a ScopedPhase costs one
// pointer test.
#pragma once

#include <chrono>
#include <string>
#include <vector>

namespace sg {

class PhaseProfile {
 public:
  struct Phase {
    std::string name;
    double milliseconds = 0;
    int64_t calls = 0;
  };
  void Add(const char* name, double milliseconds, int64_t calls = 1);
  void Merge(const PhaseProfile& other);
  int64_t Calls(const std::string& name) const;  // 0 for a phase never timed
  // In order of first completion.
  const std::vector<Phase>& phases() const { return phases_; }
  double TotalMilliseconds() const;
  void Clear() { phases_.clear(); }

 private:
  std::vector<Phase> phases_;
};

// Makes `profile` the active one for its lifetime, then restores the previous one and adds the
// phases to it: a stage's profile holds those of the training loops it ran.
class ActivePhaseProfile {
 public:
  explicit ActivePhaseProfile(PhaseProfile* profile);
  ~ActivePhaseProfile();
  ActivePhaseProfile(const ActivePhaseProfile&) = delete;
  ActivePhaseProfile& operator=(const ActivePhaseProfile&) = delete;

 private:
  PhaseProfile* previous_;
};

// Adds the time from construction to destruction (or Stop), less that of the phases nested in it,
// to the active profile under `name` (kept by pointer until then: a literal or a long-lived
// string).
class ScopedPhase {
 public:
  explicit ScopedPhase(const char* name);
  ~ScopedPhase() { Stop(); }
  void Stop();
  ScopedPhase(const ScopedPhase&) = delete;
  ScopedPhase& operator=(const ScopedPhase&) = delete;

 private:
  const char* name_;
  PhaseProfile* profile_;
  ScopedPhase* outer_ = nullptr;
  double nested_ms_ = 0;  // time of the phases nested in this one
  std::chrono::steady_clock::time_point start_;
};

}  // namespace sg
