#include "core/io/langsplat.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/npy.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

namespace fs = std::filesystem;

constexpr int kH = 3, kW = 4, kDim = 8;

class LangSplatTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("langsplat"); }
  void TearDown() override { fs::remove_all(dir_); }

  // Ids per level, row-major kH x kW; level 1 (s) is empty.
  static std::vector<std::vector<float>> GoodIds() {
    return {
        {0, 0, 1, 1, 0, 0, 1, 1, -1, -1, 1, 1},
        std::vector<float>(kH * kW, -1.0f),
        {2, 2, 3, 3, 4, 4, 3, 3, -1, 4, 4, -1},
        {5, 5, 5, 5, 5, 5, 5, 5, 5, 5, 5, -1},
    };
  }

  // `rows` unit-length rows of dimension kDim.
  static std::vector<float> UnitRows(int rows, int dim = kDim) {
    std::mt19937 rng(7);
    std::normal_distribution<float> normal;
    std::vector<float> out(static_cast<size_t>(rows) * dim);
    for (int r = 0; r < rows; ++r) {
      double squared = 0;
      for (int c = 0; c < dim; ++c) {
        out[r * dim + c] = normal(rng);
        squared += out[r * dim + c] * out[r * dim + c];
      }
      for (int c = 0; c < dim; ++c)
        out[r * dim + c] = static_cast<float>(out[r * dim + c] / std::sqrt(squared));
    }
    return out;
  }

  void WriteSeg(const std::vector<std::vector<float>>& levels) const {
    std::vector<float> flat;
    for (const auto& level : levels) flat.insert(flat.end(), level.begin(), level.end());
    WriteNpy(dir_ / "frame_s.npy",
             NpyArray::FromVector({static_cast<int64_t>(levels.size()), kH, kW}, flat));
  }
  void WriteFeatures(const std::vector<float>& rows, int dim = kDim) const {
    WriteNpy(dir_ / "frame_f.npy",
             NpyArray::FromVector({static_cast<int64_t>(rows.size() / dim), dim}, rows));
  }
  LanguageMasks Read() const { return ReadLangSplatFeatures(dir_, "frame"); }

  // Expects reading to fail with a reason containing `fragment`.
  void ExpectError(const std::string& fragment) const {
    testing::ExpectError([&] { Read(); }, fragment);
  }

  fs::path dir_;
};

TEST_F(LangSplatTest, ReadsLevelsAndLayoutWithAnEmptyLevel) {
  WriteSeg(GoodIds());
  WriteFeatures(UnitRows(6));
  const LanguageMasks m = Read();
  EXPECT_EQ(m.height(), kH);
  EXPECT_EQ(m.width(), kW);
  EXPECT_EQ(m.features.rows(), 6);
  EXPECT_EQ(m.features.cols(), kDim);
  EXPECT_EQ(m.level_begin, (std::array<int, 4>{0, 2, 2, 5}));
  EXPECT_EQ(m.level_count, (std::array<int, 4>{2, 0, 3, 1}));
  EXPECT_EQ(m.levels[0].at<int32_t>(2, 0), -1);
  EXPECT_EQ(m.levels[2].at<int32_t>(1, 0), 4);
  EXPECT_EQ(m.levels[3].at<int32_t>(0, 0), 5);
}

TEST_F(LangSplatTest, RoundTripsExactly) {
  WriteSeg(GoodIds());
  WriteFeatures(UnitRows(6));
  const LanguageMasks a = Read();
  const fs::path out = dir_ / "copy";
  WriteLangSplatFeatures(out, "frame", a);
  const NpyArray s = ReadNpy(out / "frame_s.npy");
  EXPECT_EQ(s.dtype, NpyDType::kFloat32);  // the dtype LangSplat writes
  EXPECT_EQ(s.shape, (std::vector<int64_t>{4, kH, kW}));
  const LanguageMasks b = ReadLangSplatFeatures(out, "frame");
  for (int j = 0; j < kMaskLevels; ++j)
    EXPECT_EQ(cv::countNonZero(a.levels[j] != b.levels[j]), 0) << "level " << j;
  EXPECT_EQ(a.features, b.features);
  EXPECT_EQ(a.level_begin, b.level_begin);
  EXPECT_EQ(a.level_count, b.level_count);
}

TEST_F(LangSplatTest, AcceptsIntegerIdsAndHalfFeaturesAndRenormalises) {
  std::vector<int32_t> ids;
  for (const auto& level : GoodIds())
    for (float v : level) ids.push_back(static_cast<int32_t>(v));
  WriteNpy(dir_ / "frame_s.npy", NpyArray::FromVector({4, kH, kW}, ids));
  std::vector<float> rows = UnitRows(6);
  for (int c = 0; c < kDim; ++c) rows[c] *= 3.0f;  // row 0 has norm 3
  NpyArray half;
  half.dtype = NpyDType::kFloat16;
  half.shape = {6, kDim};
  for (float v : rows) {
    const uint16_t h = FloatToHalf(v);
    half.bytes.push_back(static_cast<uint8_t>(h & 0xff));
    half.bytes.push_back(static_cast<uint8_t>(h >> 8));
  }
  WriteNpy(dir_ / "frame_f.npy", half);
  const LanguageMasks m = Read();
  EXPECT_EQ(m.level_count, (std::array<int, 4>{2, 0, 3, 1}));
  for (int r = 0; r < 6; ++r) EXPECT_NEAR(m.features.row(r).norm(), 1.0f, 2e-3f) << r;
}

