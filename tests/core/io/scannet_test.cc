// ScanNet's files on hand-written input: matrices as reader.py writes them (with -inf rows),
// intrinsics errors, the label tsv, label-filt mapping, depth in millimetres and meshes in
// ScanNet's PLY header (uchar colours with alpha, a ushort label, a face list).
#include "core/io/scannet.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>

#include "core/io/file.h"
#include "core/io/image.h"
#include "core/io/ply.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

using testing::ExpectError;

class ScanNetFiles : public ::testing::Test {
 protected:
  void SetUp() override { root_ = testing::MakeTempDir("scannet_io"); }
  void TearDown() override { fs::remove_all(root_); }
  fs::path Write(const std::string& name, const std::string& text) {
    WriteFileAtomic(root_ / name, text);
    return root_ / name;
  }
  fs::path root_;
};

TEST_F(ScanNetFiles, ClassesAreTheBenchmarksTwenty) {
  EXPECT_EQ(ScanNetClassNames()[0], "wall");
  EXPECT_EQ(ScanNetClassNames()[15], "shower curtain");
  EXPECT_EQ(ScanNetClassNames()[19], "otherfurniture");
  EXPECT_EQ(ScanNetClassOfNyu40(1), 0);
  EXPECT_EQ(ScanNetClassOfNyu40(39), 19);
  EXPECT_EQ(ScanNetClassOfNyu40(13), -1);  // blinds: not a benchmark class
  EXPECT_EQ(ScanNetClassOfNyu40(0), -1);
}

TEST_F(ScanNetFiles, MatricesReadAsWrittenIncludingLostTracking) {
  const Eigen::Matrix4d m = ReadScanNetMatrix(
      Write("pose.txt", "0.5 0 0 1.25\n0 1 0 -2\n0 0 1 3\n0 0 0 1\n\n"));  // a trailing blank line
  EXPECT_DOUBLE_EQ(m(0, 0), 0.5);
  EXPECT_DOUBLE_EQ(m(0, 3), 1.25);
  EXPECT_DOUBLE_EQ(m(1, 3), -2);
  EXPECT_TRUE(IsFinitePose(m));
  const Eigen::Matrix4d lost =
      ReadScanNetMatrix(Write("lost.txt",
                              "-inf -inf -inf -inf\n-inf -inf -inf -inf\n-inf -inf -inf -inf\n"
                              "-inf -inf -inf -inf\n"));
  EXPECT_TRUE(std::isinf(lost(2, 1)));
  EXPECT_FALSE(IsFinitePose(lost));
  EXPECT_FALSE(IsFinitePose(ReadScanNetMatrix(Write("nan.txt",
                                                    "1 0 0 nan\n0 1 0 0\n0 0 1 0\n"
                                                    "0 0 0 1\n"))));
  Eigen::Matrix4d round = Eigen::Matrix4d::Identity();
  round(0, 3) = 0.123456789;
  WriteScanNetMatrix(root_ / "round.txt", round);
  EXPECT_NEAR(ReadScanNetMatrix(root_ / "round.txt")(0, 3), 0.123456789, 1e-9);
}

TEST_F(ScanNetFiles, MatrixShapeErrorsNameTheFile) {
  ExpectError([&] { ReadScanNetMatrix(Write("three.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n")); },
              "three.txt", "4x4", "3 lines");
  ExpectError([&] { ReadScanNetMatrix(Write("short.txt", "1 0 0 0\n0 1 0\n0 0 1 0\n0 0 0 1\n")); },
              "short.txt", "line 2 has 3 numbers");
  ExpectError(
      [&] { ReadScanNetMatrix(Write("long.txt", "1 0 0 0 9\n0 1 0 0\n0 0 1 0\n0 0 0 1\n")); },
      "long.txt", "more than 4");
  ExpectError(
      [&] { ReadScanNetMatrix(Write("word.txt", "1 0 0 0\n0 one 0 0\n0 0 1 0\n0 0 0 1\n")); },
      "word.txt", "'one' is not a number");
  ExpectError([&] { ReadScanNetMatrix(root_ / "absent.txt"); }, "absent.txt");
}

