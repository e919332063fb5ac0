#include "core/config/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <initializer_list>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/file.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

namespace fs = std::filesystem;

// The message of the sg::Error thrown by `f` (a test failure when nothing is thrown).
std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an sg::Error";
  return "";
}

void ExpectErrorContains(const std::function<void()>& f,
                         std::initializer_list<std::string> pieces) {
  const std::string message = ErrorOf(f);
  for (const std::string& piece : pieces) {
    EXPECT_NE(message.find(piece), std::string::npos)
        << "message \"" << message << "\" lacks \"" << piece << "\"";
  }
}

Config FromText(const std::string& text) { return Config::FromYamlText(text, "test.yaml"); }

TEST(Config, DefaultsAreReadable) {
  const Config c;
  EXPECT_EQ(c.GetInt("stage1.iterations"), 30000);
  EXPECT_EQ(c.GetInt("stage2.iterations"), 30000);
  EXPECT_EQ(c.GetInt("stage3.iterations"), 10000);
  EXPECT_EQ(c.GetInt("stage2.num_superg"), 1000);
  EXPECT_EQ(c.GetInt("stage2.k"), 3);
  EXPECT_DOUBLE_EQ(c.GetDouble("stage2.num_superg"), 1000.0);  // ints read as doubles
  EXPECT_DOUBLE_EQ(c.GetDouble("stage1.lambda_ssim"), 0.2);
  EXPECT_DOUBLE_EQ(c.GetDouble("stage1.lr_mlp_opacity_final"), 2e-5);
  EXPECT_DOUBLE_EQ(c.GetDouble("query.tau_ins"), 0.8);
  EXPECT_DOUBLE_EQ(c.GetDouble("query.tau_hier"), 0.9);
  EXPECT_DOUBLE_EQ(c.GetDouble("query.alpha_threshold"), 0.7);
  EXPECT_TRUE(c.GetBool("stage2.use_f_phi"));
  EXPECT_EQ(c.GetString("stage2.clustering"), "learned");
  EXPECT_EQ(c.GetString("scene.path"), "");
  EXPECT_EQ(c.GetString("eval.protocol"), "lerf-ovs");
  EXPECT_EQ(c.GetStringList("stage1.losses"),
            (std::vector<std::string>{"photometric", "instance_contrastive",
                                      "hierarchical_contrastive"}));
  EXPECT_EQ(c.GetStringList("query.relevance_negatives"),
            (std::vector<std::string>{"object", "things", "stuff", "texture"}));
  EXPECT_EQ(c.GetDoubleList("scene.background"), (std::vector<double>{1.0, 1.0, 1.0}));
}

TEST(ConfigSchema, EveryDefaultKeyIsDocumentedAndPluginKeysHaveNoChoices) {
  const ConfigSchema& s = ConfigSchema::Default();
  for (const char* section : {"scene", "stage1", "stage2", "stage3", "query", "eval", "synth"}) {
    EXPECT_TRUE(s.IsSection(section)) << section;
    EXPECT_FALSE(s.KeysUnder(section).empty()) << section;
  }
  EXPECT_EQ(s.KeysUnder("").size(), s.keys().size());
  for (const ConfigKey& k : s.keys()) EXPECT_FALSE(k.doc.empty()) << k.key;
  for (const char* key : {"stage1.losses", "stage2.clustering", "stage3.method"}) {
    ASSERT_NE(s.Find(key), nullptr) << key;
    EXPECT_TRUE(s.Find(key)->choices.empty()) << key;
  }
  EXPECT_EQ(s.Find("stage2.features")->choices,
            (std::vector<std::string>{"xyz_geometry", "plus_instance", "plus_hierarchical",
                                      "instance_hierarchical", "all"}));
}

