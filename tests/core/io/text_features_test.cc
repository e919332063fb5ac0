#include "core/io/text_features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/npy.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

namespace fs = std::filesystem;

// Unit rows with awkward float values (random, not short decimals).
TextFeatures Sample(int dim = 16) {
  TextFeatures t;
  t.names = {"stuffed bear", "coffee mug", "wall", "caf\xc3\xa9 \"au\" lait"};
  std::mt19937 rng(3);
  std::normal_distribution<float> normal;
  t.embeddings.resize(static_cast<Eigen::Index>(t.names.size()), dim);
  for (Eigen::Index r = 0; r < t.embeddings.rows(); ++r) {
    for (Eigen::Index c = 0; c < dim; ++c) t.embeddings(r, c) = normal(rng);
    t.embeddings.row(r) /= t.embeddings.row(r).norm();
  }
  return t;
}

void ExpectParseError(const std::string& text, const std::string& fragment) {
  try {
    ParseTextFeaturesJson(text, "mem.json");
    ADD_FAILURE() << "no error, expected one containing '" << fragment << "'";
  } catch (const Error& e) {
    EXPECT_EQ(e.where(), "mem.json");
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

class TextFeaturesTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("text_features"); }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(TextFeaturesTest, JsonRoundTripIsExactAndKeepsOrder) {
  const TextFeatures a = Sample();
  const fs::path path = dir_ / "text_features.json";
  WriteTextFeaturesJson(path, a);
  const TextFeatures b = ReadTextFeaturesJson(path);
  EXPECT_EQ(b.names, a.names);
  ASSERT_EQ(b.embeddings.rows(), a.embeddings.rows());
  ASSERT_EQ(b.embeddings.cols(), a.embeddings.cols());
  EXPECT_EQ(b.embeddings, a.embeddings);  // bit-exact
}

TEST_F(TextFeaturesTest, NormalisesRowsOnRead) {
  const TextFeatures t = ParseTextFeaturesJson(R"({"b": [3, 4], "a": [0, -2]})", "mem");
  EXPECT_EQ(t.names, (std::vector<std::string>{"b", "a"}));  // file order, not sorted
  EXPECT_FLOAT_EQ(t.embeddings(0, 0), 0.6f);
  EXPECT_FLOAT_EQ(t.embeddings(0, 1), 0.8f);
  EXPECT_FLOAT_EQ(t.embeddings(1, 1), -1.0f);
}

TEST_F(TextFeaturesTest, FindRequireSubset) {
  const TextFeatures t = Sample();
  EXPECT_EQ(t.Find("wall"), 2);
  EXPECT_EQ(t.Find("floor"), -1);
  EXPECT_EQ(t.Require("coffee mug", "query"), 1);
  try {
    t.Require("floor", "config.yaml: queries");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.where(), "config.yaml: queries");
    EXPECT_NE(e.reason().find("'floor'"), std::string::npos) << e.what();
    EXPECT_NE(e.reason().find("'stuffed bear', 'coffee mug', 'wall'"), std::string::npos)
        << e.what();
    EXPECT_NE(e.reason().find("encode_text.py"), std::string::npos) << e.what();  // how to add
  }
  const TextFeatures s = t.Subset({"wall", "stuffed bear"}, "subset");
  EXPECT_EQ(s.names, (std::vector<std::string>{"wall", "stuffed bear"}));
  EXPECT_EQ(s.embeddings.row(0), t.embeddings.row(2));
  EXPECT_EQ(s.embeddings.row(1), t.embeddings.row(0));
  EXPECT_THROW(t.Subset({"wall", "nope"}, "subset"), Error);
  EXPECT_THROW(t.Subset({"wall", "wall"}, "subset"), Error);
}

// The file experiments/scripts/encode_text.py writes: json.dump of an object, text -> 512 floats
// as Python prints them (its unit rows, shortest round-trip decimals, exponents), the appended
// texts after the ones already there. It reads back in that order, each row of unit length.
TEST_F(TextFeaturesTest, ReadsTheFileTheEncodingScriptWrites) {
  std::mt19937 rng(5);
  std::normal_distribution<double> normal;
  std::string json = "{";
  const std::vector<std::string> names = {"wall", "red mug", "teddy bear"};
  for (size_t i = 0; i < names.size(); ++i) {
    std::vector<double> v(512);
    double n2 = 0;
    for (double& x : v) x = normal(rng), n2 += x * x;
    json += (i ? ", \"" : "\"") + names[i] + "\": [";
    for (size_t c = 0; c < v.size(); ++c) {
      char number[32];
      std::snprintf(number, sizeof(number), "%.17g", v[c] / std::sqrt(n2) * (c == 7 ? 1e-5 : 1));
      json += (c ? ", " : "") + std::string(number);
    }
    json += "]";
  }
  json += "}";
  WriteFileAtomic(dir_ / "text_features.json", json);
  const TextFeatures t = ReadTextFeaturesJson(dir_ / "text_features.json");
  EXPECT_EQ(t.names, names);
  ASSERT_EQ(t.embeddings.cols(), 512);
  for (Eigen::Index r = 0; r < t.embeddings.rows(); ++r)
    EXPECT_NEAR(t.embeddings.row(r).norm(), 1.0f, 1e-5f);
}

