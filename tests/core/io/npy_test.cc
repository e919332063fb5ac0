#include "core/io/npy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

TEST(Npy, RoundTripsEveryDtype) {
  const std::vector<float> f = {1.5f, -2.0f, 3.25f, 0.0f, 1e-3f, 7.0f};
  const std::vector<int32_t> i32 = {1, -2, 3, 4, 5, 6};
  const std::vector<int64_t> i64 = {int64_t{1} << 40, -2, 3, 4, 5, 6};
  const std::vector<uint8_t> u8 = {0, 1, 2, 3, 254, 255};
  for (const NpyArray& a : {NpyArray::FromVector({2, 3}, f), NpyArray::FromVector({2, 3}, i32),
                            NpyArray::FromVector({3, 2}, i64), NpyArray::FromVector({6}, u8)}) {
    const NpyArray b = ParseNpy(EncodeNpy(a), "mem");
    EXPECT_EQ(b.dtype, a.dtype);
    EXPECT_EQ(b.shape, a.shape);
    EXPECT_EQ(b.bytes, a.bytes);
  }
}

TEST(Npy, HeaderIsAlignedAndParsesAsNumpyWritesIt) {
  const std::string bytes = EncodeNpy(NpyArray::FromVector({4, 5}, std::vector<float>(20, 1.0f)));
  ASSERT_GE(bytes.size(), 10u);
  const size_t header_len = static_cast<uint8_t>(bytes[8]) | static_cast<uint8_t>(bytes[9]) << 8;
  EXPECT_EQ((10 + header_len) % 64, 0u);
  EXPECT_EQ(bytes[10 + header_len - 1], '\n');
  EXPECT_NE(bytes.find("'shape': (4, 5)"), std::string::npos);
  EXPECT_NE(EncodeNpy(NpyArray::FromVector({3}, std::vector<float>(3))).find("(3,)"),
            std::string::npos);
}

std::string HandMade(int major, const std::string& dict, const std::string& payload) {
  std::string header = dict;
  const size_t prefix = major == 1 ? 10 : 12;
  header.append((64 - (prefix + header.size() + 1) % 64) % 64, ' ');
  header.push_back('\n');
  std::string out = "\x93NUMPY";
  out.push_back(static_cast<char>(major));
  out.push_back('\0');
  const uint32_t len = static_cast<uint32_t>(header.size());
  out.append(reinterpret_cast<const char*>(&len), major == 1 ? 2 : 4);
  return out + header + payload;
}

TEST(Npy, ReadsVersion2AndFloat16) {
  // float16 1.0 = 0x3c00, -2.0 = 0xc000, 65504 = 0x7bff, smallest subnormal 0x0001.
  const uint16_t halves[4] = {0x3c00, 0xc000, 0x7bff, 0x0001};
  const std::string payload(reinterpret_cast<const char*>(halves), sizeof(halves));
  const NpyArray a = ParseNpy(
      HandMade(2, "{'descr': '<f2', 'fortran_order': False, 'shape': (2, 2), }", payload), "v2");
  EXPECT_EQ(a.dtype, NpyDType::kFloat16);
  const std::vector<float> v = a.ToFloat();
  EXPECT_EQ(v[0], 1.0f);
  EXPECT_EQ(v[1], -2.0f);
  EXPECT_EQ(v[2], 65504.0f);
  EXPECT_FLOAT_EQ(v[3], std::ldexp(1.0f, -24));
}

TEST(Npy, HalfConversionRoundTripsEveryFiniteHalf) {
  for (uint32_t h = 0; h < 0x10000; ++h) {
    const uint16_t bits = static_cast<uint16_t>(h);
    if ((bits & 0x7c00) == 0x7c00) continue;  // Inf/NaN
    ASSERT_EQ(FloatToHalf(HalfToFloat(bits)), bits) << std::hex << h;
  }
  EXPECT_TRUE(std::isinf(HalfToFloat(FloatToHalf(1e6f))));
  EXPECT_TRUE(std::isnan(HalfToFloat(FloatToHalf(std::numeric_limits<float>::quiet_NaN()))));
}

TEST(Npy, RejectsMalformedInput) {
  const std::string good = EncodeNpy(NpyArray::FromVector({2, 2}, std::vector<float>(4, 1.0f)));
  auto expect_error = [](const std::string& bytes, const std::string& fragment) {
    try {
      ParseNpy(bytes, "bad.npy");
      ADD_FAILURE() << "no error for case expecting '" << fragment << "'";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("bad.npy"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_error("", "bad magic");
  expect_error("NOTNUMPYATALL", "bad magic");
  expect_error(good.substr(0, good.size() - 3), "truncated");
  expect_error(good.substr(0, 20), "truncated");
  expect_error(good + "xx", "after the data");
  expect_error(HandMade(1, "{'descr': '>f4', 'fortran_order': False, 'shape': (1,), }", "abcd"),
               "big-endian");
  expect_error(HandMade(1, "{'descr': '<c8', 'fortran_order': False, 'shape': (1,), }", "abcdabcd"),
               "unsupported dtype");
  expect_error(HandMade(1, "{'descr': '<f4', 'fortran_order': True, 'shape': (1,), }", "abcd"),
               "Fortran");
  expect_error(HandMade(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (-1,), }", ""),
               "non-negative");
  expect_error(
      HandMade(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999, 99999999999), }",
               ""),
      "too large");
  expect_error(HandMade(1, "{'descr': '<f4', 'shape': (1,), }", "abcd"), "lacks");
  std::string bad_version = good;
  bad_version[6] = 9;
  expect_error(bad_version, "version");
}

TEST(Npy, FileRoundTripAndMissingFile) {
  const auto dir = testing::MakeTempDir("npy");
  const NpyArray a = NpyArray::FromVector({3}, std::vector<int32_t>{7, 8, 9});
  WriteNpy(dir / "a.npy", a);
  EXPECT_EQ(ReadNpy(dir / "a.npy").ToInt64(), (std::vector<int64_t>{7, 8, 9}));
  EXPECT_THROW(ReadNpy(dir / "missing.npy"), Error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace sg