TEST(ConfigSchema, RejectsBadKeys) {
  ConfigSchema s;
  ConfigKey k;
  k.key = "a.n";
  k.type = ConfigType::kInt;
  k.default_value = "3";
  k.min = 0;
  k.max = 10;
  k.doc = "n";
  s.Add(k);
  ExpectErrorContains([&] { s.Add(k); }, {"duplicate", "a.n"});
  ConfigKey under = k;
  under.key = "a.n.m";
  ExpectErrorContains([&] { s.Add(under); }, {"a.n.m"});
  ConfigKey section = k;
  section.key = "a";
  ExpectErrorContains([&] { s.Add(section); }, {"section"});
  ConfigKey bad_default = k;
  bad_default.key = "a.m";
  bad_default.default_value = "11";
  ExpectErrorContains([&] { s.Add(bad_default); }, {"a.m", "out of range"});
  ConfigKey bad_name = k;
  bad_name.key = "a..b";
  ExpectErrorContains([&] { s.Add(bad_name); }, {"a..b"});
}

TEST(Config, ReadsNestedFile) {
  const fs::path dir = testing::MakeTempDir("config_nested");
  const fs::path file = dir / "run.yaml";
  WriteFileAtomic(file,
                  "# a comment\n"
                  "stage1:\n"
                  "  iterations: 100\n"
                  "  lambda_ins: 2      # ints are accepted for doubles\n"
                  "  losses: [photometric]\n"
                  "stage2:\n"
                  "  use_f_psi: false\n"
                  "  features: plus_instance\n"
                  "scene:\n"
                  "  path: /data/teatime\n"
                  "  background:\n"
                  "    - 0\n"
                  "    - 0.5\n"
                  "    - 1\n"
                  "query: {tau_ins: 0.75}\n"
                  "query.graph_k: 4     # a dotted key at top level is the same key\n"
                  "stage3:\n");  // an empty section keeps its defaults
  const Config c = Config::FromFile(file);
  EXPECT_EQ(c.GetInt("stage1.iterations"), 100);
  EXPECT_DOUBLE_EQ(c.GetDouble("stage1.lambda_ins"), 2.0);
  EXPECT_EQ(c.GetStringList("stage1.losses"), std::vector<std::string>{"photometric"});
  EXPECT_FALSE(c.GetBool("stage2.use_f_psi"));
  EXPECT_EQ(c.GetString("stage2.features"), "plus_instance");
  EXPECT_EQ(c.GetString("scene.path"), "/data/teatime");
  EXPECT_EQ(c.GetDoubleList("scene.background"), (std::vector<double>{0.0, 0.5, 1.0}));
  EXPECT_DOUBLE_EQ(c.GetDouble("query.tau_ins"), 0.75);
  EXPECT_EQ(c.GetInt("query.graph_k"), 4);
  EXPECT_EQ(c.GetInt("stage3.iterations"), 10000);  // untouched keys keep their defaults
  EXPECT_EQ(c.GetInt("stage2.num_superg"), 1000);
  fs::remove_all(dir);
}

TEST(Config, EmptyTextGivesDefaults) {
  EXPECT_EQ(FromText(""), Config());
  EXPECT_EQ(FromText("# only a comment\n"), Config());
}

TEST(Config, StoresCanonicalValues) {
  Config c;
  c.Set("stage1.lambda_ins", "1", "--set");
  EXPECT_EQ(c.GetYaml("stage1.lambda_ins"), "1.0");
  c.Set("stage1.lr_offset_final", "2e-5", "--set");
  EXPECT_EQ(c.GetYaml("stage1.lr_offset_final"), "0.00002");
  EXPECT_DOUBLE_EQ(c.GetDouble("stage1.lr_offset_final"), 2e-5);
  c.Set("stage1.lr_offset_final", "1.5E-7", "--set");
  EXPECT_EQ(c.GetYaml("stage1.lr_offset_final"), "1.5e-07");
  c.Set("stage1.lr_offset_final", "3e-7", "--set");
  EXPECT_EQ(c.GetYaml("stage1.lr_offset_final"), "3.0e-07");
  c.Set("stage1.lambda_ins", "123456.789", "--set");
  EXPECT_EQ(c.GetYaml("stage1.lambda_ins"), "123456.789");
  c.Set("stage2.use_f_phi", "no", "--set");
  EXPECT_EQ(c.GetYaml("stage2.use_f_phi"), "false");
  c.Set("stage2.k", "+5", "--set");
  EXPECT_EQ(c.GetYaml("stage2.k"), "5");
  c.Set("stage1.losses", "[ photometric,instance_contrastive ]", "--set");
  EXPECT_EQ(c.GetYaml("stage1.losses"), "[photometric, instance_contrastive]");
  c.Set("query.relevance_negatives", "[]", "--set");
  EXPECT_TRUE(c.GetStringList("query.relevance_negatives").empty());
  c.Set("scene.split_file", "", "--set");  // an empty value is the empty string for strings
  EXPECT_EQ(c.GetString("scene.split_file"), "");
}

