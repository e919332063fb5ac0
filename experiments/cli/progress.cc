#include "experiments/cli/progress.h"

#include <unistd.h>

#include <cstdio>

namespace sg::cli {

void Progress::Update(int done, int total, const std::string& detail) {
  const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
  const double rate = elapsed > 0 ? done / elapsed : 0;
  const double eta = rate > 0 ? (total - done) / rate : 0;
  const bool tty = ::isatty(::fileno(stderr));
  std::fprintf(stderr, "%s%s %d/%d [%.1f/s, ETA %.0fs]%s%s%s", tty ? "\r" : "", stage_.c_str(),
               done, total, rate, eta, detail.empty() ? "" : " ", detail.c_str(),
               tty && done < total ? "" : "\n");
  std::fflush(stderr);
}

}  // namespace sg::cli
