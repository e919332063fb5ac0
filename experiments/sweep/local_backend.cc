#include "experiments/sweep/local_backend.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "core/io/file.h"

namespace fs = std::filesystem;

namespace sg::sweep {
namespace {

// The step starts from its parent's outputs: checkpoints hard-linked into a folder of its own (it
// adds its checkpoint beside them), the run's config copied, every other output symlinked
// (relatively: step folders are siblings, so links survive moving the table folder).
void LinkParent(const fs::path& parent, const fs::path& dir) {
  for (const fs::directory_entry& e : fs::directory_iterator(parent)) {
    const std::string name = e.path().filename().string();
    if (name == "step.json" || name == "log.txt") continue;
    const fs::path to = dir / name;
    if (name == "checkpoints" && e.is_directory() && !e.is_symlink()) {
      fs::create_directory(to);
      for (const fs::directory_entry& c : fs::directory_iterator(e.path())) {
        std::error_code ec;
        fs::create_hard_link(c.path(), to / c.path().filename(), ec);
        if (ec) fs::copy_file(c.path(), to / c.path().filename());
      }
    } else if (name == "config.yaml") {
      fs::copy_file(e.path(), to);
    } else if (e.is_symlink()) {
      fs::copy_symlink(e.path(), to);
    } else {
      fs::create_directory_symlink(fs::path("..") / parent.filename() / name, to);
    }
  }
}

struct ChildResult {
  int exit_code = -1;
  double max_rss_mb = 0;
};

ChildResult RunChild(const fs::path& executable, const std::vector<std::string>& args,
                     const fs::path& log) {
  std::vector<std::string> argv{executable.string()};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> cargv;
  for (std::string& a : argv) cargv.push_back(a.data());
  cargv.push_back(nullptr);
  {
    std::ofstream out(log, std::ios::app);
    out << "$ supergseg";
    for (const std::string& a : args) out << " " << a;
    out << "\n";
  }
  std::cout.flush();
  const pid_t pid = fork();
  if (pid < 0) throw Error("table", "could not start a child process");
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_APPEND | O_CREAT, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    execv(cargv[0], cargv.data());
    _exit(127);
  }
  int status = 0;
  struct rusage usage {};
  while (wait4(pid, &status, 0, &usage) < 0 && errno == EINTR) {
  }
  ChildResult r;
  r.exit_code =
      WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  r.max_rss_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;  // Linux reports kilobytes
  return r;
}

std::string LastErrorLine(const fs::path& log) {
  std::ifstream in(log);
  std::string line, last, error;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    last = line;
    if (line.rfind("error:", 0) == 0) error = line;
  }
  return error.empty() ? last : error;
}

std::string FormatSeconds(double s) {
  std::ostringstream o;
  if (s < 120)
    o << static_cast<int>(s) << "s";
  else if (s < 7200)
    o << static_cast<int>(s / 60) << "m" << std::setw(2) << std::setfill('0')
      << static_cast<int>(s) % 60 << "s";
  else
    o << static_cast<int>(s / 3600) << "h" << std::setw(2) << std::setfill('0')
      << static_cast<int>(s / 60) % 60 << "m";
  return o.str();
}

// Held while a step runs, so that two tables sharing a step never run it at the same time: the
// second waits and then finds it done.
class StepLock {
 public:
  explicit StepLock(const fs::path& dir) {
    fs::create_directories(dir.parent_path());
    const fs::path path = dir.string() + ".lock";
    fd_ = open(path.c_str(), O_CREAT | O_RDWR, 0644);
    if (fd_ < 0) throw Error(path, "cannot create the step's lock file");
    while (flock(fd_, LOCK_EX) < 0 && errno == EINTR) {
    }
  }
  ~StepLock() {
    flock(fd_, LOCK_UN);
    close(fd_);
  }
  StepLock(const StepLock&) = delete;
  StepLock& operator=(const StepLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace

bool StepDone(const TableStep& step) { return fs::exists(step.dir / "step.json"); }

void RunStep(const TablePlan& plan, int index, const fs::path& executable) {
  const TableStep& step = plan.steps[index];
  if (step.parent >= 0 && !StepDone(plan.steps[step.parent]))
    throw Error(step.id, "its parent step " + plan.steps[step.parent].id + " has not finished");
  // Whatever an unfinished attempt left is discarded.
  fs::remove_all(step.dir);
  fs::create_directories(step.dir);
  if (step.parent >= 0) LinkParent(plan.steps[step.parent].dir, step.dir);
  const fs::path log = step.dir / "log.txt";
  const auto start = std::chrono::steady_clock::now();
  double max_rss_mb = 0;
  nlohmann::json commands = nlohmann::json::array();
  for (const std::vector<std::string>& args : step.commands) {
    const ChildResult r = RunChild(executable, args, log);
    if (r.exit_code != 0)
      throw Error(step.id, "failed (exit " + std::to_string(r.exit_code) +
                               "): " + LastErrorLine(log) + " (log: " + log.string() + ")");
    max_rss_mb = std::max(max_rss_mb, r.max_rss_mb);
    commands.push_back(args);
  }
  const nlohmann::json record{
      {"id", step.id},
      {"stage", TableStageName(step.stage)},
      {"label", step.label},
      {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()},
      {"max_rss_mb", max_rss_mb},
      {"commands", commands}};
  WriteFileAtomic(step.dir / "step.json", record.dump(2) + "\n");
}

bool RunStepOnce(const TablePlan& plan, int index, const fs::path& executable) {
  const TableStep& step = plan.steps[index];
  if (StepDone(step)) return false;
  const StepLock lock(step.dir);
  if (StepDone(step)) return false;
  RunStep(plan, index, executable);
  return true;
}

void RunTableLocally(const TablePlan& plan, const fs::path& executable) {
  std::vector<int> todo;
  for (size_t i = 0; i < plan.steps.size(); ++i)
    if (!StepDone(plan.steps[i])) todo.push_back(static_cast<int>(i));
  const size_t total = plan.steps.size(), done_before = total - todo.size();
  if (done_before > 0)
    std::cout << "table: " << done_before << " of " << total << " steps already done\n";
  const auto start = std::chrono::steady_clock::now();
  for (size_t k = 0; k < todo.size(); ++k) {
    const TableStep& step = plan.steps[todo[k]];
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cout << "[table " << done_before + k + 1 << "/" << total;
    if (k > 0)
      std::cout << ", ETA " << FormatSeconds(elapsed / double(k) * double(todo.size() - k));
    std::cout << "] " << step.id << " (" << step.label << ")" << std::endl;
    if (!RunStepOnce(plan, todo[k], executable)) {
      std::cout << "  done meanwhile by another run" << std::endl;
      continue;
    }
    const nlohmann::json record = nlohmann::json::parse(ReadFileBytes(step.dir / "step.json"));
    std::cout << std::fixed << std::setprecision(1) << "  done in "
              << record["seconds"].get<double>() << " s, peak "
              << record["max_rss_mb"].get<double>() << " MB" << std::endl;
  }
}

}  // namespace sg::sweep