TEST(Config, AppliesOverridesInOrder) {
  Config c;
  c.ApplyOverrides({"stage1.iterations=10", "stage1.iterations=20", " stage2.k = 5",
                    "stage1.losses=[photometric, instance_contrastive]", "scene.path=/data/a=b",
                    "scene.background=[0, 0, 0]"});
  EXPECT_EQ(c.GetInt("stage1.iterations"), 20);
  EXPECT_EQ(c.GetInt("stage2.k"), 5);
  EXPECT_EQ(c.GetStringList("stage1.losses"),
            (std::vector<std::string>{"photometric", "instance_contrastive"}));
  EXPECT_EQ(c.GetString("scene.path"), "/data/a=b");  // split at the first '='
  EXPECT_EQ(c.GetDoubleList("scene.background"), (std::vector<double>{0.0, 0.0, 0.0}));
}

TEST(ConfigErrors, UnknownKeyNamesFileKeyAndValidKeys) {
  ExpectErrorContains([] { FromText("stage1:\n  iterations: 5\n  lamda_ins: 0.5\n"); },
                      {"test.yaml:3", "'stage1.lamda_ins'", "valid in stage1:", "iterations",
                       "lambda_ins", "did you mean 'stage1.lambda_ins'"});
  ExpectErrorContains([] { Config().Set("stage1.lamda_ins", "0.5", "--set"); },
                      {"--set", "stage1.lamda_ins", "valid in stage1:", "lambda_hier"});
  // A key in the wrong section points to the right one.
  ExpectErrorContains([] { FromText("stage1:\n  num_superg: 10\n"); },
                      {"stage1.num_superg", "did you mean 'stage2.num_superg'"});
}

TEST(ConfigErrors, UnknownSectionListsSections) {
  ExpectErrorContains([] { FromText("stag1:\n  iterations: 5\n"); },
                      {"test.yaml:1", "stag1", "valid sections:", "scene", "stage1", "synth"});
  ExpectErrorContains([] { Config().Set("stag1.iterations", "5", "--set"); },
                      {"stag1.iterations", "valid sections:"});
  ExpectErrorContains([] { FromText("iterations: 5\n"); }, {"iterations", "valid sections:"});
}

TEST(ConfigErrors, IntRejectsFractionsTextAndQuotedNumbers) {
  for (const char* bad :
       {"1.5", "abc", "\"5\"", "1e3", "0x10", "[1]", "{a: 1}", "99999999999999999999"}) {
    ExpectErrorContains([&] { Config().Set("stage1.iterations", bad, "--set"); },
                        {"--set", "stage1.iterations", "expected int"});
  }
  ExpectErrorContains([] { Config().Set("stage1.iterations", "1.5", "--set"); }, {"'1.5'"});
  ExpectErrorContains([] { FromText("stage1:\n  iterations: abc\n"); },
                      {"test.yaml:2", "stage1.iterations", "expected int", "'abc'"});
  ExpectErrorContains([] { FromText("stage1:\n  iterations:\n"); },
                      {"stage1.iterations", "expected int", "empty value"});
}

TEST(ConfigErrors, DoubleRejectsNonFiniteAndText) {
  for (const char* bad : {".nan", ".inf", "-.inf", "nan", "inf", "1e999"}) {
    ExpectErrorContains([&] { Config().Set("stage1.lambda_ins", bad, "--set"); },
                        {"stage1.lambda_ins", "finite", bad});
  }
  for (const char* bad : {"abc", "0x1p3", "1,5", "true"}) {
    ExpectErrorContains([&] { Config().Set("stage1.lambda_ins", bad, "--set"); },
                        {"stage1.lambda_ins", "expected double", bad});
  }
}

