// Phases add their own time only: a nested phase is taken out of the one around it, and without
// an active profile nothing is recorded.
#include "core/phase_profile.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

namespace sg {
namespace {

void Sleep(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

TEST(PhaseProfile, NestedPhasesAreExclusive) {
  PhaseProfile profile;
  {
    const ActivePhaseProfile active(&profile);
    for (int k = 0; k < 2; ++k) {
      ScopedPhase outer("outer");
      Sleep(5);
      {
        ScopedPhase inner("inner");
        Sleep(30);
      }
      ScopedPhase stopped("stopped early");
      stopped.Stop();
      Sleep(5);
    }
  }
  {
    ScopedPhase ignored("no profile");  // nothing is active any more
    Sleep(1);
  }
  ASSERT_EQ(profile.phases().size(), 3u);
  EXPECT_EQ(profile.phases()[0].name, "inner");  // in order of first completion
  EXPECT_EQ(profile.phases()[1].name, "stopped early");
  EXPECT_EQ(profile.phases()[2].name, "outer");
  EXPECT_EQ(profile.phases()[2].calls, 2);
  const double inner = profile.phases()[0].milliseconds, outer = profile.phases()[2].milliseconds;
  EXPECT_GE(inner, 60.0);
  EXPECT_GE(outer, 20.0);
  EXPECT_LT(outer, inner);  // 2 x 10 ms of its own against 2 x 30 nested: exclusive time
  EXPECT_NEAR(profile.TotalMilliseconds(), outer + inner + profile.phases()[1].milliseconds, 1e-9);
}

TEST(PhaseProfile, AnInnerProfileAddsItsPhasesToTheOuterOne) {
  PhaseProfile outer, inner;
  {
    const ActivePhaseProfile a(&outer);
    { ScopedPhase p("stage work"); }
    {
      const ActivePhaseProfile b(&inner);
      for (int k = 0; k < 3; ++k) ScopedPhase p("step");
    }
    { ScopedPhase p("stage work"); }
  }
  EXPECT_EQ(inner.Calls("step"), 3);
  EXPECT_EQ(inner.Calls("stage work"), 0);
  EXPECT_EQ(outer.Calls("step"), 3);
  EXPECT_EQ(outer.Calls("stage work"), 2);
}

}  // namespace
}  // namespace sg