TEST_F(ScanNetFiles, IntrinsicsAreTheColourCamerasAndMustBeFinite) {
  const ScanNetIntrinsics k = ReadScanNetIntrinsics(
      Write("k.txt", "1169.6 0 646.3 0\n0 1167.1 489.9 0\n0 0 1 0\n0 0 0 1\n"));
  EXPECT_DOUBLE_EQ(k.fx, 1169.6);
  EXPECT_DOUBLE_EQ(k.fy, 1167.1);
  EXPECT_DOUBLE_EQ(k.cx, 646.3);
  EXPECT_DOUBLE_EQ(k.cy, 489.9);
  ExpectError(
      [&] {
        ReadScanNetIntrinsics(Write("nan.txt", "nan 0 646 0\n0 1167 489 0\n0 0 1 0\n0 0 0 1\n"));
      },
      "nan.txt", "NaN");
  ExpectError(
      [&] {
        ReadScanNetIntrinsics(Write("zero.txt", "0 0 646 0\n0 1167 489 0\n0 0 1 0\n0 0 0 1\n"));
      },
      "zero.txt", "focal lengths must be positive");
}

TEST_F(ScanNetFiles, LabelTsvMapsRawIdsToNyu40ByColumnName) {
  // The release's column order, abridged: id is the first column, nyu40id the fifth.
  const fs::path tsv = Write("labels.tsv",
                             "id\traw_category\tcategory\tcount\tnyu40id\tnyu40class\n"
                             "1\twall\twall\t8277\t1\twall\n"
                             "2\tchair\tchair\t4646\t5\tchair\n"
                             "22\tceiling\tceiling\t1\t22\tceiling\n"
                             "40\tobject\tobject\t1\t\t\n");
  const std::map<int, int> m = ReadScanNetLabelTsv(tsv);
  ASSERT_EQ(m.size(), 4u);
  EXPECT_EQ(m.at(1), 1);
  EXPECT_EQ(m.at(2), 5);
  EXPECT_EQ(m.at(22), 22);
  EXPECT_EQ(m.at(40), 0);  // an empty nyu40id: no class
  ExpectError([&] { ReadScanNetLabelTsv(Write("no_nyu.tsv", "id\tcategory\n1\twall\n")); },
              "no_nyu.tsv", "'nyu40id'");
  ExpectError([&] { ReadScanNetLabelTsv(Write("bad.tsv", "id\tnyu40id\n1\twall\n")); }, "bad.tsv",
              "line 2", "nyu40id 'wall'");
  ExpectError([&] { ReadScanNetLabelTsv(Write("twice.tsv", "id\tnyu40id\n1\t1\n1\t2\n")); },
              "twice.tsv", "id 1 appears twice");
  // The writer's file reads back.
  WriteScanNetLabelTsv(root_ / "written.tsv", {{3, "desk lamp", 39, "otherfurniture"}});
  EXPECT_EQ(ReadScanNetLabelTsv(root_ / "written.tsv").at(3), 39);
}

TEST_F(ScanNetFiles, LabelMappingIgnoresUnannotatedOtherClassesAndUnknownIds) {
  const std::map<int, int> nyu40_of_raw = {{1, 1}, {2, 5}, {22, 22}};
  // Raw ids: 0 unannotated, 1 wall, 2 chair, 22 ceiling (no benchmark class), 999 not in the tsv.
  cv::Mat raw = (cv::Mat_<int32_t>(2, 4) << 0, 1, 1, 2, 22, 999, 999, 1);
  UnmappedLabels unmapped;
  const cv::Mat out = MapScanNetLabels(raw, nyu40_of_raw, 255, &unmapped);
  const cv::Mat expected = (cv::Mat_<int32_t>(2, 4) << 255, 0, 0, 4, 255, 255, 255, 0);
  EXPECT_EQ(cv::countNonZero(out != expected), 0);
  EXPECT_EQ(unmapped.ids, std::set<int>{999});
  EXPECT_EQ(unmapped.pixels, 2);
}