TEST(ConfigErrors, BoolAndStringTypes) {
  for (const char* bad : {"1", "maybe", "\"true\"", "[true]"}) {
    ExpectErrorContains([&] { Config().Set("stage2.use_f_phi", bad, "--set"); },
                        {"stage2.use_f_phi", "expected bool"});
  }
  ExpectErrorContains([] { Config().Set("scene.path", "[a, b]", "--set"); },
                      {"scene.path", "expected string", "a list"});
  ExpectErrorContains([] { Config().Set("scene.path", "{a: b}", "--set"); },
                      {"scene.path", "expected string", "a map"});
}

TEST(ConfigErrors, OutOfRangeNamesKeyAndRange) {
  ExpectErrorContains([] { Config().Set("stage2.num_superg", "0", "--set"); },
                      {"stage2.num_superg", "out of range", "[1, 10000000]"});
  ExpectErrorContains([] { Config().Set("query.alpha_threshold", "1.5", "--set"); },
                      {"query.alpha_threshold", "[0, 1]"});
  ExpectErrorContains([] { Config().Set("stage1.iterations", "-1", "--set"); },
                      {"stage1.iterations", "[0, 1000000000]"});
  ExpectErrorContains([] { FromText("scene:\n  background: [1, 2, 0]\n"); },
                      {"test.yaml:2", "scene.background[1]", "out of range", "[0, 1]"});
}

TEST(ConfigErrors, ChoicesAreListed) {
  ExpectErrorContains([] { Config().Set("eval.protocol", "lerf", "--set"); },
                      {"eval.protocol", "'lerf'", "lerf-ovs, semantic"});
  ExpectErrorContains(
      [] { FromText("stage2:\n  features: xyz\n"); },
      {"test.yaml:2", "stage2.features",
       "xyz_geometry, plus_instance, plus_hierarchical, instance_hierarchical, all"});
  // Plugin names are not checked here (the CLI checks them against the registries).
  Config c;
  c.Set("stage2.clustering", "my_new_method", "--set");
  EXPECT_EQ(c.GetString("stage2.clustering"), "my_new_method");
}

TEST(ConfigErrors, ListsCheckShapeAndElements) {
  ExpectErrorContains([] { Config().Set("stage1.losses", "photometric", "--set"); },
                      {"stage1.losses", "expected list of string", "'photometric'"});
  ExpectErrorContains([] { Config().Set("stage1.losses", "[photometric, [a]]", "--set"); },
                      {"stage1.losses[1]", "expected string", "a list"});
  ExpectErrorContains([] { Config().Set("scene.background", "[1, 1]", "--set"); },
                      {"scene.background", "expected 3 elements, got 2"});
  ExpectErrorContains([] { Config().Set("scene.background", "[1, x, 1]", "--set"); },
                      {"scene.background[1]", "expected double", "'x'"});
  ExpectErrorContains([] { Config().Set("scene.background", "", "--set"); },
                      {"scene.background", "empty value"});
  ExpectErrorContains([] { Config().Set("stage1.losses", "[a, b", "--set"); },
                      {"stage1.losses", "invalid YAML value"});
}

