#include "core/io/semantic_labels.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

namespace fs = std::filesystem;

class SemanticLabelsTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("semantic_labels"); }
  void TearDown() override { fs::remove_all(dir_); }

  static ClassMap Map(int ignore = 255) {
    ClassMap map;
    map.classes = {"wall", "floor", "chair"};
    map.ignore_label = ignore;
    return map;
  }
  static cv::Mat Labels(int ignore) {
    cv::Mat labels(5, 7, CV_32S);
    for (int y = 0; y < labels.rows; ++y)
      for (int x = 0; x < labels.cols; ++x) labels.at<int32_t>(y, x) = (x + y) % 3;
    labels.at<int32_t>(1, 2) = ignore;
    labels.at<int32_t>(4, 6) = ignore;
    return labels;
  }

  void ExpectClassMapError(const std::string& text, const std::string& fragment) const {
    const fs::path path = dir_ / "bad_classes.json";
    WriteFileAtomic(path, text);
    try {
      ReadClassMap(path);
      ADD_FAILURE() << "no error, expected one containing '" << fragment << "'";
    } catch (const Error& e) {
      EXPECT_EQ(e.where(), path.string());
      EXPECT_NE(e.reason().find(fragment), std::string::npos) << e.what();
    }
  }

  fs::path dir_;
};

TEST_F(SemanticLabelsTest, ClassMapRoundTrips) {
  const fs::path path = dir_ / "classes.json";
  WriteClassMap(path, Map(300));
  const ClassMap map = ReadClassMap(path);
  EXPECT_EQ(map.classes, Map().classes);
  EXPECT_EQ(map.ignore_label, 300);
  EXPECT_EQ(map.Find("floor"), 1);
  EXPECT_EQ(map.Find("sofa"), -1);
}

TEST_F(SemanticLabelsTest, RoundTrips8Bit) {
  const ClassMap map = Map(255);
  const fs::path path = dir_ / "labels.png";
  const cv::Mat labels = Labels(255);
  WriteSemanticLabels(path, labels, map);
  EXPECT_EQ(cv::imread(path.string(), cv::IMREAD_UNCHANGED).depth(), CV_8U);
  const cv::Mat back = ReadSemanticLabels(path, map);
  ASSERT_EQ(back.type(), CV_32S);
  EXPECT_EQ(cv::countNonZero(back != labels), 0);
}

TEST_F(SemanticLabelsTest, RoundTrips16BitWithIgnore65535) {
  const ClassMap map = Map(65535);
  const fs::path path = dir_ / "labels16.png";
  const cv::Mat labels = Labels(65535);
  WriteSemanticLabels(path, labels, map);
  EXPECT_EQ(cv::imread(path.string(), cv::IMREAD_UNCHANGED).depth(), CV_16U);
  const cv::Mat back = ReadSemanticLabels(path, map);
  EXPECT_EQ(back.at<int32_t>(1, 2), 65535);
  EXPECT_EQ(cv::countNonZero(back != labels), 0);
}

TEST_F(SemanticLabelsTest, RejectsBadValues) {
  const ClassMap map = Map(255);
  cv::Mat labels = Labels(255);
  labels.at<int32_t>(3, 4) = 7;
  try {
    WriteSemanticLabels(dir_ / "w.png", labels, map);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("w.png"), std::string::npos) << e.what();
    EXPECT_NE(e.reason().find("pixel (x=4, y=3) has label 7"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir_ / "w.png"));

  // A PNG written behind the class map's back: read must name the file, value and pixel.
  const fs::path path = dir_ / "r.png";
  WritePng(path, labels);
  try {
    ReadSemanticLabels(path, map);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.where(), path.string());
    EXPECT_NE(e.reason().find("pixel (x=4, y=3) has label 7"), std::string::npos) << e.what();
  }
  // 255 is a class-free value only when it is the ignore label.
  EXPECT_THROW(ReadSemanticLabels(path, Map(254)), Error);
  EXPECT_THROW(WriteSemanticLabels(dir_ / "f.png", cv::Mat(2, 2, CV_32F, 0.0f), map), Error);
}

TEST_F(SemanticLabelsTest, RejectsBadClassMaps) {
  ExpectClassMapError(R"({"classes": [], "ignore_label": 255})", "'classes' is empty");
  ExpectClassMapError(R"({"classes": ["a", "b", "a"], "ignore_label": 255})", "'a' appears twice");
  ExpectClassMapError(R"({"classes": ["a", "b", "c"], "ignore_label": 2})",
                      "ignore_label 2 must be in [3, 65535]");
  ExpectClassMapError(R"({"classes": ["a"], "ignore_label": 65536})", "'ignore_label' must be");
  ExpectClassMapError(R"({"classes": ["a"], "ignore_label": -1})", "'ignore_label' must be");
  ExpectClassMapError(R"({"classes": ["a"], "ignore_label": 1.5})", "'ignore_label' must be");
  ExpectClassMapError(R"({"classes": ["a", 3], "ignore_label": 255})",
                      "classes[1] is not a string");
  ExpectClassMapError(R"({"classes": ["a", ""], "ignore_label": 255})", "empty name");
  ExpectClassMapError(R"({"ignore_label": 255})", "missing key 'classes'");
  ExpectClassMapError(R"({"classes": ["a"]})", "missing key 'ignore_label'");
  ExpectClassMapError(R"(["a"])", "expected an object");
  ExpectClassMapError(R"({"classes": ["a"], )", "invalid JSON");
  ClassMap bad = Map(1);
  EXPECT_THROW(WriteClassMap(dir_ / "c.json", bad), Error);
  EXPECT_THROW(WriteSemanticLabels(dir_ / "l.png", Labels(255), bad), Error);
}

}  // namespace
}  // namespace sg
