#include "core/io/blender.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/image.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

using testing::ExpectError;

namespace fs = std::filesystem;
using nlohmann::json;

// Camera-to-world, OpenGL axes, as Blender stores it.
json Matrix(const Eigen::Matrix4d& m) {
  json rows = json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

Eigen::Matrix4d Translation(double x, double y, double z) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topRightCorner<3, 1>() = Eigen::Vector3d(x, y, z);
  return m;
}

// A camera at (4, 0, 0) looking at the origin with world z up, in OpenGL axes: it looks along its
// -z, so its z axis is +x; its y axis is the world's up.
Eigen::Matrix4d OnXAxis() {
  Eigen::Matrix4d m = Translation(4, 0, 0);
  m.col(0).head<3>() = Eigen::Vector3d(0, 1, 0);
  m.col(1).head<3>() = Eigen::Vector3d(0, 0, 1);
  m.col(2).head<3>() = Eigen::Vector3d(1, 0, 0);
  return m;
}

class BlenderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::MakeTempDir("blender");
    // 4x3 RGBA: opaque red, fully transparent, and 20% opaque green pixels.
    cv::Mat rgba(3, 4, CV_8UC4, cv::Scalar(255, 0, 0, 255));
    rgba.at<cv::Vec4b>(0, 1) = cv::Vec4b(0, 0, 255, 0);
    rgba.at<cv::Vec4b>(2, 3) = cv::Vec4b(0, 255, 0, 51);
    fs::create_directories(dir_ / "train");
    WritePng(dir_ / "train" / "r_0.png", rgba);
    WritePng(dir_ / "train" / "r_1.png", rgba);
  }
  void TearDown() override { fs::remove_all(dir_); }

  json Transforms() const {
    json j;
    j["camera_angle_x"] = 1.0;
    j["frames"] = json::array();
    j["frames"].push_back({{"file_path", "./train/r_0"},
                           {"rotation", 0.1},
                           {"transform_matrix", Matrix(Translation(0, 0, 4))}});
    j["frames"].push_back(
        {{"file_path", "train/r_1.png"}, {"transform_matrix", Matrix(OnXAxis())}});
    return j;
  }
  fs::path Write(const json& j, const std::string& name = "transforms_train.json") const {
    WriteFileAtomic(dir_ / name, j.dump(2));
    return dir_ / name;
  }

  fs::path dir_;
};

TEST_F(BlenderTest, IntrinsicsFromCameraAngle) {
  const std::vector<View> views = ReadBlenderTransforms(Write(Transforms()));
  ASSERT_EQ(views.size(), 2u);
  for (const View& v : views) {
    EXPECT_EQ(v.camera.width, 4);
    EXPECT_EQ(v.camera.height, 3);
    EXPECT_DOUBLE_EQ(v.camera.fx, 0.5 * 4 / std::tan(0.5));
    EXPECT_DOUBLE_EQ(v.camera.fy, v.camera.fx);
    EXPECT_DOUBLE_EQ(v.camera.cx, 2.0);
    EXPECT_DOUBLE_EQ(v.camera.cy, 1.5);
  }
  EXPECT_EQ(views[0].name, "r_0");
  EXPECT_EQ(views[1].name, "r_1");
  EXPECT_EQ(views[0].image_path, dir_ / "train" / "r_0.png");  // ".png" appended
  EXPECT_EQ(views[1].image_path, dir_ / "train" / "r_1.png");

  json j = Transforms();
  j["camera_angle_y"] = 0.8;
  const std::vector<View> with_y = ReadBlenderTransforms(Write(j));
  EXPECT_DOUBLE_EQ(with_y[0].camera.fy, 0.5 * 3 / std::tan(0.4));
}

TEST_F(BlenderTest, IntrinsicsFromFocalLengths) {
  json j = Transforms();
  j.erase("camera_angle_x");
  j["fl_x"] = 5.5;
  j["fl_y"] = 6.5;
  j["cx"] = 1.75;
  j["cy"] = 1.25;
  j["w"] = 4;
  j["h"] = 3;
  j["k1"] = 0.0;  // zero distortion, as instant-ngp writes it, is accepted
  const std::vector<View> views = ReadBlenderTransforms(Write(j), {{1, 1, 1}, false});
  const Camera& c = views[1].camera;
  EXPECT_EQ(c.width, 4);
  EXPECT_EQ(c.height, 3);
  EXPECT_EQ(c.fx, 5.5);
  EXPECT_EQ(c.fy, 6.5);
  EXPECT_EQ(c.cx, 1.75);
  EXPECT_EQ(c.cy, 1.25);
  EXPECT_TRUE(views[0].rgb.empty());

  j["w"] = 8;  // disagrees with the images
  ExpectError([&] { ReadBlenderTransforms(Write(j)); }, "r_0.png", "expected 8x3");
  j["w"] = 4;
  j["k1"] = 0.1;
  ExpectError([&] { ReadBlenderTransforms(Write(j)); }, "transforms_train.json", "undistort");
}

