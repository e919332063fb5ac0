// The Slurm backend of `supergseg table` on a real one-node Slurm started on localhost
// (tests/experiments/sweep/slurm_cluster.sh): its merged table equals the local backend's, and
// after a task is killed mid-run, --resume completes the table. Skipped, visibly, only when Slurm
// cannot be started here, and then failed instead when CI=true (CI installs Slurm).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "core/io/file.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

std::string Shell(const std::string& command, int* exit_code = nullptr) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  std::string out;
  char buf[512];
  while (pipe && fgets(buf, sizeof(buf), pipe)) out += buf;
  const int status = pipe ? pclose(pipe) : -1;
  if (exit_code) *exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

// Stage 1 long enough (a few seconds) to be killed while it runs.
const char kTable[] = R"(title: slurm tiny
base: default
set: {synth.preset: tiny, stage1.iterations: 300, stage2.iterations: 10, stage2.num_superg: 30,
      stage3.iterations: 20, stage3.init_iterations: 5}
metrics: [selection_miou, semantic_miou, superg, "stage3/metrics.json:loss"]
variants:
  - name: registration
    set: {stage3.method: registration}
  - name: learned
)";

class SlurmTable : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(testing::MakeTempDir("slurm"));
    int code = 0;
    const std::string script =
        (testing::SourceDir() / "tests" / "experiments" / "sweep" / "slurm_cluster.sh").string();
    std::string out = Shell("'" + script + "' start " + Q(*root_ / "cluster"), &code);
    while (!out.empty() && out.back() == '\n') out.pop_back();
    if (code != 0) {
      skip_ = new std::string(out);
      return;
    }
    setenv("SLURM_CONF", out.substr(out.rfind('\n') + 1).c_str(), 1);
  }
  static void TearDownTestSuite() {
    const std::string script =
        (testing::SourceDir() / "tests" / "experiments" / "sweep" / "slurm_cluster.sh").string();
    Shell("'" + script + "' stop " + Q(*root_ / "cluster"));
    fs::remove_all(*root_);
    delete root_;
    delete skip_;
    skip_ = nullptr;
  }
  void SetUp() override {
    if (!skip_) return;
    // CI installs Slurm with the build script: there, not testing the backend is a failure.
    const char* ci = std::getenv("CI");
    if (ci && std::string(ci) == "true")
      FAIL() << "CI=true but Slurm could not be started: " << *skip_;
    GTEST_SKIP() << "Slurm could not be started on this machine, so the Slurm backend is not "
                    "tested: "
                 << *skip_;
  }
  static fs::path Table() {
    const fs::path file = *root_ / "slurm_tiny.yaml";
    if (!fs::exists(file)) std::ofstream(file) << kTable;
    return file;
  }
  // `supergseg table` with the given output folder; each folder has its own steps folder beside
  // it, so nothing is shared between the runs compared.
  static std::string TableCommand(const fs::path& out, const std::string& extra) {
    return "'" + testing::CliPath().string() + "' table " + Q(Table()) + " --out " + Q(out) + " " +
           extra;
  }
  static std::vector<std::string> Jobs(const fs::path& out) {
    const nlohmann::json s =
        nlohmann::json::parse(ReadFileBytes(out / "slurm" / "submission.json"));
    std::vector<std::string> jobs;
    for (const auto& a : s["arrays"]) jobs.push_back(a["job"].get<std::string>());
    jobs.push_back(s["merge"].get<std::string>());
    return jobs;
  }
  static bool WaitForJobs(const std::vector<std::string>& jobs, int seconds) {
    std::string list;
    for (const std::string& j : jobs) list += (list.empty() ? "" : ",") + j;
    for (int t = 0; t < seconds; ++t) {
      if (Shell("squeue -h -j " + list + " -o %i").empty()) return true;
      std::this_thread::sleep_for(std::chrono::seconds(1));
    }
    return false;
  }
  static fs::path* root_;
  static std::string* skip_;
};
fs::path* SlurmTable::root_ = nullptr;
std::string* SlurmTable::skip_ = nullptr;

TEST_F(SlurmTable, MergedTableEqualsTheLocalOneAndResumeCompletesAKilledTable) {
  int code = 0;
  const std::string local = Shell(TableCommand(*root_ / "local" / "table", ""), &code);
  ASSERT_EQ(code, 0) << local;
  const std::string expected = ReadFileBytes(*root_ / "local" / "table" / "table.csv");

  // Submitted as job arrays, merged by the final job.
  const fs::path out = *root_ / "slurm" / "table";
  const std::string submitted = Shell(TableCommand(out, "--backend slurm --cpus 2"), &code);
  ASSERT_EQ(code, 0) << submitted;
  ASSERT_TRUE(WaitForJobs(Jobs(out), 300)) << "the jobs did not finish in 5 minutes";
  ASSERT_TRUE(fs::exists(out / "table.csv")) << ReadFileBytes(out / "slurm" / "submission.json");
  EXPECT_EQ(ReadFileBytes(out / "table.csv"), expected);

  // Killed while its stage-1 task runs: the later arrays are cancelled, the merge writes a
  // partial table, and --resume submits what is missing and completes it.
  const fs::path killed = *root_ / "killed" / "table";
  ASSERT_EQ((Shell(TableCommand(killed, "--backend slurm --cpus 2"), &code), code), 0);
  const std::vector<std::string> jobs = Jobs(killed);
  bool running = false;
  for (int t = 0; t < 120 && !running; ++t) {
    running = Shell("squeue -h -j " + jobs[0] + " -o %T").find("RUNNING") != std::string::npos;
    if (!running) std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  ASSERT_TRUE(running) << "the stage-1 task never ran";
  std::this_thread::sleep_for(std::chrono::seconds(1));
  Shell("scancel --signal=KILL " + jobs[0]);
  ASSERT_TRUE(WaitForJobs(jobs, 300));
  EXPECT_NE(ReadFileBytes(killed / "table.md").find("runs have not finished"), std::string::npos);
  const std::string resumed =
      Shell(TableCommand(killed, "--backend slurm --cpus 2 --resume"), &code);
  ASSERT_EQ(code, 0) << resumed;
  ASSERT_TRUE(WaitForJobs(Jobs(killed), 300));
  EXPECT_EQ(ReadFileBytes(killed / "table.csv"), expected);
}

}  // namespace
}  // namespace sg
