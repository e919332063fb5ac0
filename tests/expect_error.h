// Error-path assertions shared by the tests.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "core/error.h"

namespace sg::testing {

// Runs `fn`, which must throw an sg::Error whose message contains every fragment (typically the
// file or key it names, and the reason).
template <typename... Fragments>
void ExpectError(const std::function<void()>& fn, const Fragments&... fragments) {
  const std::string expected[] = {std::string(fragments)...};
  try {
    fn();
    std::string list;
    for (const std::string& f : expected) list += " '" + f + "'";
    ADD_FAILURE() << "no error; expected one containing" << list;
  } catch (const Error& e) {
    for (const std::string& f : expected)
      EXPECT_NE(std::string(e.what()).find(f), std::string::npos)
          << "'" << f << "' not in: " << e.what();
  }
}

}  // namespace sg::testing
