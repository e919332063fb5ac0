#include "core/io/lerf_labels.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/file.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

namespace fs = std::filesystem;

class LerfLabelsTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("lerf_labels"); }
  void TearDown() override { fs::remove_all(dir_); }

  static LerfFrameLabel Sample() {
    LerfFrameLabel label;
    label.image_name = "frame_00001.jpg";
    label.width = 40;
    label.height = 30;
    label.objects.push_back({"red mug", {{2, 3}, {7, 3}, {7, 9}, {2, 9}}, 1});
    label.objects.push_back({"red mug", {{20, 20}, {25.5, 20}, {22.25, 27.75}}, 2});
    label.objects.push_back({"spoon", {{-5, -5}, {10, 0}, {0, 10}}, 1});  // partly outside
    return label;
  }

  // Expects reading `text` to fail with a reason containing `fragment`.
  void ExpectError(const std::string& text, const std::string& fragment) const {
    const fs::path path = dir_ / "bad.json";
    WriteFileAtomic(path, text);
    testing::ExpectError([&] { ReadLerfLabel(path); }, fragment, "bad.json");
  }

  fs::path dir_;
};

TEST_F(LerfLabelsTest, RoundTrips) {
  const LerfFrameLabel a = Sample();
  const fs::path path = dir_ / "frame_00001.json";
  WriteLerfLabel(path, a);
  const LerfFrameLabel b = ReadLerfLabel(path);
  EXPECT_EQ(b.image_name, a.image_name);
  EXPECT_EQ(b.width, a.width);
  EXPECT_EQ(b.height, a.height);
  ASSERT_EQ(b.objects.size(), a.objects.size());
  for (size_t i = 0; i < a.objects.size(); ++i) {
    EXPECT_EQ(b.objects[i].category, a.objects[i].category);
    EXPECT_EQ(b.objects[i].group, a.objects[i].group);
    EXPECT_EQ(b.objects[i].polygon, a.objects[i].polygon);
  }
  EXPECT_EQ(b.Categories(), (std::vector<std::string>{"red mug", "spoon"}));
  const auto ma = a.CategoryMasks(), mb = b.CategoryMasks();
  ASSERT_EQ(ma.size(), mb.size());
  for (const auto& [name, mask] : ma) EXPECT_EQ(cv::countNonZero(mask != mb.at(name)), 0) << name;

  // The derived fields: bbox = min/max of the polygon, area = shoelace area.
  const nlohmann::json j = nlohmann::json::parse(ReadFileBytes(path));
  EXPECT_EQ(j["objects"][0]["bbox"], nlohmann::json({2.0, 3.0, 7.0, 9.0}));
  EXPECT_DOUBLE_EQ(j["objects"][0]["area"].get<double>(), 30.0);
  EXPECT_DOUBLE_EQ(j["objects"][2]["area"].get<double>(), 100.0);
  EXPECT_EQ(j["objects"][0]["iscrowd"], 0);
}

TEST_F(LerfLabelsTest, SquareCoversItsPixelsBoundaryIncluded) {
  LerfFrameLabel label;
  label.width = 20;
  label.height = 20;
  label.objects.push_back({"box", {{2, 3}, {7, 3}, {7, 9}, {2, 9}}, 0});
  const cv::Mat mask = label.CategoryMasks().at("box");
  ASSERT_EQ(mask.type(), CV_8U);
  EXPECT_EQ(mask.size(), cv::Size(20, 20));
  // Columns 2..7 and rows 3..9 inclusive: 6 x 7 pixels (shoelace area 5 x 6 = 30).
  EXPECT_EQ(cv::countNonZero(mask), 42);
  EXPECT_EQ(cv::countNonZero(mask(cv::Rect(2, 3, 6, 7))), 42);
  double lo, hi;
  cv::minMaxLoc(mask, &lo, &hi);
  EXPECT_EQ(hi, 1.0);
  // Fractional vertices are rounded to the nearest pixel: 2.4 -> 2, 7.6 -> 8.
  label.objects[0].polygon = {{2.4, 3.4}, {7.6, 3.4}, {7.6, 9.4}, {2.4, 9.4}};
  EXPECT_EQ(cv::countNonZero(label.CategoryMasks().at("box")), 7 * 7);
}

TEST_F(LerfLabelsTest, ObjectsOfOneCategoryAreOred) {
  LerfFrameLabel label;
  label.width = 20;
  label.height = 20;
  label.objects.push_back({"box", {{0, 0}, {4, 0}, {4, 4}, {0, 4}}, 0});  // 25 pixels
  label.objects.push_back({"box", {{2, 2}, {6, 2}, {6, 6}, {2, 6}}, 1});  // 25, 9 shared
  label.objects.push_back({"other", {{10, 10}, {12, 10}, {12, 12}, {10, 12}}, 0});
  const auto masks = label.CategoryMasks();
  ASSERT_EQ(masks.size(), 2u);
  EXPECT_EQ(cv::countNonZero(masks.at("box")), 25 + 25 - 9);
  EXPECT_EQ(cv::countNonZero(masks.at("other")), 9);
  double lo, hi;
  cv::minMaxLoc(masks.at("box"), &lo, &hi);
  EXPECT_EQ(hi, 1.0);  // OR, not a sum
}