TEST_F(LangSplatTest, RejectsThreeLevels) {
  auto ids = GoodIds();
  ids.pop_back();
  WriteSeg(ids);
  WriteFeatures(UnitRows(5));
  ExpectError("expected 4 mask levels (default, s, m, l), found 3");
}

TEST_F(LangSplatTest, RejectsIdOutOfRange) {
  auto ids = GoodIds();
  ids[3][0] = 99;
  WriteSeg(ids);
  WriteFeatures(UnitRows(6));
  ExpectError("holds id 99, outside [-1, 6)");
}

TEST_F(LangSplatTest, RejectsIdBelowMinusOne) {
  auto ids = GoodIds();
  ids[0][0] = -2;
  WriteSeg(ids);
  WriteFeatures(UnitRows(6));
  ExpectError("holds id -2");
}

TEST_F(LangSplatTest, RejectsFractionalAndNaNIds) {
  auto ids = GoodIds();
  ids[2][1] = 2.5f;
  WriteSeg(ids);
  WriteFeatures(UnitRows(6));
  ExpectError("holds 2.5, expected an integral mask id");
  ids = GoodIds();
  ids[2][1] = std::numeric_limits<float>::quiet_NaN();
  WriteSeg(ids);
  ExpectError("expected an integral mask id");
}

TEST_F(LangSplatTest, RejectsNaNFeature) {
  WriteSeg(GoodIds());
  std::vector<float> rows = UnitRows(6);
  rows[3 * kDim + 2] = std::numeric_limits<float>::quiet_NaN();
  WriteFeatures(rows);
  ExpectError("feature row 3 column 2 is not finite");
}

TEST_F(LangSplatTest, RejectsZeroRow) {
  WriteSeg(GoodIds());
  std::vector<float> rows = UnitRows(6);
  std::fill(rows.begin() + 4 * kDim, rows.begin() + 5 * kDim, 0.0f);
  WriteFeatures(rows);
  ExpectError("feature row 4 is zero");
}

TEST_F(LangSplatTest, RejectsDecreasingLevelOrder) {
  auto ids = GoodIds();
  ids[3][4] = 3;  // level l reuses an id of level m
  WriteSeg(ids);
  WriteFeatures(UnitRows(6));
  ExpectError("must come after those of the previous levels (largest so far 4)");
}

TEST_F(LangSplatTest, RejectsFeatureCountMismatch) {
  WriteSeg(GoodIds());
  WriteFeatures(UnitRows(5));  // id 5 needs 6 rows
  ExpectError("outside [-1, 5)");
  WriteFeatures(UnitRows(8));  // two rows belong to no mask
  ExpectError("has 8 rows but the largest mask id is 5");
}

TEST_F(LangSplatTest, RejectsBadShapesAndDtypes) {
  WriteFeatures(UnitRows(6));
  WriteNpy(dir_ / "frame_s.npy", NpyArray::FromVector({4, kH * kW}, std::vector<float>(48, -1)));
  ExpectError("expected shape (4, H, W)");
  WriteNpy(dir_ / "frame_s.npy", NpyArray::FromVector({4, kH, kW}, std::vector<uint8_t>(48, 0)));
  ExpectError("uint8 cannot hold -1");
  WriteSeg(GoodIds());
  WriteNpy(dir_ / "frame_f.npy", NpyArray::FromVector({6 * kDim}, UnitRows(6)));
  ExpectError("expected shape (M, D)");
}

TEST_F(LangSplatTest, NamesTheMissingFile) {
  WriteSeg(GoodIds());
  ExpectError("frame_f.npy: LangSplat mask-feature file (_f) not found");
  fs::remove(dir_ / "frame_s.npy");
  WriteFeatures(UnitRows(6));
  ExpectError("frame_s.npy: LangSplat mask-id file (_s) not found");
  fs::remove(dir_ / "frame_f.npy");
  ExpectError("neither frame_s.npy");
}

TEST_F(LangSplatTest, WriterRejectsInconsistentMasks) {
  WriteSeg(GoodIds());
  WriteFeatures(UnitRows(6));
  LanguageMasks m = Read();
  LanguageMasks bad = m;
  bad.level_count[2] = 2;
  EXPECT_THROW(WriteLangSplatFeatures(dir_ / "out", "x", bad), Error);
  bad = m;
  bad.levels[1] = cv::Mat(kH + 1, kW, CV_32S, cv::Scalar(-1));
  EXPECT_THROW(WriteLangSplatFeatures(dir_ / "out", "x", bad), Error);
  bad = m;
  bad.features(0, 0) = std::numeric_limits<float>::infinity();
  EXPECT_THROW(WriteLangSplatFeatures(dir_ / "out", "x", bad), Error);
  EXPECT_FALSE(fs::exists(dir_ / "out" / "x_s.npy"));
}

}  // namespace
}  // namespace sg