TEST(ConfigErrors, FileStructure) {
  ExpectErrorContains([] { FromText("- stage1\n- stage2\n"); },
                      {"test.yaml", "must be a map", "a list"});
  ExpectErrorContains([] { FromText("just text\n"); }, {"test.yaml", "must be a map"});
  ExpectErrorContains([] { FromText("stage1:\n  iterations: [1, 2\nstage2:\n  k: 3\n"); },
                      {"test.yaml:", "invalid YAML"});
  const std::string bad_syntax = ErrorOf([] { FromText("stage1:\n  iterations: 1\n bad: [\n"); });
  EXPECT_NE(bad_syntax.find("test.yaml:3"), std::string::npos) << bad_syntax;
  ExpectErrorContains([] { FromText("stage1: 5\n"); },
                      {"test.yaml:1", "'stage1' is a section", "iterations", "'5'"});
  ExpectErrorContains([] { FromText("stage1:\n  iterations:\n    a: 1\n"); },
                      {"test.yaml:2", "stage1.iterations", "expected int", "a map"});
  ExpectErrorContains([] { FromText("stage1:\n  iterations: 1\n  iterations: 2\n"); },
                      {"test.yaml:3", "stage1.iterations", "twice"});
  ExpectErrorContains([] { FromText("stage1:\n  iterations: 1\nstage1.iterations: 2\n"); },
                      {"test.yaml:3", "stage1.iterations", "twice"});
  ExpectErrorContains([] { FromText("stage1:\n  threads: 1\nstage1:\n  seed: 2\n"); },
                      {"test.yaml:3", "'stage1'", "twice"});
  ExpectErrorContains([] { Config().Set("stage1", "{iterations: 3}", "--set"); },
                      {"'stage1' is a section"});
  ExpectErrorContains([] { Config::FromFile("/nonexistent/run.yaml"); }, {"/nonexistent/run.yaml"});
}

TEST(ConfigErrors, MalformedAssignments) {
  ExpectErrorContains([] { Config().ApplyOverrides({"stage1.iterations"}); },
                      {"--set", "'stage1.iterations'", "key=value"});
  ExpectErrorContains([] { Config().ApplyOverrides({"=5"}); }, {"--set", "'=5'", "empty key"});
  ExpectErrorContains([] { Config().ApplyOverrides({"stage1.iterations=1.5"}); },
                      {"--set", "stage1.iterations", "expected int", "'1.5'"});
}

TEST(ConfigErrors, GettersRejectUnknownKeysAndWrongTypes) {
  const Config c;
  ExpectErrorContains([&] { c.GetInt("stage1.iteration"); }, {"stage1.iteration"});
  ExpectErrorContains([&] { c.GetInt("stage1.lambda_ins"); },
                      {"stage1.lambda_ins", "double", "int"});
  ExpectErrorContains([&] { c.GetString("stage1.losses"); }, {"stage1.losses"});
  ExpectErrorContains([&] { c.GetBool("scene.path"); }, {"scene.path"});
  ExpectErrorContains([&] { c.GetIntList("scene.background"); }, {"scene.background"});
  ExpectErrorContains([&] { c.GetYaml("nope"); }, {"nope"});
}

TEST(Config, ToYamlRoundTrips) {
  const Config defaults;
  EXPECT_EQ(Config::FromYamlText(defaults.ToYaml(), "defaults"), defaults);

  Config c;
  c.ApplyOverrides({"stage1.iterations=123", "stage1.voxel_size=1e-7",
                    "stage1.lambda_ins=123456.789", "stage2.use_f_varphi=false",
                    "query.relevance_negatives=[]", "stage1.losses=[photometric]"});
  for (const std::string& awkward :
       {std::string("a: b # c"), std::string("true"), std::string("123"), std::string("null"),
        std::string("~/data"), std::string("qu\"ote 'single'"), std::string("données/ü"),
        std::string("- x"), std::string("[x]"), std::string("")}) {
    Config d = c;
    // Quoting through YAML text for Set, the way a user would write the value.
    d.Set(
        "scene.path",
        "\"" +
            [&] {
              std::string escaped;
              for (char ch : awkward)
                escaped += ch == '"' ? std::string("\\\"") : std::string(1, ch);
              return escaped;
            }() +
            "\"",
        "test");
    EXPECT_EQ(d.GetString("scene.path"), awkward);
    const Config back = Config::FromYamlText(d.ToYaml(), "round trip");
    EXPECT_EQ(back, d) << d.ToYaml();
    EXPECT_EQ(back.GetString("scene.path"), awkward);
    EXPECT_EQ(back.ToYaml(), d.ToYaml());
  }
  c.Set("query.relevance_negatives", "[coffee mug, \"a, b\", 'x: y']", "test");
  const Config back = Config::FromYamlText(c.ToYaml(), "round trip");
  EXPECT_EQ(back, c);
  EXPECT_EQ(back.GetStringList("query.relevance_negatives"),
            (std::vector<std::string>{"coffee mug", "a, b", "x: y"}));
  EXPECT_DOUBLE_EQ(back.GetDouble("stage1.voxel_size"), 1e-7);
  EXPECT_NE(back, Config());
}

