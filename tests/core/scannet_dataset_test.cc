// The ScanNet reader on a hand-written export: five 8x6 frames, frame 2 with ScanNet's -inf pose,
// label-filt images with an id the tsv lacks, a two-vertex mesh; the split rule, poses,
// intrinsics, labels, downscaling and the errors of a broken export.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <opencv2/core.hpp>

#include "core/dataset.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/scannet.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

using testing::ExpectError;

constexpr int kW = 8, kH = 6;

class ScanNetExport : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = testing::MakeTempDir("scannet_dataset") / "scene0000_00";
    for (int i = 0; i < 5; ++i) {
      const std::string n = std::to_string(i);
      WriteImage(root_ / "color" / (n + ".jpg"),
                 cv::Mat(kH, kW, CV_32FC3, cv::Scalar(0.2, 0.4, 0.6)));
      // Camera i at (i, 0, 0) looking down +z; frame 2 lost tracking.
      Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
      pose(0, 3) = i;
      if (i == 2) pose.setConstant(-std::numeric_limits<double>::infinity());
      WriteScanNetMatrix(root_ / "pose" / (n + ".txt"), pose);
      // Labels: the left half wall (raw 1), the top right chair (raw 2), the bottom right raw
      // 999, which the tsv lacks.
      cv::Mat raw(kH, kW, CV_16U, cv::Scalar(1));
      raw(cv::Rect(4, 0, 4, 3)).setTo(2);
      raw(cv::Rect(4, 3, 4, 3)).setTo(999);
      WritePng(root_ / "label-filt" / (n + ".png"), raw);
      WriteScanNetDepth(root_ / "depth" / (n + ".png"), cv::Mat(3, 4, CV_32F, cv::Scalar(1.25)));
    }
    WriteFileAtomic(root_ / "intrinsic" / "intrinsic_color.txt",
                    "10 0 3.5 0\n0 11 2.5 0\n0 0 1 0\n0 0 0 1\n");
    WriteFileAtomic(root_ / "scannetv2-labels.combined.tsv",
                    "id\traw_category\tcategory\tcount\tnyu40id\n1\twall\twall\t1\t1\n"
                    "2\tchair\tchair\t1\t5\n22\tceiling\tceiling\t1\t22\n");
    ScanNetMesh mesh;
    mesh.points = {{0, 0, 2}, {1, 0, 2}};
    mesh.colors = {{1, 0, 0}, {0, 1, 0}};
    WriteScanNetMesh(root_ / "scene0000_00_vh_clean_2.ply", mesh);
    mesh.labels = {1, 5};
    WriteScanNetMesh(root_ / "scene0000_00_vh_clean_2.labels.ply", mesh);
  }
  void TearDown() override { fs::remove_all(root_.parent_path()); }

  static DatasetOptions EveryOther() {
    DatasetOptions o;
    o.scannet_train_every = 2;
    return o;
  }
  static std::vector<std::string> Names(const Dataset& d, const std::vector<int>& views) {
    std::vector<std::string> names;
    for (int v : views) names.push_back(d.views[v].name);
    return names;
  }
  fs::path root_;
};

