// The bad-input suite: every subcommand fed missing, empty, truncated, wrong-typed, wrong-sized,
// NaN/Inf, negative-count and huge-count input. Each case must give a non-zero exit, one line on
// stderr naming the file or option, and leave the folder it would write into exactly as it was
// (no new, changed or removed files, no staging folder).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <map>

#include "core/io/file.h"
#include "core/io/npy.h"
#include "tests/cli_runner.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

using testing::Q;

// Every file under a folder with its size and content hash; symlinks by target.
std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  if (!fs::exists(dir)) return files;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator();
       ++it) {
    const std::string rel = fs::relative(it->path(), dir).string();
    if (it->is_symlink())
      files[rel] = "-> " + fs::read_symlink(it->path()).string();
    else if (it->is_regular_file())
      files[rel] = std::to_string(std::hash<std::string>()(ReadFileBytes(it->path())));
    else
      files[rel] = "dir";
  }
  return files;
}

struct Case {
  std::string name;
  std::string args;                    // supergseg arguments
  std::vector<std::string> fragments;  // the error line must contain each
  fs::path watch;                      // must be unchanged by the command
};

class BadInput : public ::testing::Test {
 protected:
  // A tiny scene and a run trained through all three stages, shared by the cases.
  static void SetUpTestSuite() {
    root_ = new fs::path(testing::MakeTempDir("bad-input"));
    Must("synth --preset tiny --seed 2 --out " + Q(Scene()));
    const std::string quick =
        " --set stage1.iterations=20 --set stage2.num_superg=20 --set stage2.iterations=5"
        " --set stage3.iterations=5 --set stage3.init_iterations=5";
    Must("train --stage 1 --data " + Q(Scene()) + " --out " + Q(Run()) + quick);
    Must("train --stage 2 --out " + Q(Run()) + quick);
    Must("train --stage 3 --out " + Q(Run()) + quick);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  static void Must(const std::string& args) {
    const testing::CliResult r = testing::RunCli(args, Io());
    ASSERT_EQ(r.exit_code, 0) << args << "\n" << r.err;
  }
  static fs::path Io() {  // the captured stdout and stderr
    fs::create_directories(*root_ / "io");
    return *root_ / "io";
  }
  static fs::path Scene() { return *root_ / "scene"; }
  static fs::path Run() { return *root_ / "run"; }
  // A private copy of the run or scene to damage.
  static fs::path Copy(const fs::path& from, const std::string& name) {
    const fs::path to = *root_ / "copies" / name;
    fs::remove_all(to);
    fs::create_directories(to.parent_path());
    fs::copy(from, to, fs::copy_options::recursive | fs::copy_options::copy_symlinks);
    return to;
  }
  static fs::path Write(const std::string& name, const std::string& bytes) {
    const fs::path f = *root_ / "inputs" / name;
    fs::create_directories(f.parent_path());
    std::ofstream(f, std::ios::binary) << bytes;
    return f;
  }
  static void Truncate(const fs::path& f) {
    const std::string bytes = ReadFileBytes(f);
    WriteFileAtomic(f, bytes.substr(0, bytes.size() / 2));
  }

  static void Check(const Case& c) {
    SCOPED_TRACE(c.name + ": supergseg " + c.args);
    const auto before = Snapshot(c.watch);
    const testing::CliResult r = testing::RunCli(c.args, Io());
    EXPECT_NE(r.exit_code, 0);
    std::string err = r.err;
    while (!err.empty() && err.back() == '\n') err.pop_back();
    EXPECT_FALSE(err.empty());
    EXPECT_EQ(err.find('\n'), std::string::npos) << "more than one line:\n" << r.err;
    for (const std::string& f : c.fragments)
      EXPECT_NE(err.find(f), std::string::npos) << "'" << f << "' not in: " << err;
    EXPECT_EQ(Snapshot(c.watch), before) << "the command changed " << c.watch;
  }

  static fs::path* root_;
};
fs::path* BadInput::root_ = nullptr;

TEST_F(BadInput, CommandsAndOptions) {
  // Commands that would create `out` must leave its parent folder as it is.
  const fs::path outs = *root_ / "work", out = outs / "out";
  fs::create_directories(outs / "full");
  std::ofstream(outs / "full" / "file") << "x";
  const std::vector<Case> cases = {
      {"unknown command", "frobnicate", {"frobnicate", "unknown command"}, outs},
      {"flag of another command",
       "synth --text hello --out " + Q(out),
       {"--text", "not an option"},
       outs},
      {"stray argument", "synth --out " + Q(out) + " extra", {"extra", "unexpected"}, outs},
      {"--set without a value", "config --set", {"--set"}, outs},
      {"synth without --out", "synth", {"--out"}, outs},
      {"unknown preset", "synth --preset nope --out " + Q(out), {"--preset", "nope", "tiny"}, outs},
      {"negative seed", "synth --seed -1 --out " + Q(out), {"--seed"}, outs},
      {"non-empty output folder", "synth --out " + Q(outs / "full"), {"full", "not empty"}, outs},
      {"misspelt key", "config --set stage1.lamda_ins=1", {"stage1.lamda_ins", "lambda_ins"}, outs},
      {"wrong type", "config --set stage2.num_superg=abc", {"stage2.num_superg"}, outs},
      {"no value", "config --set stage2.num_superg", {"stage2.num_superg"}, outs},
      {"negative count", "config --set stage2.num_superg=-5", {"stage2.num_superg"}, outs},
      {"huge count", "config --set stage2.num_superg=100000000000", {"stage2.num_superg"}, outs},
      {"negative iterations", "config --set stage1.iterations=-1", {"stage1.iterations"}, outs},
      {"NaN value", "config --set stage1.lambda_ins=.nan", {"stage1.lambda_ins"}, outs},
      {"infinite value", "config --set stage1.lambda_ins=.inf", {"stage1.lambda_ins"}, outs},
      {"out-of-range list element",
       "config --set scene.background=[2,0,0]",
       {"scene.background"},
       outs},
      {"wrong list size", "config --set scene.background=[1,1]", {"scene.background"}, outs},
      {"missing config file", "config --config " + Q(*root_ / "nope.yaml"), {"nope.yaml"}, outs},
      {"unknown key in a config file",
       "config --config " + Q(Write("unknown.yaml", "stage1:\n  bogus: 1\n")),
       {"unknown.yaml", "bogus"},
       outs},
      {"truncated config file",
       "config --config " + Q(Write("truncated.yaml", "stage1: {iterations: [1, 2")),
       {"truncated.yaml"},
       outs},
      {"wrong type in a config file",
       "config --config " + Q(Write("typed.yaml", "stage1:\n  iterations: many\n")),
       {"typed.yaml", "stage1.iterations"},
       outs},
      {"unknown clustering plugin",
       "demo --out " + Q(out) + " --set stage2.clustering=spectral",
       {"stage2.clustering", "spectral", "kmeans"},
       outs},
      {"unknown loss plugin",
       "demo --out " + Q(out) + " --set stage1.losses=[photometric,dice]",
       {"stage1.losses", "dice", "photometric"},
       outs},
      {"unknown language method",
       "train --stage 3 --out " + Q(Run()) + " --set stage3.method=clip",
       {"stage3.method", "clip", "registration"},
       Run()},
      {"demo with a missing config",
       "demo --out " + Q(out) + " --config " + Q(*root_ / "nope.yaml"),
       {"nope.yaml"},
       outs},
      {"stage 4",
       "train --stage 4 --data " + Q(Scene()) + " --out " + Q(out),
       {"--stage", "1, 2 or 3"},
       outs},
      {"stage 0",
       "train --stage 0 --data " + Q(Scene()) + " --out " + Q(out),
       {"--stage", "1, 2 or 3"},
       outs},
      {"stage 2 before stage 1",
       "train --stage 2 --out " + Q(out),
       {"stage1.ckpt", "missing"},
       outs},
      {"stage 3 before stage 2",
       "train --stage 3 --out " + Q(out),
       {"stage2.ckpt", "missing"},
       outs},
      {"zero registration prior",
       "train --stage 3 --out " + Q(Run()) +
           " --set stage3.method=registration --set stage3.registration_lambda=0",
       {"stage3.registration_lambda", "> 0"},
       Run()},
      {"resume without a checkpoint",
       "train --stage 1 --out " + Q(out) + " --resume",
       {"--resume"},
       outs},
      {"stage 2 resumed without an intermediate checkpoint",
       "train --stage 2 --out " + Q(Run()) + " --resume",
       {"--resume", "no intermediate stage-2 checkpoint"},
       Run()},
      {"stage 1 over a trained run",
       "train --stage 1 --data " + Q(Scene()) + " --out " + Q(Run()),
       {"--overwrite"},
       Run()},
      {"missing scene",
       "train --stage 1 --data " + Q(*root_ / "missing") + " --out " + Q(out),
       {"missing"},
       outs},
      {"a loss twice",
       "train --stage 1 --data " + Q(Scene()) + " --out " + Q(out) +
           " --set stage1.losses=[photometric,photometric]",
       {"stage1.losses", "twice"},
       outs},
      {"query without --text", "query --run " + Q(Run()), {"--text", "required"}, Run()},
      {"query of a folder that is no run",
       "query --run " + Q(out) + " --text mug",
       {"not a run folder"},
       outs},
      {"zero query size",
       "query --run " + Q(Run()) + " --text table --size 0x10",
       {"--size"},
       Run()},
      {"regrouping cosine above 1",
       "query --run " + Q(Run()) + " --text table --tau-hier 3",
       {"--tau-hier", "[-1, 1]"},
       Run()},
      {"relevance threshold above 1",
       "query --run " + Q(Run()) + " --text table --all-above 1.5",
       {"--all-above", "[0, 1]"},
       Run()},
      {"garbled query size",
       "query --run " + Q(Run()) + " --text table --size abc",
       {"--size"},
       Run()},
      {"huge query size",
       "query --run " + Q(Run()) + " --text table --size 20000x20000",
       {"--size"},
       Run()},
      {"missing text features",
       "query --run " + Q(Run()) + " --text table --text-features " + Q(*root_ / "none.json"),
       {"none.json"},
       Run()},
      {"truncated text features",
       "query --run " + Q(Run()) + " --text table --text-features " +
           Q(Write("cut.json", "{\"table\": [0.1, 0.2")),
       {"cut.json"},
       Run()},
      {"text features of the wrong size",
       "query --run " + Q(Run()) + " --text table --text-features " +
           Q(Write("small.json", "{\"table\": [0.1, 0.2, 0.3]}")),
       {"dimensions"},
       Run()},
      {"unknown protocol",
       "eval --run " + Q(Run()) + " --protocol coco",
       {"--protocol", "lerf-ovs, semantic, scannet or scannet-3d"},
       Run()},
      {"a ScanNet protocol on a scene that is not ScanNet's",
       "eval --run " + Q(Run()) + " --protocol scannet-3d",
       {"--protocol", "ScanNet scene"},
       Run()},
      {"eval of a folder that is no run", "eval --run " + Q(out), {"not a run folder"}, outs},
      {"click at a negative view",
       "click --run " + Q(Run()) + " --view -1 --pixel 5,5",
       {"--view"},
       Run()},
      {"click at a view that does not exist",
       "click --run " + Q(Run()) + " --view 999 --pixel 5,5",
       {"--view"},
       Run()},
      {"garbled pixel",
       "click --run " + Q(Run()) + " --view 0 --pixel abc",
       {"--pixel", "X,Y"},
       Run()},
      {"pixel outside the image",
       "click --run " + Q(Run()) + " --view 0 --pixel 100000,5",
       {"--pixel"},
       Run()},
      {"unknown click level",
       "click --run " + Q(Run()) + " --view 0 --pixel 5,5 --level whole",
       {"--level"},
       Run()},
      {"report without --run", "report", {"--run"}, outs},
      {"report of a folder that is no run",
       "report --run " + Q(*root_ / "inputs"),
       {"not a run folder"},
       outs},
      {"fit-gaussians without --data", "fit-gaussians --out " + Q(out), {"--data"}, outs},
      {"SH degree 4",
       "fit-gaussians --data " + Q(Scene()) + " --out " + Q(out) + " --set gaussians.sh_degree=4",
       {"gaussians.sh_degree"},
       outs},
      {"missing PLY",
       "render --data " + Q(Scene()) + " --out " + Q(out) + " --ply " + Q(*root_ / "none.ply"),
       {"none.ply"},
       outs},
      {"garbage PLY",
       "render --data " + Q(Scene()) + " --out " + Q(out) + " --ply " +
           Q(Write("junk.ply", "not a ply\n")),
       {"junk.ply"},
       outs},
      {"table without a file", "table", {"one table file"}, outs},
      {"missing table file", "table " + Q(*root_ / "none.yaml"), {"none.yaml"}, outs},
      {"garbled seeds",
       "table " + Q(Write("t.yaml", "metrics: [superg]\nvariants:\n  - name: a\n")) + " --out " +
           Q(out) + " --seeds 1,x",
       {"--seeds"},
       outs},
      {"unknown metric",
       "table " + Q(Write("m.yaml", "metrics: [mIoU]\nvariants:\n  - name: a\n")) + " --out " +
           Q(out),
       {"m.yaml", "mIoU"},
       outs},
      {"unknown backend",
       "table " + Q(*root_ / "inputs" / "t.yaml") + " --out " + Q(out) + " --backend aws",
       {"--backend"},
       outs},
  };
  for (const Case& c : cases) Check(c);
  EXPECT_GE(cases.size(), 55u);
}

// Damaged files of a scene or a run: the error names the file.
TEST_F(BadInput, DamagedFilesNameTheFile) {
  struct Damage {
    std::string name;
    bool run;  // damage a copy of the run (else of the scene)
    std::function<fs::path(const fs::path&)> damage;  // returns the file the error must name
    std::string command;                              // with {} for the damaged copy
    std::string fragment;
  };
  const std::string inspect = "inspect --data {}";
  const std::vector<Damage> damages = {
      {"truncated masks", false,
       [](const fs::path& s) {
         const fs::path f = s / "language_features" / "frame_00002_s.npy";
         Truncate(f);
         return f;
       },
       inspect, "truncated"},
      {"garbled npy", false,
       [](const fs::path& s) {
         const fs::path f = s / "language_features" / "frame_00003_f.npy";
         WriteFileAtomic(f, "garbage that is no npy");
         return f;
       },
       inspect, "npy"},
      {"empty npy", false,
       [](const fs::path& s) {
         const fs::path f = s / "language_features" / "frame_00003_f.npy";
         WriteFileAtomic(f, "");
         return f;
       },
       inspect, ""},
      {"NaN feature", false,
       [](const fs::path& s) {
         const fs::path f = s / "language_features" / "frame_00002_f.npy";
         NpyArray a = ReadNpy(f);
         std::vector<float> v = a.ToFloat();
         v[7] = std::nanf("");
         WriteNpy(f, NpyArray::FromVector(a.shape, v));
         return f;
       },
       inspect, ""},
      {"infinite feature", false,
       [](const fs::path& s) {
         const fs::path f = s / "language_features" / "frame_00002_f.npy";
         NpyArray a = ReadNpy(f);
         std::vector<float> v = a.ToFloat();
         v[3] = INFINITY;
         WriteNpy(f, NpyArray::FromVector(a.shape, v));
         return f;
       },
       inspect, ""},
      {"wrong mask shape", false,
       [](const fs::path& s) {
         const fs::path f = s / "language_features" / "frame_00002_s.npy";
         WriteNpy(f, NpyArray::FromVector({3, 48, 64}, std::vector<float>(3 * 48 * 64, -1.0f)));
         return f;
       },
       inspect, "4 mask levels"},
      {"feature rows and masks disagree", false,
       [](const fs::path& s) {
         const fs::path f = s / "language_features" / "frame_00002_f.npy";
         NpyArray a = ReadNpy(f);
         std::vector<float> v = a.ToFloat();
         v.resize(v.size() - 2 * 512);
         WriteNpy(f, NpyArray::FromVector({a.shape[0] - 2, 512}, v));
         return s / "language_features" / "frame_00002";
       },
       inspect, ""},
      {"missing masks", false,
       [](const fs::path& s) {
         fs::remove(s / "language_features" / "frame_00002_s.npy");
         return s / "language_features" / "frame_00002_s.npy";
       },
       inspect, ""},
      {"missing image", false,
       [](const fs::path& s) {
         fs::remove(s / "images" / "frame_00004.png");
         return s / "images" / "frame_00004.png";
       },
       inspect, ""},
      {"empty image", false,
       [](const fs::path& s) {
         WriteFileAtomic(s / "images" / "frame_00004.png", "");
         return s / "images" / "frame_00004.png";
       },
       inspect, ""},
      {"bad label JSON", false,
       [](const fs::path& s) {
         fs::path f;
         for (const auto& e : fs::directory_iterator(s / "label")) f = e.path();
         WriteFileAtomic(f, "{\"info\": {\"width\": 64,");
         return f;
       },
       inspect, ""},
      {"unknown camera model", false,
       [](const fs::path& s) {
         const fs::path f = s / "sparse" / "0" / "cameras.txt";
         WriteFileAtomic(f, "1 OPENCV 64 48 55 55 32 24 0.1 0.01 0 0\n");
         return f;
       },
       inspect, "undistort"},
      {"truncated cameras", false,
       [](const fs::path& s) {
         const fs::path f = s / "sparse" / "0" / "cameras.txt";
         WriteFileAtomic(f, "1 PINHOLE 64 48\n");
         return f;
       },
       inspect, ""},
      {"NaN pose", false,
       [](const fs::path& s) {
         const fs::path f = s / "sparse" / "0" / "images.txt";
         std::string t = ReadFileBytes(f);
         size_t line = 0;
         while (t[line] == '#') line = t.find('\n', line) + 1;
         const size_t q = t.find(' ', line) + 1;  // the first quaternion value of the first image
         t.replace(q, t.find(' ', q) - q, "nan");
         WriteFileAtomic(f, t);
         return f;
       },
       inspect, ""},
      {"wrong-sized text features", false,
       [](const fs::path& s) {
         WriteFileAtomic(s / "text_features.json", "{\"table\": [0.5, 0.5]}");
         return s / "text_features.json";
       },
       inspect, ""},
      {"truncated stage-1 checkpoint", true,
       [](const fs::path& r) {
         Truncate(r / "checkpoints" / "stage1.ckpt");
         return r / "checkpoints" / "stage1.ckpt";
       },
       "train --stage 2 --out {}", ""},
      {"garbage stage-2 checkpoint", true,
       [](const fs::path& r) {
         WriteFileAtomic(r / "checkpoints" / "stage2.ckpt", "not a checkpoint");
         return r / "checkpoints" / "stage2.ckpt";
       },
       "train --stage 3 --out {}", ""},
      {"truncated stage-3 checkpoint", true,
       [](const fs::path& r) {
         Truncate(r / "checkpoints" / "stage3.ckpt");
         return r / "checkpoints" / "stage3.ckpt";
       },
       "eval --run {} --protocol lerf-ovs", ""},
      {"missing stage-3 checkpoint", true,
       [](const fs::path& r) {
         fs::remove(r / "checkpoints" / "stage3.ckpt");
         return r / "checkpoints" / "stage3.ckpt";
       },
       "query --run {} --text table", ""},
      {"empty run config", true,
       [](const fs::path& r) {
         WriteFileAtomic(r / "config.yaml", "stage1: [");
         return r / "config.yaml";
       },
       "click --run {} --view 0 --pixel 5,5", ""},
  };
  for (const Damage& d : damages) {
    const fs::path copy = Copy(d.run ? Run() : Scene(), "damaged");
    const fs::path named = d.damage(copy);
    std::string args = d.command;
    args.replace(args.find("{}"), 2, Q(copy));
    std::vector<std::string> fragments{named.string()};
    if (!d.fragment.empty()) fragments.push_back(d.fragment);
    Check({d.name, args, fragments, copy});
  }
  EXPECT_GE(damages.size(), 20u);
}

}  // namespace
}  // namespace sg