TEST(Config, ToYamlIsNestedInSchemaOrderWithDocs) {
  const std::string yaml = Config().ToYaml();
  const size_t scene = yaml.find("\nscene:\n");
  const size_t stage1 = yaml.find("\nstage1:\n");
  const size_t synth = yaml.find("\nsynth:\n");
  ASSERT_NE(scene, std::string::npos);
  ASSERT_NE(stage1, std::string::npos);
  ASSERT_NE(synth, std::string::npos);
  EXPECT_LT(scene, stage1);
  EXPECT_LT(stage1, synth);
  EXPECT_NE(yaml.find("\n  iterations: 30000\n"), std::string::npos);
  EXPECT_NE(
      yaml.find("\n  losses: [photometric, instance_contrastive, hierarchical_contrastive]\n"),
      std::string::npos);
  EXPECT_NE(yaml.find("(one of: lerf-ovs, semantic, scannet, scannet-3d)"), std::string::npos);
  EXPECT_NE(yaml.find("  path: \"\"\n"), std::string::npos);
}

TEST(Config, DeeperNestingWithACustomSchema) {
  ConfigSchema s;
  ConfigKey k;
  k.key = "a.b.c";
  k.type = ConfigType::kIntList;
  k.default_value = "[1, 2]";
  k.doc = "deep";
  s.Add(k);
  k.key = "a.d";
  k.type = ConfigType::kString;
  k.default_value = "x";
  s.Add(k);
  const Config c = Config::FromYamlText("a:\n  b:\n    c: [3]\n", "deep.yaml", s);
  EXPECT_EQ(c.GetIntList("a.b.c"), std::vector<int64_t>{3});
  EXPECT_EQ(Config::FromYamlText(c.ToYaml(), "deep", s), c);
  ExpectErrorContains([&] { Config::FromYamlText("a:\n  b:\n    e: 1\n", "deep.yaml", s); },
                      {"deep.yaml:3", "'a.b.e'", "valid in a.b: c"});
}

TEST(Config, SaveIsAtomicAndReadable) {
  const fs::path dir = testing::MakeTempDir("config_save");
  Config c;
  c.ApplyOverrides({"stage2.num_superg=250", "scene.path=/some where"});
  c.Save(dir / "config.yaml");
  EXPECT_EQ(Config::FromFile(dir / "config.yaml"), c);
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);  // no temporary file left behind
  fs::remove_all(dir);
}

TEST(Config, ExperimentConfigsParse) {
  const fs::path configs = testing::SourceDir() / "experiments" / "configs";
  const Config demo = Config::FromFile(configs / "default.yaml");
  const Config paper = Config::FromFile(configs / "paper.yaml");
  // Every config file shipped parses against the schema.
  for (const auto& entry : fs::directory_iterator(configs)) {
    if (entry.path().extension() != ".yaml") continue;
    EXPECT_NO_THROW(Config::FromFile(entry.path())) << entry.path();
  }
  EXPECT_EQ(paper.GetInt("stage1.iterations"), 30000);
  EXPECT_EQ(paper.GetInt("stage2.iterations"), 30000);
  EXPECT_EQ(paper.GetInt("stage3.iterations"), 10000);
  EXPECT_EQ(paper.GetInt("stage2.num_superg"), 1000);
  EXPECT_EQ(paper.GetInt("stage2.k"), 3);
  EXPECT_EQ(paper, Config());  // the paper's settings are the schema defaults
  EXPECT_LT(demo.GetInt("stage1.iterations"), paper.GetInt("stage1.iterations"));
  EXPECT_LT(demo.GetInt("stage2.iterations"), paper.GetInt("stage2.iterations"));
  EXPECT_LT(demo.GetInt("stage3.iterations"), paper.GetInt("stage3.iterations"));
  EXPECT_EQ(demo.GetString("stage2.clustering"), "learned");
  EXPECT_EQ(demo.GetString("scene.path"), "");
}

}  // namespace
}  // namespace sg
