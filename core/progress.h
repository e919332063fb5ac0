// A one-line progress report (stage, count, rate, ETA and any detail such as the loss), rewritten
// in place on a terminal; elsewhere (logs, CI) one line at most every few seconds, and the last.
#pragma once

#include <chrono>
#include <string>

namespace sg {

class Progress {
 public:
  // `already_done`: the count a resumed job starts from, left out of its rate.
  explicit Progress(std::string stage, int already_done = 0)
      : stage_(std::move(stage)), already_done_(already_done), start_(Clock::now()) {}
  // Prints "<stage> 12/48 [3.1/s, ETA 11s] <detail>".
  void Update(int done, int total, const std::string& detail = "");

 private:
  using Clock = std::chrono::steady_clock;
  std::string stage_;
  int already_done_ = 0;
  Clock::time_point start_;
  Clock::time_point last_line_{};
};

}  // namespace sg