TEST_F(LerfLabelsTest, RejectsMalformedFiles) {
  const std::string info = R"("info": {"name": "f.jpg", "width": 10, "height": 10})";
  const std::string square =
      R"({"category": "a", "group": 1, "segmentation": [[0,0],[5,0],[5,5]]})";
  ExpectError("{\"info\": ", "invalid JSON");
  ExpectError("[1, 2]", "expected a JSON object");
  ExpectError("{" + info + "}", "missing key 'objects'");
  ExpectError(R"({"objects": []})", "missing key 'info'");
  ExpectError(R"({"info": {"name": "f.jpg", "height": 10}, "objects": []})", "missing key 'width'");
  ExpectError("{" + info + R"(, "objects": [{"category": "a", "segmentation": [[0,0],[5,0]]}]})",
              "objects[0]: polygon of 'a' has 2 points, needs at least 3");
  ExpectError(
      "{" + info + R"(, "objects": [)" + square + R"(, {"segmentation": [[0,0],[5,0],[5,5]]}]})",
      "objects[1]: missing key 'category'");
  ExpectError(
      "{" + info + R"(, "objects": [{"category": "a", "segmentation": [[0,0],[5,"x"],[5,5]]}]})",
      "segmentation[1] must be [x, y]");
  ExpectError(
      "{" + info + R"(, "objects": [{"category": "a", "segmentation": [[0,0],[5,1e400],[5,5]]}]})",
      "invalid JSON");  // the literal overflows a double
  ExpectError(R"({"info": {"name": "f.jpg", "width": 0, "height": 10}, "objects": []})",
              "image size 0x10");
  ExpectError(R"({"info": {"name": "f.jpg", "width": 200000, "height": 10}, "objects": []})",
              "image size 200000x10");
  ExpectError(R"({"info": {"name": "f.jpg", "width": 10.5, "height": 10}, "objects": []})",
              "'width' must be an integer");
}

TEST_F(LerfLabelsTest, RejectsNonFiniteCoordinatesOnWrite) {
  LerfFrameLabel label = Sample();
  label.objects[1].polygon[1].x = std::nan("");
  EXPECT_THROW(WriteLerfLabel(dir_ / "x.json", label), Error);
  EXPECT_THROW(label.CategoryMasks(), Error);
  label = Sample();
  label.objects[0].polygon.resize(2);
  EXPECT_THROW(WriteLerfLabel(dir_ / "x.json", label), Error);
  EXPECT_FALSE(fs::exists(dir_ / "x.json"));
}

TEST(LerfLabelsRealData, EveryFrameLoadsWithNonEmptyMasks) {
  SG_REQUIRE_SHARED_DATA(dir);
  const fs::path root = dir / "lerf_ovs_labels";
  const std::map<std::string, cv::Size> sizes = {{"figurines", {986, 728}},
                                                 {"ramen", {988, 731}},
                                                 {"teatime", {988, 730}},
                                                 {"waldo_kitchen", {985, 725}}};
  int files = 0;
  for (const auto& [scene, size] : sizes) {
    std::vector<fs::path> frames;
    for (const auto& entry : fs::directory_iterator(root / scene)) {
      const std::string name = entry.path().filename().string();
      if (name.rfind("frame_", 0) == 0 && entry.path().extension() == ".json")
        frames.push_back(entry.path());
    }
    std::sort(frames.begin(), frames.end());
    for (const fs::path& frame : frames) {
      SCOPED_TRACE(frame.string());
      const LerfFrameLabel label = ReadLerfLabel(frame);
      ++files;
      EXPECT_EQ(label.width, size.width);
      EXPECT_EQ(label.height, size.height);
      const auto masks = label.CategoryMasks();
      EXPECT_GE(masks.size(), 1u);
      std::string listed;
      for (const auto& [category, mask] : masks) {
        EXPECT_EQ(mask.size(), size) << category;
        EXPECT_EQ(mask.type(), CV_8U) << category;
        EXPECT_GT(cv::countNonZero(mask), 0) << category;
        listed += (listed.empty() ? "" : ", ") + category;
      }
      std::cout << scene << "/" << frame.filename().string() << " (" << masks.size()
                << " categories): " << listed << "\n";
    }
  }
  EXPECT_EQ(files, 22);
}

TEST(LerfLabelsRealData, StuffedBearMaskMatchesStoredArea) {
  SG_REQUIRE_SHARED_DATA(dir);
  const fs::path path = dir / "lerf_ovs_labels" / "teatime" / "frame_00002.json";
  const LerfFrameLabel label = ReadLerfLabel(path);
  const auto masks = label.CategoryMasks();
  ASSERT_EQ(masks.count("stuffed bear"), 1u);
  // The stored "area" is the shoelace area of the polygon; the raster includes boundary pixels,
  // so it is a little larger.
  const nlohmann::json j = nlohmann::json::parse(ReadFileBytes(path));
  double stored = 0;
  for (const auto& object : j["objects"])
    if (object["category"] == "stuffed bear") stored += object["area"].get<double>();
  ASSERT_GT(stored, 0);
  const int pixels = cv::countNonZero(masks.at("stuffed bear"));
  const double relative = (pixels - stored) / stored;
  std::cout << "teatime/frame_00002 'stuffed bear': " << pixels << " mask pixels vs stored area "
            << stored << " (" << 100.0 * relative << " %)\n";
  RecordProperty("stuffed_bear_relative_area_difference", std::to_string(relative));
  EXPECT_LT(std::abs(relative), 0.03);

  // The same comparison over every single-object category of the frame.
  std::map<std::string, int> objects_per_category;
  for (const auto& object : j["objects"]) ++objects_per_category[object["category"]];
  for (const auto& object : j["objects"]) {
    const std::string category = object["category"];
    if (objects_per_category[category] != 1) continue;
    const double area = object["area"].get<double>();
    const int n = cv::countNonZero(masks.at(category));
    std::cout << "  " << category << ": " << n << " pixels vs " << area << " ("
              << 100.0 * (n - area) / area << " %)\n";
  }
}

}  // namespace
}  // namespace sg
