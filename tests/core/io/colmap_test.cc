#include "core/io/colmap.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

#include "core/error.h"
#include "core/io/file.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

using testing::ExpectError;

namespace fs = std::filesystem;

// A small model with values that only survive a round trip when written at full precision.
ColmapModel MakeModel() {
  ColmapModel m;
  m.cameras[1] = {1, "PINHOLE", 640, 480, {500.1, 501.0 / 3.0, 320.5, 239.75}};
  m.cameras[2] = {2, "SIMPLE_PINHOLE", 100, 80, {0.1 + 0.2, 50, 40}};
  m.cameras[7] = {7, "OPENCV", 1920, 1080, {1000, 1001, 960, 540, -0.1, 0.01, 1e-300, -2.5e-5}};

  ColmapImage a;
  a.id = 1;
  a.q = Eigen::Quaterniond(0.9, 0.1, -0.3, 1.0 / 7.0);
  a.t = Eigen::Vector3d(1.0 / 3.0, -2.0, 1e-17);
  a.camera_id = 1;
  a.name = "frame_00001.png";
  a.points2d = {{10.25, 20.5}, {1.0 / 9.0, 479.999}, {0, 0}};
  a.point3d_ids = {5, -1, 9};
  m.images[1] = a;

  ColmapImage b;
  b.id = 4;
  b.q = Eigen::Quaterniond(1, 0, 0, 0);
  b.t = Eigen::Vector3d(0, 0, 4);
  b.camera_id = 7;
  b.name = "sub dir/frame 2.jpg";  // a folder and a blank inside the name
  b.points2d = {{3, 4}};
  b.point3d_ids = {5};
  m.images[4] = b;

  ColmapImage c;
  c.id = 9;
  c.camera_id = 2;
  c.name = "empty.png";  // no observations: an empty second line in images.txt
  m.images[9] = c;

  ColmapPoint3D p;
  p.id = 5;
  p.xyz = Eigen::Vector3d(0.1, -0.2, 1.0 / 3.0);
  p.rgb = {255, 0, 128};
  p.error = 0.123456789012345678;
  p.track = {{1, 0}, {4, 0}};
  m.points[5] = p;
  ColmapPoint3D q;
  q.id = int64_t{1} << 40;
  q.xyz = Eigen::Vector3d(-1e10, 2e-10, 3);
  q.rgb = {1, 2, 3};
  q.error = 0;
  q.track = {{1, 2}};
  m.points[q.id] = q;
  ColmapPoint3D r;  // a point without a track
  r.id = 9;
  r.xyz = Eigen::Vector3d(1, 2, 3);
  m.points[9] = r;
  return m;
}

void ExpectSameModel(const ColmapModel& a, const ColmapModel& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (const auto& [id, c] : a.cameras) {
    ASSERT_TRUE(b.cameras.count(id)) << id;
    const ColmapCamera& d = b.cameras.at(id);
    EXPECT_EQ(c.id, d.id);
    EXPECT_EQ(c.model, d.model);
    EXPECT_EQ(c.width, d.width);
    EXPECT_EQ(c.height, d.height);
    EXPECT_EQ(c.params, d.params) << "camera " << id;
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (const auto& [id, im] : a.images) {
    ASSERT_TRUE(b.images.count(id)) << id;
    const ColmapImage& jm = b.images.at(id);
    EXPECT_EQ(im.id, jm.id);
    EXPECT_EQ(im.q.coeffs(), jm.q.coeffs()) << "image " << id;
    EXPECT_EQ(im.t, jm.t) << "image " << id;
    EXPECT_EQ(im.camera_id, jm.camera_id);
    EXPECT_EQ(im.name, jm.name);
    EXPECT_EQ(im.points2d, jm.points2d) << "image " << id;
    EXPECT_EQ(im.point3d_ids, jm.point3d_ids);
  }
  ASSERT_EQ(a.points.size(), b.points.size());
  for (const auto& [id, p] : a.points) {
    ASSERT_TRUE(b.points.count(id)) << id;
    const ColmapPoint3D& q = b.points.at(id);
    EXPECT_EQ(p.id, q.id);
    EXPECT_EQ(p.xyz, q.xyz) << "point " << id;
    EXPECT_EQ(p.rgb, q.rgb);
    EXPECT_EQ(p.error, q.error);
    EXPECT_EQ(p.track, q.track);
  }
}

class ColmapTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("colmap"); }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes a text model from the three files' data lines.
  void WriteText(const std::string& cameras, const std::string& images, const std::string& points) {
    WriteFileAtomic(dir_ / "cameras.txt", "# Camera list\n" + cameras);
    WriteFileAtomic(dir_ / "images.txt", "# Image list\n# two lines each\n" + images);
    WriteFileAtomic(dir_ / "points3D.txt", "# Point list\n" + points);
  }

  fs::path dir_;
};

