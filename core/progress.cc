#include "core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace sg {
namespace {

std::string Duration(double seconds) {
  char buffer[32];
  const long s = static_cast<long>(seconds + 0.5);
  if (s >= 3600)
    std::snprintf(buffer, sizeof(buffer), "%ldh%02ldm", s / 3600, (s / 60) % 60);
  else if (s >= 60)
    std::snprintf(buffer, sizeof(buffer), "%ldm%02lds", s / 60, s % 60);
  else
    std::snprintf(buffer, sizeof(buffer), "%lds", s);
  return buffer;
}

}  // namespace

void Progress::Update(int done, int total, const std::string& detail) {
  const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
  const double rate = elapsed > 0 ? (done - already_done_) / elapsed : 0;
  const double eta = rate > 0 ? (total - done) / rate : 0;
  const bool tty = ::isatty(::fileno(stderr));
  const auto now = Clock::now();
  if (!tty && done < total && now - last_line_ < std::chrono::seconds(5)) return;
  last_line_ = now;
  std::fprintf(stderr, "%s%s %d/%d [%.1f/s, ETA %s]%s%s%s", tty ? "\r" : "", stage_.c_str(), done,
               total, rate, Duration(eta).c_str(), detail.empty() ? "" : " ", detail.c_str(),
               tty && done < total ? "\033[K" : "\n");
  std::fflush(stderr);
}

}  // namespace sg