TEST_F(TextFeaturesTest, RequireTruncatesALongList) {
  TextFeatures t;
  for (int i = 0; i < 100; ++i) t.names.push_back("name" + std::to_string(i));
  t.embeddings = FeatureMatrix::Ones(100, 2);
  try {
    t.Require("missing", "q");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(e.reason().find("(80 more)"), std::string::npos) << e.what();
    EXPECT_EQ(e.reason().find("name99"), std::string::npos) << e.what();
  }
}

TEST_F(TextFeaturesTest, ReadsNpyWithNamesFile) {
  const TextFeatures a = Sample(8);
  std::vector<float> values(a.embeddings.data(), a.embeddings.data() + a.embeddings.size());
  values[0] *= 2.0f;  // not unit length: renormalised on read
  WriteNpy(dir_ / "q.npy", NpyArray::FromVector({4, 8}, values));
  std::string names;
  for (const std::string& n : a.names) names += n + "\r\n";  // CRLF, trailing newline
  WriteFileAtomic(dir_ / "q.txt", names);
  const TextFeatures b = ReadTextFeaturesNpy(dir_ / "q.npy", dir_ / "q.txt");
  EXPECT_EQ(b.names, a.names);
  for (int r = 0; r < 4; ++r) EXPECT_NEAR(b.embeddings.row(r).norm(), 1.0f, 1e-6f);
  EXPECT_EQ(b.embeddings.row(3), a.embeddings.row(3));

  WriteFileAtomic(dir_ / "q.txt", "a\nb\nc\n");
  try {
    ReadTextFeaturesNpy(dir_ / "q.npy", dir_ / "q.txt");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("lists 3 names, but q.npy has 4"), std::string::npos)
        << e.what();
  }
  WriteFileAtomic(dir_ / "q.txt", "a\n\nc\nd\n");
  EXPECT_THROW(ReadTextFeaturesNpy(dir_ / "q.npy", dir_ / "q.txt"), Error);
  WriteNpy(dir_ / "q.npy", NpyArray::FromVector({32}, values));
  EXPECT_THROW(ReadTextFeaturesNpy(dir_ / "q.npy", dir_ / "q.txt"), Error);
}

TEST_F(TextFeaturesTest, RejectsMalformedJson) {
  ExpectParseError(R"({"a": [1, 0, 0], "b": [0, 1]})", "has 2 values, the first has 3");
  ExpectParseError(R"({"a": [1, "nan", 0]})", "value 1 is not a number: \"nan\"");
  ExpectParseError(R"({"a": [1, NaN, 0]})", "invalid JSON");
  ExpectParseError(R"({"a": [1, 1e400]})", "invalid JSON");
  ExpectParseError(R"({"a": [1, 1e39]})", "non-finite");  // beyond float range
  ExpectParseError("{}", "empty object");
  ExpectParseError("[[1, 2]]", "expected a JSON object");
  ExpectParseError(R"({"a": [0, 0]})", "is zero");
  ExpectParseError(R"({"a": []})", "non-empty array");
  ExpectParseError(R"({"a": [1, 0], "a": [0, 1]})", "'a' appears twice");
  ExpectParseError(R"({"a": [1, 0], "b": {"a": [0, 1]}})", "must be a non-empty array");
  ExpectParseError(R"({"a": [1, 0)", "invalid JSON");
}

TEST_F(TextFeaturesTest, WriterRejectsBadInput) {
  TextFeatures t = Sample();
  t.names.pop_back();
  EXPECT_THROW(WriteTextFeaturesJson(dir_ / "x.json", t), Error);
  t = Sample();
  t.names[1] = t.names[0];
  EXPECT_THROW(WriteTextFeaturesJson(dir_ / "x.json", t), Error);
  t = Sample();
  t.embeddings(2, 3) = std::nanf("");
  EXPECT_THROW(WriteTextFeaturesJson(dir_ / "x.json", t), Error);
  EXPECT_FALSE(fs::exists(dir_ / "x.json"));
}

TEST(TextFeaturesRealData, OpenGaussianFileLoads) {
  SG_REQUIRE_SHARED_DATA(dir);
  const TextFeatures t = ReadTextFeaturesJson(dir / "clip_text_features" / "text_features.json");
  EXPECT_EQ(t.names.size(), 103u);
  EXPECT_EQ(t.embeddings.rows(), 103);
  EXPECT_EQ(t.embeddings.cols(), 512);
  EXPECT_EQ(t.names.front(), "spoon");  // file order
  for (Eigen::Index r = 0; r < t.embeddings.rows(); ++r)
    EXPECT_NEAR(t.embeddings.row(r).norm(), 1.0f, 1e-5f) << t.names[r];
  for (const char* name : {"stuffed bear", "coffee mug", "wall", "object"})
    EXPECT_GE(t.Find(name), 0) << name;
  // Related names are closer than unrelated ones, as CLIP has them.
  const auto row = [&](const char* n) { return t.embeddings.row(t.Require(n, "test")); };
  EXPECT_GT(row("coffee mug").dot(row("red cup")), row("coffee mug").dot(row("wall")));
}

}  // namespace
}  // namespace sg
