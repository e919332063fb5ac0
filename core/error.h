// The one error type of the project: every reader and validator throws it with the place (a file, a
// config key or a command-line option) and the reason, so the CLI can print one clear line.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

namespace sg {

class Error : public std::runtime_error {
 public:
  Error(const std::string& where, const std::string& reason)
      : std::runtime_error(where.empty() ? reason : where + ": " + reason),
        where_(where),
        reason_(reason) {}
  Error(const char* where, const std::string& reason) : Error(std::string(where), reason) {}
  Error(const std::filesystem::path& where, const std::string& reason)
      : Error(where.string(), reason) {}

  const std::string& where() const { return where_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string where_;
  std::string reason_;
};

// A training step whose loss or gradient is not finite: DivergenceGuard rolls back on it, other
// code treats it as any Error.
class NonFiniteError : public Error {
 public:
  using Error::Error;
};

}  // namespace sg