TEST_F(ScanNetExport, AutoDetectsTheLayoutAndSkipsTheLostFrame) {
  ::testing::internal::CaptureStderr();
  const Dataset d = LoadDataset(root_, EveryOther());
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(d.format, "scannet");
  EXPECT_NE(err.find("pose/2.txt"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;  // one line
  ASSERT_EQ(d.views.size(), 4u);
  // Index % 2 == 0 trains: 0 and 4 (2 has no pose); 1 and 3 are test.
  EXPECT_EQ(Names(d, d.train), (std::vector<std::string>{"0", "4"}));
  EXPECT_EQ(Names(d, d.test), (std::vector<std::string>{"1", "3"}));
  EXPECT_NE(d.split.find("1 frame without a pose"), std::string::npos) << d.split;
}

TEST_F(ScanNetExport, TheSplitIsEveryTwentiethFrameAndTestFramesSubsample) {
  ::testing::internal::CaptureStderr();
  const Dataset d = LoadDataset(root_);  // scene.scannet_train_every: 20
  EXPECT_EQ(Names(d, d.train), (std::vector<std::string>{"0"}));
  EXPECT_EQ(Names(d, d.test), (std::vector<std::string>{"1", "3", "4"}));
  DatasetOptions o;
  o.scannet_test_every = 2;
  const Dataset sub = LoadDataset(root_, o);
  ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(Names(sub, sub.test), (std::vector<std::string>{"1", "4"}));
  EXPECT_EQ(sub.views.size(), 3u);  // frame 3 is not read
}

TEST_F(ScanNetExport, PosesInvertAndIntrinsicsShiftToPixelCentres) {
  ::testing::internal::CaptureStderr();
  const Dataset d = LoadDataset(root_, EveryOther());
  ::testing::internal::GetCapturedStderr();
  const View& v = d.views[d.FindView("3")];
  EXPECT_TRUE(v.pose.Center().isApprox(Eigen::Vector3d(3, 0, 0)));
  EXPECT_TRUE(v.pose.ToCamera(Eigen::Vector3d(3, 0, 5)).isApprox(Eigen::Vector3d(0, 0, 5)));
  EXPECT_EQ(v.camera.width, kW);
  EXPECT_EQ(v.camera.height, kH);
  EXPECT_DOUBLE_EQ(v.camera.fx, 10);
  EXPECT_DOUBLE_EQ(v.camera.fy, 11);
  EXPECT_DOUBLE_EQ(v.camera.cx, 4.0);  // 3.5 counted from pixel centres at 0
  EXPECT_DOUBLE_EQ(v.camera.cy, 3.0);
  EXPECT_EQ(v.rgb.cols, kW);
  // The mesh's vertices are the seed points; the labelled mesh and depth are found.
  ASSERT_EQ(d.seed_points.size(), 2u);
  EXPECT_EQ(d.seed_points[1], Eigen::Vector3f(1, 0, 2));
  EXPECT_NEAR(d.seed_colors[1][1], 1.0f, 1e-6);
  ASSERT_TRUE(d.scannet);
  EXPECT_EQ(d.scannet->mesh_labels.filename(), "scene0000_00_vh_clean_2.labels.ply");
  EXPECT_FLOAT_EQ(d.DepthFor(d.FindView("1")).at<float>(2, 3), 1.25f);
}

TEST_F(ScanNetExport, LabelsMapToTheTwentyClassesAndUnknownIdsAreIgnoredOnce) {
  ::testing::internal::CaptureStderr();
  const Dataset d = LoadDataset(root_, EveryOther());
  ::testing::internal::GetCapturedStderr();
  ASSERT_TRUE(d.class_map);
  EXPECT_EQ(d.class_map->classes.size(), 20u);
  ::testing::internal::CaptureStderr();
  const cv::Mat a = d.SemanticFor(d.FindView("1"));
  const cv::Mat b = d.SemanticFor(d.FindView("3"));
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(a.at<int>(0, 0), 0);    // wall
  EXPECT_EQ(a.at<int>(0, 7), 4);    // chair
  EXPECT_EQ(a.at<int>(5, 7), 255);  // raw 999: ignored
  EXPECT_EQ(cv::countNonZero(b == 255), 12);
  EXPECT_EQ(d.scannet->unmapped->ids, std::set<int>{999});
  EXPECT_EQ(d.scannet->unmapped->pixels, 24);  // 12 in each of the two frames
  EXPECT_NE(err.find("999"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;  // said once
}

TEST_F(ScanNetExport, DownscaleShrinksViewsAndLabelsFollow) {
  DatasetOptions o = EveryOther();
  o.image_downscale = 2;
  ::testing::internal::CaptureStderr();
  const Dataset d = LoadDataset(root_, o);
  const cv::Mat labels = d.SemanticFor(d.FindView("1"));
  ::testing::internal::GetCapturedStderr();
  const View& v = d.views[0];
  EXPECT_EQ(v.camera.width, 4);
  EXPECT_EQ(v.camera.height, 3);
  EXPECT_EQ(v.rgb.cols, 4);
  EXPECT_DOUBLE_EQ(v.camera.fx, 5);
  EXPECT_DOUBLE_EQ(v.camera.cx, 2.0);
  EXPECT_EQ(labels.cols, 4);
  EXPECT_EQ(labels.rows, 3);
  EXPECT_EQ(labels.at<int>(0, 0), 0);
  EXPECT_EQ(labels.at<int>(0, 3), 4);
}

TEST_F(ScanNetExport, TheLabelTsvMayLieBesideTheScene) {
  fs::rename(root_ / "scannetv2-labels.combined.tsv",
             root_.parent_path() / "scannetv2-labels.combined.tsv");
  ::testing::internal::CaptureStderr();
  const Dataset d = LoadDataset(root_, EveryOther());
  ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(d.scannet->nyu40_of_raw.at(2), 5);
}

TEST_F(ScanNetExport, BrokenExportsFailNamingTheFile) {
  ::testing::internal::CaptureStderr();
  fs::remove(root_ / "scannetv2-labels.combined.tsv");
  ExpectError([&] { LoadDataset(root_); }, "scannetv2-labels.combined.tsv", "missing",
              "label-filt");
  fs::remove_all(root_ / "label-filt");
  EXPECT_FALSE(LoadDataset(root_).class_map);  // no labels: no tsv needed

  WriteFileAtomic(root_ / "intrinsic" / "intrinsic_color.txt",
                  "nan 0 3.5 0\n0 11 2.5 0\n0 0 1 0\n0 0 0 1\n");
  ExpectError([&] { LoadDataset(root_); }, "intrinsic_color.txt", "NaN");
  fs::remove(root_ / "intrinsic" / "intrinsic_color.txt");
  ExpectError([&] { LoadDataset(root_); }, "intrinsic_color.txt", "missing");
  WriteFileAtomic(root_ / "intrinsic" / "intrinsic_color.txt",
                  "10 0 3.5 0\n0 11 2.5 0\n0 0 1 0\n0 0 0 1\n");

  WriteFileAtomic(root_ / "pose" / "3.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n");
  ExpectError([&] { LoadDataset(root_); }, "pose/3.txt", "4x4", "3 lines");
  WriteFileAtomic(root_ / "pose" / "3.txt", "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  ExpectError([&] { LoadDataset(root_); }, "pose/3.txt", "rigid");
  fs::remove(root_ / "pose" / "3.txt");
  ExpectError([&] { LoadDataset(root_); }, "pose/3.txt", "missing", "3.jpg");
  ::testing::internal::GetCapturedStderr();

  DatasetOptions o;
  o.format = "scannet";
  ExpectError([&] { LoadDataset(root_.parent_path(), o); }, "color", "not found");
}

}  // namespace
}  // namespace sg