TEST_F(ColmapTest, TextRoundTripIsExact) {
  const ColmapModel m = MakeModel();
  WriteColmapText(m, dir_);
  ExpectSameModel(m, ReadColmapText(dir_));
  ExpectSameModel(m, ReadColmapModel(dir_));  // only .txt present
}

TEST_F(ColmapTest, BinaryRoundTripIsExact) {
  const ColmapModel m = MakeModel();
  WriteColmapBinary(m, dir_);
  ExpectSameModel(m, ReadColmapBinary(dir_));
  ExpectSameModel(m, ReadColmapModel(dir_));
}

TEST_F(ColmapTest, TextAndBinaryAgree) {
  const ColmapModel m = MakeModel();
  WriteColmapText(m, dir_ / "txt");
  WriteColmapBinary(ReadColmapText(dir_ / "txt"), dir_ / "bin");
  WriteColmapText(ReadColmapBinary(dir_ / "bin"), dir_ / "txt2");
  ExpectSameModel(ReadColmapText(dir_ / "txt"), ReadColmapBinary(dir_ / "bin"));
  EXPECT_EQ(ReadFileBytes(dir_ / "txt" / "images.txt"),
            ReadFileBytes(dir_ / "txt2" / "images.txt"));
  EXPECT_EQ(ReadFileBytes(dir_ / "txt" / "points3D.txt"),
            ReadFileBytes(dir_ / "txt2" / "points3D.txt"));
}

TEST_F(ColmapTest, BinaryLayoutMatchesColmap) {
  ColmapModel m;
  m.cameras[3] = {3, "SIMPLE_PINHOLE", 10, 20, {5, 6, 7}};
  WriteColmapBinary(m, dir_);
  const std::string bytes = ReadFileBytes(dir_ / "cameras.bin");
  ASSERT_EQ(bytes.size(), 8u + 4 + 4 + 8 + 8 + 3 * 8);
  uint64_t count;
  int32_t id, model_id;
  uint64_t width;
  double f;
  std::memcpy(&count, bytes.data(), 8);
  std::memcpy(&id, bytes.data() + 8, 4);
  std::memcpy(&model_id, bytes.data() + 12, 4);
  std::memcpy(&width, bytes.data() + 16, 8);
  std::memcpy(&f, bytes.data() + 32, 8);
  EXPECT_EQ(count, 1u);
  EXPECT_EQ(id, 3);
  EXPECT_EQ(model_id, 0);
  EXPECT_EQ(width, 10u);
  EXPECT_EQ(f, 5.0);
}

TEST_F(ColmapTest, PrefersBinaryWhenComplete) {
  ColmapModel text = MakeModel();
  ColmapModel binary = MakeModel();
  binary.cameras[1].params[0] = 123;
  WriteColmapText(text, dir_);
  WriteColmapBinary(binary, dir_);
  EXPECT_EQ(ReadColmapModel(dir_).cameras.at(1).params[0], 123);
  fs::remove(dir_ / "points3D.bin");  // incomplete binary model: falls back to text
  EXPECT_EQ(ReadColmapModel(dir_).cameras.at(1).params[0], 500.1);
  fs::remove(dir_ / "images.txt");
  ExpectError([&] { ReadColmapModel(dir_); }, dir_.string(), "no complete COLMAP model");
  ExpectError([&] { ReadColmapModel(dir_ / "nope"); }, "nope", "not found");
}

TEST_F(ColmapTest, ToPinholeCamera) {
  const ColmapModel m = MakeModel();
  const Camera p = ToPinholeCamera(m.cameras.at(1), "cameras.txt");
  EXPECT_EQ(p.width, 640);
  EXPECT_EQ(p.height, 480);
  EXPECT_EQ(p.fx, 500.1);
  EXPECT_EQ(p.fy, 501.0 / 3.0);
  EXPECT_EQ(p.cx, 320.5);
  EXPECT_EQ(p.cy, 239.75);
  const Camera s = ToPinholeCamera(m.cameras.at(2), "cameras.txt");
  EXPECT_EQ(s.fx, 0.1 + 0.2);
  EXPECT_EQ(s.fy, 0.1 + 0.2);
  EXPECT_EQ(s.cx, 50);
  EXPECT_EQ(s.cy, 40);
  ExpectError([&] { ToPinholeCamera(m.cameras.at(7), "sparse/cameras.bin"); }, "sparse/cameras.bin",
              "undistort");
  ExpectError([&] { ToPinholeCamera(m.cameras.at(7), "sparse/cameras.bin"); }, "sparse/cameras.bin",
              "OPENCV");
  ColmapCamera bad = m.cameras.at(1);
  bad.params.pop_back();
  ExpectError([&] { ToPinholeCamera(bad, "x.txt"); }, "x.txt", "parameters");
  bad = m.cameras.at(1);
  bad.params[0] = -1;
  ExpectError([&] { ToPinholeCamera(bad, "x.txt"); }, "x.txt", "focal length");
}

