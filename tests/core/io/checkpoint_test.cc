#include "core/io/checkpoint.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>

#include "core/io/file.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

using testing::ExpectError;

// The checksum the format ends with (FNV-1a over every byte before it), so that a test can
// rewrite a field and re-seal the file: the reader must then catch what is wrong with the field,
// not only the checksum.
uint64_t Fnv1a(const std::string& bytes) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
  return h;
}
std::string Sealed(std::string payload) {
  const uint64_t h = Fnv1a(payload);
  payload.append(reinterpret_cast<const char*>(&h), sizeof(h));
  return payload;
}
std::string Payload(const std::string& file) { return file.substr(0, file.size() - 8); }

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("checkpoint"); }
  void TearDown() override { fs::remove_all(dir_); }

  // Tensors with values that a decimal or float round trip would change, an empty tensor, and
  // companions of both widths (Adam's moments have the tensor's, densification statistics one).
  void Fill(ParameterStore* store) const {
    store->Add("means", 3, 2,
               {0.1, -1.0 / 3.0, std::numeric_limits<double>::denorm_min(), 1e300,
                -std::numeric_limits<double>::epsilon(), std::nextafter(1.0, 2.0)});
    store->Add("empty", 0, 4);
    store->Add("mlp.w1", 1, 3, {M_PI, -0.0, 7});
    double* m = store->Companion(0, "adam.m");
    double* v = store->Companion(0, "adam.v");
    double* stat = store->Companion(0, "grow.count", 1);
    for (int k = 0; k < 6; ++k) m[k] = 1e-8 * (k + 1), v[k] = std::sqrt(k + 0.5);
    for (int k = 0; k < 3; ++k) stat[k] = 10 + k;
    store->Companion(2, "adam.m")[1] = -2.5;
  }
  CheckpointInfo Info() const {
    CheckpointInfo info;
    info.stage = 2;
    info.iteration = 123456789012345;
    info.metadata["config"] = "stage1:\n  iterations: 30\n";
    info.metadata["rng"] = std::string("\0\x01\xff binary", 10);
    info.metadata["empty"] = "";
    return info;
  }
  fs::path Write() const {
    ParameterStore store;
    Fill(&store);
    const fs::path path = dir_ / "stage2.ckpt";
    WriteCheckpoint(path, Info(), store);
    return path;
  }
  fs::path Rewrite(const std::string& bytes) const {
    const fs::path path = dir_ / "broken.ckpt";
    WriteFileAtomic(path, bytes);
    return path;
  }
  void ExpectReadError(const fs::path& path, const std::string& reason) const {
    ParameterStore store;
    ExpectError([&] { ReadCheckpoint(path, &store); }, path.string(), reason);
  }

  fs::path dir_;
};

TEST_F(CheckpointTest, RoundTripsMetadataTensorsAndCompanionsBitExactly) {
  const fs::path path = Write();
  ParameterStore expected, back;
  Fill(&expected);
  const CheckpointInfo info = ReadCheckpoint(path, &back);
  EXPECT_EQ(info.stage, 2);
  EXPECT_EQ(info.iteration, 123456789012345);
  EXPECT_EQ(info.metadata, Info().metadata);
  ASSERT_EQ(back.Names(), expected.Names());
  for (int t = 0; t < expected.NumTensors(); ++t) {
    const TensorView a = expected.Get(t), b = back.Get(t);
    ASSERT_EQ(a.rows, b.rows) << expected.Name(t);
    ASSERT_EQ(a.cols, b.cols) << expected.Name(t);
    EXPECT_EQ(std::memcmp(a.data, b.data, sizeof(double) * a.size()), 0) << expected.Name(t);
    ASSERT_EQ(back.Companions(t), expected.Companions(t)) << expected.Name(t);
    for (const auto& [key, cols] : expected.Companions(t))
      EXPECT_EQ(std::memcmp(expected.FindCompanion(t, key), back.FindCompanion(t, key),
                            sizeof(double) * a.rows * cols),
                0)
          << expected.Name(t) << " " << key;
  }
  EXPECT_TRUE(std::signbit(back.Get("mlp.w1").data[1]));  // -0.0 kept
  // Writing what was read gives the same file.
  WriteCheckpoint(dir_ / "again.ckpt", info, back);
  EXPECT_EQ(ReadFileBytes(dir_ / "again.ckpt"), ReadFileBytes(path));
  // No temporary file is left beside it.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 2);
}

TEST_F(CheckpointTest, ReadsOnlyIntoAnEmptyStore) {
  const fs::path path = Write();
  ParameterStore store;
  store.Add("x", 1, 1);
  ExpectError([&] { ReadCheckpoint(path, &store); }, path.string(), "empty store");
}

TEST_F(CheckpointTest, TruncatedFileIsAnErrorNamingIt) {
  const std::string bytes = ReadFileBytes(Write());
  // Cut anywhere: the checksum no longer matches.
  for (size_t keep : {bytes.size() - 1, bytes.size() / 2, size_t(20)})
    ExpectReadError(Rewrite(bytes.substr(0, keep)), "checksum mismatch");
  // Cut inside the tensors and re-sealed: the sizes no longer fit the file.
  ExpectReadError(Rewrite(Sealed(Payload(bytes).substr(0, Payload(bytes).size() - 20))),
                  "truncated or corrupt checkpoint");
  // Shorter than a header.
  ExpectReadError(Rewrite("SGCKPT0"), "bad magic");
  ExpectReadError(dir_ / "missing.ckpt", "");
}

TEST_F(CheckpointTest, FlippedByteFailsTheChecksum) {
  const std::string bytes = ReadFileBytes(Write());
  // A byte in a tensor value, in the metadata, in the checksum itself.
  for (size_t at : {bytes.size() - 30, size_t(40), bytes.size() - 1}) {
    std::string flipped = bytes;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x10);
    ExpectReadError(Rewrite(flipped), "checksum mismatch");
  }
}

TEST_F(CheckpointTest, WrongMagicOrVersionIsAnErrorNamingTheFile) {
  const std::string bytes = ReadFileBytes(Write());
  std::string magic = bytes;
  magic[6] = '9';  // "SGCKPT91"
  ExpectReadError(Rewrite(magic), "not a supergseg checkpoint (bad magic)");
  // The version follows the 8-byte magic (u32 little-endian); sealed again so that only the
  // version is wrong.
  std::string version = Payload(bytes);
  const uint32_t two = 2;
  std::memcpy(&version[8], &two, sizeof(two));
  ExpectReadError(Rewrite(Sealed(version)), "checkpoint version 2 (this build reads 1)");
}

TEST_F(CheckpointTest, NonFiniteValuesAndTrailingBytesAreRejected) {
  ParameterStore store;
  store.Add("x", 1, 2, {1.0, 2.0});
  WriteCheckpoint(dir_ / "x.ckpt", {}, store);
  const std::string bytes = ReadFileBytes(dir_ / "x.ckpt");
  // The tensor's second value is the last 8 bytes before the companion count and checksum.
  std::string nan = Payload(bytes);
  const double value = std::numeric_limits<double>::quiet_NaN();
  std::memcpy(&nan[nan.size() - 4 - 8], &value, sizeof(value));
  ExpectReadError(Rewrite(Sealed(nan)), "non-finite value in tensor 'x'");
  ExpectReadError(Rewrite(Sealed(Payload(bytes) + "junk")), "trailing bytes");
}

}  // namespace
}  // namespace sg