TEST_F(BlenderTest, ConvertsOpenGlCameraToWorldIntoOpenCvWorldToCamera) {
  const std::vector<View> views = ReadBlenderTransforms(Write(Transforms()), {{1, 1, 1}, false});
  for (const View& v : views) {
    const Eigen::Vector3d origin = v.pose.ToCamera(Eigen::Vector3d::Zero());
    EXPECT_NEAR(origin.x(), 0, 1e-12);
    EXPECT_NEAR(origin.y(), 0, 1e-12);
    EXPECT_NEAR(origin.z(), 4, 1e-12);  // in front of the camera
    const Eigen::Vector2d pixel = ProjectToPixel(v.camera, origin);
    EXPECT_NEAR(pixel.x(), 2.0, 1e-12);
    EXPECT_NEAR(pixel.y(), 1.5, 1e-12);
    EXPECT_NEAR((v.pose.R * v.pose.R.transpose() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  }
  // Camera on +z: world x is to the right (+x in the image), world y is up (-y in the image).
  const Pose& p = views[0].pose;
  EXPECT_NEAR((p.Center() - Eigen::Vector3d(0, 0, 4)).norm(), 0, 1e-12);
  EXPECT_GT(p.ToCamera(Eigen::Vector3d(1, 0, 0)).x(), 0);
  EXPECT_LT(p.ToCamera(Eigen::Vector3d(0, 1, 0)).y(), 0);
  // Camera on +x with z up: the same pose as LookAt in OpenCV axes.
  const Pose expected = Pose::LookAt({4, 0, 0}, {0, 0, 0}, {0, 0, 1});
  EXPECT_NEAR((views[1].pose.R - expected.R).norm(), 0, 1e-12);
  EXPECT_NEAR((views[1].pose.t - expected.t).norm(), 0, 1e-12);
}

TEST_F(BlenderTest, CompositesAlphaOnTheBackground) {
  const fs::path path = Write(Transforms());
  const std::vector<View> black = ReadBlenderTransforms(path, {{0, 0, 0}, true});
  const std::vector<View> white = ReadBlenderTransforms(path, {{1, 1, 1}, true});
  ASSERT_EQ(black[0].rgb.type(), CV_32FC3);
  ASSERT_EQ(black[0].alpha.type(), CV_32FC1);
  ASSERT_EQ(black[0].rgb.size(), cv::Size(4, 3));
  const auto b = [&](int r, int c) { return black[0].rgb.at<cv::Vec3f>(r, c); };
  const auto w = [&](int r, int c) { return white[0].rgb.at<cv::Vec3f>(r, c); };
  EXPECT_EQ(b(0, 0), cv::Vec3f(1, 0, 0));  // opaque: the same on both backgrounds
  EXPECT_EQ(w(0, 0), cv::Vec3f(1, 0, 0));
  EXPECT_EQ(b(0, 1), cv::Vec3f(0, 0, 0));  // transparent: the background
  EXPECT_EQ(w(0, 1), cv::Vec3f(1, 1, 1));
  EXPECT_NEAR(black[0].alpha.at<float>(2, 3), 0.2f, 1e-6f);
  EXPECT_NEAR(b(2, 3)[1], 0.2f, 1e-6f);
  EXPECT_NEAR(b(2, 3)[0], 0.0f, 1e-6f);
  EXPECT_NEAR(w(2, 3)[1], 1.0f, 1e-6f);
  EXPECT_NEAR(w(2, 3)[0], 0.8f, 1e-6f);
}

TEST_F(BlenderTest, RejectsMalformedFiles) {
  const std::string file = "transforms_train.json";
  WriteFileAtomic(dir_ / file, "{\"camera_angle_x\": 0.5,\n \"frames\": [ }");
  ExpectError([&] { ReadBlenderTransforms(dir_ / file); }, file, "invalid JSON");
  ExpectError([&] { ReadBlenderTransforms(dir_ / file); }, file, "line 2");

  json j = Transforms();
  j.erase("frames");
  ExpectError([&] { ReadBlenderTransforms(Write(j)); }, file, "missing key 'frames'");

  j = Transforms();
  j["frames"][1]["file_path"] = "./train/r_9";
  ExpectError([&] { ReadBlenderTransforms(Write(j)); }, "r_9.png", "not found");
  ExpectError([&] { ReadBlenderTransforms(Write(j), {{1, 1, 1}, false}); }, "r_9.png", "frame 1");

  j = Transforms();
  j["frames"][0].erase("transform_matrix");
  ExpectError([&] { ReadBlenderTransforms(Write(j)); }, file,
              "frame 0: missing key 'transform_matrix'");

  j = Transforms();
  j.erase("camera_angle_x");
  ExpectError([&] { ReadBlenderTransforms(Write(j)); }, file, "camera_angle_x");

  j = Transforms();
  WriteFileAtomic(dir_ / file, std::string(j.dump()).replace(j.dump().find("4.0"), 3, "1e999"));
  // JSON has no NaN or Inf; the parser refuses numbers that overflow a double.
  ExpectError([&] { ReadBlenderTransforms(dir_ / file); }, file, "number overflow");

  j = Transforms();
  j["frames"][0]["transform_matrix"][0][0] = 2.0;  // scaled
  ExpectError([&] { ReadBlenderTransforms(Write(j)); }, file, "not a rigid transform");
  j["frames"][0]["transform_matrix"][0] = "row";
  ExpectError([&] { ReadBlenderTransforms(Write(j)); }, file, "4x4");

  // Images of different sizes within one file.
  WritePng(dir_ / "train" / "r_1.png", cv::Mat(5, 4, CV_8UC4, cv::Scalar(0, 0, 0, 255)));
  ExpectError([&] { ReadBlenderTransforms(Write(Transforms())); }, "r_1.png", "same size");
}

TEST(BlenderLego, ReadsTheRealScene) {
  SG_REQUIRE_SHARED_DATA(data);
  const fs::path dir = data / "lego";
  const std::vector<View> train = ReadBlenderTransforms(dir / "transforms_train.json");
  ASSERT_EQ(train.size(), 100u);
  const double fx = 0.5 * 400 / std::tan(0.5 * 0.6911112070083618);
  for (const View& v : train) {
    EXPECT_EQ(v.camera.width, 400);
    EXPECT_EQ(v.camera.height, 400);
    EXPECT_NEAR(v.camera.fx, fx, 1e-9);
    EXPECT_NEAR(v.camera.fy, fx, 1e-9);
    EXPECT_EQ(v.camera.cx, 200);
    EXPECT_EQ(v.camera.cy, 200);
    EXPECT_NEAR(v.pose.Center().norm(), 4.031, 0.01) << v.name;
    const Eigen::Vector3d origin = v.pose.ToCamera(Eigen::Vector3d::Zero());
    EXPECT_GT(origin.z(), 0) << v.name;
    const Eigen::Vector2d pixel = ProjectToPixel(v.camera, origin);
    EXPECT_TRUE(pixel.x() > 0 && pixel.x() < 400 && pixel.y() > 0 && pixel.y() < 400) << v.name;
    ASSERT_EQ(v.rgb.size(), cv::Size(400, 400));
    ASSERT_EQ(v.alpha.size(), cv::Size(400, 400));
  }
  EXPECT_NEAR(fx, 555.555, 0.01);
  EXPECT_EQ(train[0].name, "r_0");
  EXPECT_EQ(train[0].image_path.filename(), "r_0.png");
  // The object sits in the middle of the frame; the corners are background.
  EXPECT_GT(train[0].alpha.at<float>(200, 200), 0.5f);
  EXPECT_EQ(train[0].alpha.at<float>(0, 0), 0.0f);

  const std::vector<View> test =
      ReadBlenderTransforms(dir / "transforms_test.json", {{1, 1, 1}, false});
  ASSERT_EQ(test.size(), 200u);
  for (const View& v : test) {
    EXPECT_TRUE(v.rgb.empty());
    EXPECT_EQ(v.camera.width, 400);
    EXPECT_NEAR(v.pose.Center().norm(), 4.031, 0.01) << v.name;
    EXPECT_GT(v.pose.ToCamera(Eigen::Vector3d::Zero()).z(), 0) << v.name;
  }
}

}  // namespace
}  // namespace sg