TEST_F(ColmapTest, ReadsHandWrittenText) {
  WriteText("1 SIMPLE_RADIAL 100 50 60 50 25 0.01\n\n",
            "3 1 0 0 0 0 0 0 1 a.png\n1.5 2.5 7 3 4 -1\n"
            "\n"  // a blank line between images is skipped
            "5 1 0 0 0 1 2 3 1 b.png\n\n",
            "7 1 2 3 10 20 30 0.5 3 0\n");
  const ColmapModel m = ReadColmapText(dir_);
  ASSERT_EQ(m.images.size(), 2u);
  EXPECT_EQ(m.cameras.at(1).model, "SIMPLE_RADIAL");
  EXPECT_EQ(m.images.at(3).points2d.size(), 2u);
  EXPECT_EQ(m.images.at(3).point3d_ids[0], 7);
  EXPECT_TRUE(m.images.at(5).points2d.empty());
  EXPECT_EQ(m.images.at(5).t, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(m.points.at(7).track, (std::vector<std::pair<int, int>>{{3, 0}}));
}

TEST_F(ColmapTest, RejectsMalformedText) {
  const std::string cameras = "1 PINHOLE 100 100 50 50 50 50\n";
  const std::string images = "1 1 0 0 0 0 0 0 1 a.png\n1 2 -1\n";
  const std::string points = "4 1 2 3 0 0 0 0.1 1 0\n";
  WriteText(cameras, images, points);
  ASSERT_NO_THROW(ReadColmapText(dir_));

  WriteText("1 PINHOLE 100 100 50 50 50\n", images, points);
  ExpectError([&] { ReadColmapText(dir_); }, "cameras.txt:2", "takes 4 parameters, found 3");
  WriteText("1 FANCY 100 100 50 50 50\n", images, points);
  ExpectError([&] { ReadColmapText(dir_); }, "cameras.txt:2", "unknown camera model 'FANCY'");
  WriteText("1 PINHOLE 100 x 50 50 50 50\n", images, points);
  ExpectError([&] { ReadColmapText(dir_); }, "cameras.txt:2", "height 'x' is not an integer");
  WriteText(cameras + cameras, images, points);
  ExpectError([&] { ReadColmapText(dir_); }, "cameras.txt:3", "appears twice");

  WriteText(cameras, "1 1 0 0 0 0 0 0 99 a.png\n\n", points);
  ExpectError([&] { ReadColmapText(dir_); }, "images.txt:3", "camera id 99 does not exist");
  WriteText(cameras, "1 1 0 0 0 0 0 0 1\n\n", points);
  ExpectError([&] { ReadColmapText(dir_); }, "images.txt:3", "name");
  WriteText(cameras, "1 1 0 0 0 0 0 0 1 a.png\n1 2\n", points);
  ExpectError([&] { ReadColmapText(dir_); }, "images.txt:4", "missing point3D id");
  WriteText(cameras, "1 1 0 0 0 0 0 nan 1 a.png\n\n", points);
  ExpectError([&] { ReadColmapText(dir_); }, "images.txt:3", "not finite");
  WriteText(cameras, images + images, points);
  ExpectError([&] { ReadColmapText(dir_); }, "images.txt:5", "appears twice");

  WriteText(cameras, images, "4 1 nan 3 0 0 0 0.1 1 0\n");
  ExpectError([&] { ReadColmapText(dir_); }, "points3D.txt:2", "coordinate is not finite");
  WriteText(cameras, images, "4 1 inf 3 0 0 0 0.1 1 0\n");
  ExpectError([&] { ReadColmapText(dir_); }, "points3D.txt:2", "not finite");
  WriteText(cameras, images, "4 1 2 3 0 0 0 0.1 2 0\n");
  ExpectError([&] { ReadColmapText(dir_); }, "points3D.txt:2", "image id 2");
  WriteText(cameras, images, "4 1 2 3 0 0 0 0.1 1 1\n");
  ExpectError([&] { ReadColmapText(dir_); }, "points3D.txt:2", "point2D 1");
  WriteText(cameras, images, "4 1 2 3 0 0 300 0.1 1 0\n");
  ExpectError([&] { ReadColmapText(dir_); }, "points3D.txt:2", "outside 0..255");
  WriteText(cameras, images, "4 1 2 3 0 0 0 0.1 1\n");
  ExpectError([&] { ReadColmapText(dir_); }, "points3D.txt:2", "missing");

  WriteText(cameras, images, points);
  fs::remove(dir_ / "points3D.txt");
  ExpectError([&] { ReadColmapText(dir_); }, "points3D.txt", "not found");
}

TEST_F(ColmapTest, RejectsMalformedBinary) {
  const ColmapModel m = MakeModel();
  WriteColmapBinary(m, dir_);
  const std::string cameras = ReadFileBytes(dir_ / "cameras.bin");
  const std::string images = ReadFileBytes(dir_ / "images.bin");
  const std::string points = ReadFileBytes(dir_ / "points3D.bin");
  auto restore = [&] {
    WriteFileAtomic(dir_ / "cameras.bin", cameras);
    WriteFileAtomic(dir_ / "images.bin", images);
    WriteFileAtomic(dir_ / "points3D.bin", points);
  };

  // Truncation anywhere inside a file.
  for (size_t cut : {size_t{3}, size_t{20}, images.size() / 2, images.size() - 1}) {
    WriteFileAtomic(dir_ / "images.bin", images.substr(0, cut));
    ExpectError([&] { ReadColmapBinary(dir_); }, "images.bin", "");
  }
  restore();
  WriteFileAtomic(dir_ / "points3D.bin", points.substr(0, points.size() - 4));
  ExpectError([&] { ReadColmapBinary(dir_); }, "points3D.bin", "truncated");
  restore();
  WriteFileAtomic(dir_ / "cameras.bin", cameras + "x");
  ExpectError([&] { ReadColmapBinary(dir_); }, "cameras.bin", "unexpected bytes");

  // Garbled counts must be refused before any allocation.
  restore();
  for (uint64_t count : {uint64_t{1} << 40, std::numeric_limits<uint64_t>::max()}) {
    std::string garbled = points;
    std::memcpy(garbled.data(), &count, 8);
    WriteFileAtomic(dir_ / "points3D.bin", garbled);
    ExpectError([&] { ReadColmapBinary(dir_); }, "points3D.bin", "truncated or corrupt");
  }
  restore();
  {
    // The first image's points2D count sits after id, pose, camera id and name.
    std::string garbled = images;
    const size_t at = 8 + 4 + 56 + 4 + m.images.at(1).name.size() + 1;
    const uint64_t huge = uint64_t{1} << 60;
    std::memcpy(garbled.data() + at, &huge, 8);
    WriteFileAtomic(dir_ / "images.bin", garbled);
    ExpectError([&] { ReadColmapBinary(dir_); }, "images.bin", "points2D count");
  }
  restore();
  {
    std::string garbled = cameras;
    const int32_t model_id = 42;
    std::memcpy(garbled.data() + 12, &model_id, 4);
    WriteFileAtomic(dir_ / "cameras.bin", garbled);
    ExpectError([&] { ReadColmapBinary(dir_); }, "cameras.bin", "unknown camera model id 42");
  }
  restore();
  {
    std::string garbled = images;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::memcpy(garbled.data() + 8 + 4 + 8 * 5, &nan, 8);  // t.y of the first image
    WriteFileAtomic(dir_ / "images.bin", garbled);
    ExpectError([&] { ReadColmapBinary(dir_); }, "images.bin", "non-finite pose");
  }
  restore();
  {
    std::string garbled = images;
    const int32_t camera_id = 1234;
    std::memcpy(garbled.data() + 8 + 4 + 56, &camera_id, 4);
    WriteFileAtomic(dir_ / "images.bin", garbled);
    ExpectError([&] { ReadColmapBinary(dir_); }, "images.bin", "camera id 1234 does not exist");
  }
  restore();
  fs::remove(dir_ / "cameras.bin");
  ExpectError([&] { ReadColmapBinary(dir_); }, "cameras.bin", "not found");
}

TEST_F(ColmapTest, WritersRefuseInconsistentModels) {
  ColmapModel m = MakeModel();
  m.images[1].camera_id = 3;
  ExpectError([&] { WriteColmapText(m, dir_); }, "images", "camera id 3 does not exist");
  m = MakeModel();
  m.cameras[1].params.push_back(1);
  ExpectError([&] { WriteColmapBinary(m, dir_); }, "cameras", "takes 4 parameters");
  m = MakeModel();
  m.points[5].track.push_back({9, 0});  // image 9 has no observations
  ExpectError([&] { WriteColmapBinary(m, dir_); }, "points3D", "point2D 0 of image 9");
  m = MakeModel();
  m.images[1].point3d_ids.pop_back();
  ExpectError([&] { WriteColmapText(m, dir_); }, "images", "point3D ids");
  m = MakeModel();
  m.images[1].name = "a\nb";
  ExpectError([&] { WriteColmapText(m, dir_); }, "images", "line break");
  EXPECT_FALSE(fs::exists(dir_ / "cameras.txt"));
}

}  // namespace
}  // namespace sg
