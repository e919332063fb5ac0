#include "core/phase_profile.h"

namespace sg {
namespace {

// One profile per thread: a step is orchestrated by one thread, and benchmarks on other threads
// (or other stages) do not mix into it.
thread_local PhaseProfile* active = nullptr;
thread_local ScopedPhase* innermost = nullptr;

}  // namespace

void PhaseProfile::Add(const char* name, double milliseconds, int64_t calls) {
  for (Phase& p : phases_)
    if (p.name == name) {
      p.milliseconds += milliseconds;
      p.calls += calls;
      return;
    }
  phases_.push_back({name, milliseconds, calls});
}

void PhaseProfile::Merge(const PhaseProfile& other) {
  for (const Phase& p : other.phases_) Add(p.name.c_str(), p.milliseconds, p.calls);
}

int64_t PhaseProfile::Calls(const std::string& name) const {
  for (const Phase& p : phases_)
    if (p.name == name) return p.calls;
  return 0;
}

double PhaseProfile::TotalMilliseconds() const {
  double total = 0;
  for (const Phase& p : phases_) total += p.milliseconds;
  return total;
}

ActivePhaseProfile::ActivePhaseProfile(PhaseProfile* profile) : previous_(active) {
  active = profile;
}

ActivePhaseProfile::~ActivePhaseProfile() {
  if (previous_ && active) previous_->Merge(*active);
  active = previous_;
}

ScopedPhase::ScopedPhase(const char* name) : name_(name), profile_(active) {
  if (!profile_) return;
  outer_ = innermost;
  innermost = this;
  start_ = std::chrono::steady_clock::now();
}

void ScopedPhase::Stop() {
  if (!profile_) return;
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  profile_->Add(name_, ms - nested_ms_);
  if (outer_) outer_->nested_ms_ += ms;
  // Phases end in reverse order of their start (scopes); an early Stop of an outer one leaves
  // the chain to its own outer.
  if (innermost == this) innermost = outer_;
  profile_ = nullptr;
}

}  // namespace sg