TEST_F(ScanNetFiles, DepthIsMillimetres) {
  cv::Mat metres = (cv::Mat_<float>(1, 3) << 0.0f, 1.5f, 2.25f);
  WriteScanNetDepth(root_ / "d.png", metres);
  const cv::Mat mm = ReadLabelImage(root_ / "d.png");
  EXPECT_EQ(mm.at<int32_t>(0, 1), 1500);
  const cv::Mat back = ReadScanNetDepth(root_ / "d.png");
  EXPECT_FLOAT_EQ(back.at<float>(0, 2), 2.25f);
  EXPECT_FLOAT_EQ(back.at<float>(0, 0), 0.0f);
}

// A PLY exactly as ScanNet's vh_clean_2.labels.ply begins: float xyz, uchar rgba, ushort label,
// then a face element with a uchar-int list.
TEST_F(ScanNetFiles, MeshInScanNetsPlyHeaderReads) {
  std::string bytes =
      "ply\nformat binary_little_endian 1.0\ncomment VCGLIB generated\nelement vertex 2\n"
      "property float x\nproperty float y\nproperty float z\nproperty uchar red\n"
      "property uchar green\nproperty uchar blue\nproperty uchar alpha\nproperty ushort label\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  auto put = [&](const void* p, size_t n) { bytes.append(static_cast<const char*>(p), n); };
  const float xyz[2][3] = {{1.5f, -2.0f, 0.25f}, {0.0f, 3.0f, 1.0f}};
  const uint8_t rgba[2][4] = {{255, 0, 51, 255}, {0, 128, 255, 255}};
  const uint16_t label[2] = {5, 39};
  for (int v = 0; v < 2; ++v) {
    put(xyz[v], 12);
    put(rgba[v], 4);
    put(&label[v], 2);
  }
  const uint8_t three = 3;
  const int32_t face[3] = {0, 1, 0};
  put(&three, 1);
  put(face, 12);
  WriteFileAtomic(root_ / "scene_vh_clean_2.labels.ply", bytes);
  const ScanNetMesh mesh = ReadScanNetMesh(root_ / "scene_vh_clean_2.labels.ply");
  ASSERT_EQ(mesh.points.size(), 2u);
  EXPECT_EQ(mesh.points[0], Eigen::Vector3f(1.5f, -2.0f, 0.25f));
  EXPECT_NEAR(mesh.colors[0][2], 0.2f, 1e-6);
  EXPECT_NEAR(mesh.colors[1][1], 128 / 255.0f, 1e-6);
  EXPECT_EQ(mesh.labels, (std::vector<int>{5, 39}));

  // The writer's meshes read back, with and without labels.
  WriteScanNetMesh(root_ / "written.ply", mesh);
  const ScanNetMesh back = ReadScanNetMesh(root_ / "written.ply");
  EXPECT_EQ(back.points, mesh.points);
  EXPECT_EQ(back.labels, mesh.labels);
  ScanNetMesh unlabelled = mesh;
  unlabelled.labels.clear();
  WriteScanNetMesh(root_ / "unlabelled.ply", unlabelled);
  EXPECT_TRUE(ReadScanNetMesh(root_ / "unlabelled.ply").labels.empty());
  EXPECT_EQ(ReadPlyVertexTable(root_ / "unlabelled.ply").types[3], "uchar");

  // A mesh without colours is refused, naming the property.
  PlyVertexTable t;
  t.names = {"x", "y", "z"};
  t.types = {"float", "float", "float"};
  t.count = 1;
  t.values = {0, 0, 0};
  WritePlyVertexTable(root_ / "bare.ply", t);
  ExpectError([&] { ReadScanNetMesh(root_ / "bare.ply"); }, "bare.ply", "'red' is missing");
  t.types[0] = "uchar";
  t.values[0] = 300;
  ExpectError([&] { WritePlyVertexTable(root_ / "overflow.ply", t); }, "overflow.ply",
              "does not fit type 'uchar'");
}

}  // namespace
}  // namespace sg
