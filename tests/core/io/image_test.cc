#include "core/io/image.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/io/file.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

TEST(Image, CompositesRgbaOnTheBackground) {
  const auto path = testing::FixtureDir() / "rgba_3x2.png";
  const RgbImage white = ReadRgbImage(path), black = ReadRgbImage(path, Eigen::Vector3f::Zero());
  ASSERT_EQ(white.rgb.cols, 3);
  ASSERT_EQ(white.rgb.rows, 2);
  ASSERT_FALSE(white.alpha.empty());
  EXPECT_EQ(white.rgb.at<cv::Vec3f>(0, 0), cv::Vec3f(1, 0, 0));  // opaque red
  EXPECT_EQ(white.rgb.at<cv::Vec3f>(0, 2), cv::Vec3f(1, 1, 1));  // transparent: background
  EXPECT_EQ(black.rgb.at<cv::Vec3f>(0, 2), cv::Vec3f(0, 0, 0));
  const float a = 128.0f / 255.0f;
  EXPECT_NEAR(black.rgb.at<cv::Vec3f>(0, 1)[1], a, 1e-6);      // half green on black
  EXPECT_NEAR(white.rgb.at<cv::Vec3f>(0, 1)[0], 1 - a, 1e-6);  // white shows through
  EXPECT_NEAR(white.rgb.at<cv::Vec3f>(1, 2)[2], 90.0f / 255.0f, 1e-6);
}

TEST(Image, PngRoundTripsColourAndLabels) {
  const auto dir = testing::MakeTempDir("image");
  cv::Mat rgb(4, 5, CV_32FC3);
  cv::randu(rgb, 0.0, 1.0);
  WritePng(dir / "rgb.png", rgb);
  const RgbImage back = ReadRgbImage(dir / "rgb.png");
  EXPECT_TRUE(back.alpha.empty());
  EXPECT_LE(cv::norm(back.rgb, rgb, cv::NORM_INF), 0.5 / 255 + 1e-6);
  cv::Mat labels(3, 3, CV_32S);
  for (int k = 0; k < 9; ++k) labels.ptr<int>()[k] = k * 1000;  // needs 16 bits
  WritePng(dir / "labels.png", labels);
  EXPECT_EQ(cv::norm(ReadLabelImage(dir / "labels.png"), labels, cv::NORM_INF), 0.0);
  cv::Mat negative(2, 2, CV_32S, cv::Scalar(-1));
  EXPECT_THROW(WritePng(dir / "negative.png", negative), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "negative.png"));
  EXPECT_THROW(ReadLabelImage(dir / "rgb.png"), Error);
  WriteFileAtomic(dir / "broken.png", "\x89PNG not really");
  EXPECT_THROW(ReadRgbImage(dir / "broken.png"), Error);
  EXPECT_THROW(ReadRgbImage(dir / "missing.png"), Error);
  std::filesystem::remove_all(dir);
}

TEST(Image, WriteImagePicksTheEncoderByExtension) {
  const auto dir = testing::MakeTempDir("image_jpeg");
  cv::Mat rgb(32, 48, CV_32FC3);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x)
      rgb.at<cv::Vec3f>(y, x) = cv::Vec3f(x / 48.0f, y / 32.0f, 0.5f);  // smooth: JPEG keeps it
  WriteImage(dir / "rgb.jpg", rgb);
  const std::string bytes = ReadFileBytes(dir / "rgb.jpg");
  ASSERT_GE(bytes.size(), 3u);
  EXPECT_EQ(static_cast<unsigned char>(bytes[0]), 0xFF);  // JPEG's SOI marker
  EXPECT_EQ(static_cast<unsigned char>(bytes[1]), 0xD8);
  const RgbImage back = ReadRgbImage(dir / "rgb.jpg");
  EXPECT_LE(cv::norm(back.rgb, rgb, cv::NORM_INF), 0.04);  // quality 95
  WriteImage(dir / "rgb.png", rgb);
  EXPECT_LE(cv::norm(ReadRgbImage(dir / "rgb.png").rgb, rgb, cv::NORM_INF), 0.5 / 255 + 1e-6);
  EXPECT_THROW(WriteImage(dir / "rgb.bmp", rgb), Error);
  cv::Mat labels(3, 3, CV_32S, cv::Scalar(1000));  // 16-bit: no JPEG for it
  EXPECT_THROW(WriteImage(dir / "labels.jpg", labels), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "labels.jpg"));
  std::filesystem::remove_all(dir);
}

// An empty, truncated or foreign file is named with what is wrong in the project's words, not
// OpenCV's assertion text.
TEST(Image, UnreadableImagesSaySoInPlainWords) {
  const auto dir = testing::MakeTempDir("image_bad");
  cv::Mat rgb(16, 16, CV_32FC3, cv::Scalar(0.2, 0.4, 0.6));
  WriteImage(dir / "good.png", rgb);
  const std::string png = ReadFileBytes(dir / "good.png");
  WriteFileAtomic(dir / "empty.png", "");
  WriteFileAtomic(dir / "truncated.png", png.substr(0, 20));
  WriteFileAtomic(dir / "text.jpg", "not an image at all\n");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"empty.png", "empty file (0 bytes)"},
      {"truncated.png", "cannot decode image"},
      {"text.jpg", "cannot decode image"}};
  for (const auto& [name, expected] : cases) {
    for (int label = 0; label < 2; ++label) {
      try {
        if (label)
          ReadLabelImage(dir / name);
        else
          ReadRgbImage(dir / name);
        ADD_FAILURE() << name << " was read";
      } catch (const Error& e) {
        const std::string message = e.what();
        EXPECT_NE(message.find(name), std::string::npos) << message;
        EXPECT_NE(message.find(expected), std::string::npos) << message;
        for (const char* internal : {"OpenCV", "Assertion", "cv::"})
          EXPECT_EQ(message.find(internal), std::string::npos) << message;
      }
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(File, StagedDirectoryAppearsOnlyOnCommit) {
  const auto dir = testing::MakeTempDir("staged");
  {
    StagedDirectory staged(dir / "out");
    WriteFileAtomic(staged.path() / "a.txt", "a");
    EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  }  // destroyed uncommitted: nothing remains
  EXPECT_TRUE(std::filesystem::is_empty(dir));
  {
    StagedDirectory staged(dir / "out");
    WriteFileAtomic(staged.path() / "a.txt", "a");
    staged.Commit();
  }
  EXPECT_EQ(ReadFileBytes(dir / "out" / "a.txt"), "a");
  EXPECT_THROW(StagedDirectory(dir / "out"), Error);  // non-empty, not overwriting
  StagedDirectory again(dir / "out", /*overwrite=*/true);
  WriteFileAtomic(again.path() / "b.txt", "b");
  again.Commit();
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "a.txt"));
  EXPECT_THROW(ReadFileBytes(dir / "out"), Error);  // a folder, not a file
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace sg
