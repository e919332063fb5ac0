#include "core/io/ply.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>

#include "core/error.h"
#include "core/io/file.h"
#include "tests/expect_error.h"
#include "tests/test_paths.h"

namespace sg {
namespace {

using testing::ExpectError;

namespace fs = std::filesystem;

int RestCount(int degree) { return 3 * ((degree + 1) * (degree + 1) - 1); }

GaussianCloud MakeCloud(int degree, size_t n, std::vector<std::string> extras) {
  std::mt19937 rng(7 + degree);
  std::uniform_real_distribution<float> u(-3, 3);
  auto fill = [&](std::vector<float>* v, size_t size) {
    v->resize(size);
    for (float& x : *v) x = u(rng);
  };
  GaussianCloud c;
  c.sh_degree = degree;
  fill(&c.positions, 3 * n);
  fill(&c.normals, 3 * n);
  fill(&c.sh_dc, 3 * n);
  fill(&c.sh_rest, static_cast<size_t>(RestCount(degree)) * n);
  fill(&c.opacity_logits, n);
  fill(&c.log_scales, 3 * n);
  fill(&c.rotations, 4 * n);
  c.extra_names = std::move(extras);
  fill(&c.extra, c.extra_names.size() * n);
  return c;
}

void ExpectSameCloud(const GaussianCloud& a, const GaussianCloud& b) {
  EXPECT_EQ(a.sh_degree, b.sh_degree);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.sh_dc, b.sh_dc);
  EXPECT_EQ(a.sh_rest, b.sh_rest);
  EXPECT_EQ(a.opacity_logits, b.opacity_logits);
  EXPECT_EQ(a.log_scales, b.log_scales);
  EXPECT_EQ(a.rotations, b.rotations);
  EXPECT_EQ(a.extra_names, b.extra_names);
  EXPECT_EQ(a.extra, b.extra);
}

// The value of the named property of vertex v, looked up the way a viewer would.
float Value(const GaussianCloud& c, const std::string& name, size_t v) {
  const size_t rest = static_cast<size_t>(RestCount(c.sh_degree));
  if (name == "x" || name == "y" || name == "z") return c.positions[3 * v + (name[0] - 'x')];
  if (name == "nx" || name == "ny" || name == "nz") return c.normals[3 * v + (name[1] - 'x')];
  if (name.rfind("f_dc_", 0) == 0) return c.sh_dc[3 * v + std::stoul(name.substr(5))];
  if (name.rfind("f_rest_", 0) == 0) return c.sh_rest[rest * v + std::stoul(name.substr(7))];
  if (name == "opacity") return c.opacity_logits[v];
  if (name.rfind("scale_", 0) == 0) return c.log_scales[3 * v + std::stoul(name.substr(6))];
  if (name.rfind("rot_", 0) == 0) return c.rotations[4 * v + std::stoul(name.substr(4))];
  const auto it = std::find(c.extra_names.begin(), c.extra_names.end(), name);
  return c.extra[c.extra_names.size() * v + static_cast<size_t>(it - c.extra_names.begin())];
}

std::vector<std::string> Names(const GaussianCloud& c, bool normals = true) {
  std::vector<std::string> names = {"x", "y", "z"};
  if (normals) names.insert(names.end(), {"nx", "ny", "nz"});
  names.insert(names.end(), {"f_dc_0", "f_dc_1", "f_dc_2"});
  for (int i = 0; i < RestCount(c.sh_degree); ++i) names.push_back("f_rest_" + std::to_string(i));
  names.insert(names.end(),
               {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"});
  names.insert(names.end(), c.extra_names.begin(), c.extra_names.end());
  return names;
}

// A PLY written independently of the writer under test, with properties in the given order.
std::string HandMadePly(const GaussianCloud& c, const std::vector<std::string>& names,
                        const std::string& format = "binary_little_endian 1.0") {
  std::string out = "ply\nformat " + format + "\nelement vertex " + std::to_string(c.size()) + "\n";
  for (const std::string& name : names) out += "property float " + name + "\n";
  out += "end_header\n";
  for (size_t v = 0; v < c.size(); ++v)
    for (const std::string& name : names) {
      const float value = Value(c, name, v);
      out.append(reinterpret_cast<const char*>(&value), 4);
    }
  return out;
}

class PlyTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = testing::MakeTempDir("ply"); }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes `bytes` as bad.ply and expects reading it to fail with `fragment`.
  void ExpectBad(const std::string& bytes, const std::string& fragment) {
    WriteFileAtomic(dir_ / "bad.ply", bytes);
    ExpectError([&] { ReadGaussianPly(dir_ / "bad.ply"); }, "bad.ply", fragment);
  }

  fs::path dir_;
};

TEST_F(PlyTest, RoundTripsEveryDegreeWithExtras) {
  for (int degree : {0, 1, 2, 3}) {
    const GaussianCloud c = MakeCloud(degree, 17, {"superg_id", "segment"});
    WriteGaussianPly(dir_ / "c.ply", c);
    const GaussianCloud r = ReadGaussianPly(dir_ / "c.ply");
    SCOPED_TRACE(degree);
    ExpectSameCloud(c, r);
    EXPECT_EQ(r.size(), 17u);
    EXPECT_NO_THROW(r.Validate("r"));
  }
  const GaussianCloud empty = MakeCloud(3, 0, {});
  WriteGaussianPly(dir_ / "empty.ply", empty);
  ExpectSameCloud(empty, ReadGaussianPly(dir_ / "empty.ply"));
}

TEST_F(PlyTest, WritesTheStandardLayout) {
  const GaussianCloud c = MakeCloud(1, 3, {"superg_id"});
  WriteGaussianPly(dir_ / "c.ply", c);
  const std::string bytes = ReadFileBytes(dir_ / "c.ply");
  // Byte-identical to an independent encoding in the 3DGS order.
  EXPECT_EQ(bytes, HandMadePly(c, Names(c)));
  EXPECT_EQ(bytes.rfind("ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
                        "property float x\nproperty float y\nproperty float z\n"
                        "property float nx\n",
                        0),
            0u);
  EXPECT_NE(bytes.find("property float f_rest_8\nproperty float opacity\n"), std::string::npos);
  EXPECT_NE(bytes.find("property float rot_3\nproperty float superg_id\nend_header\n"),
            std::string::npos);
}

TEST_F(PlyTest, ReadsPropertiesInAnyOrder) {
  const GaussianCloud c = MakeCloud(2, 9, {"a", "b"});
  std::vector<std::string> names = Names(c);
  std::mt19937 rng(3);
  std::shuffle(names.begin(), names.end(), rng);
  WriteFileAtomic(dir_ / "shuffled.ply", HandMadePly(c, names));
  GaussianCloud r = ReadGaussianPly(dir_ / "shuffled.ply");
  // Extras keep the file's order; put them back in the cloud's for the comparison.
  ASSERT_EQ(r.extra_names.size(), 2u);
  if (r.extra_names[0] == "b") {
    std::swap(r.extra_names[0], r.extra_names[1]);
    for (size_t v = 0; v < r.size(); ++v) std::swap(r.extra[2 * v], r.extra[2 * v + 1]);
  }
  ExpectSameCloud(c, r);
}

TEST_F(PlyTest, NormalsAreOptional) {
  GaussianCloud c = MakeCloud(0, 4, {});
  WriteFileAtomic(dir_ / "no_normals.ply", HandMadePly(c, Names(c, false)));
  const GaussianCloud r = ReadGaussianPly(dir_ / "no_normals.ply");
  EXPECT_EQ(r.normals, std::vector<float>(12, 0.0f));
  EXPECT_EQ(r.positions, c.positions);
  // A cloud without normals is written with zeros.
  c.normals.clear();
  WriteGaussianPly(dir_ / "zeros.ply", c);
  EXPECT_EQ(ReadGaussianPly(dir_ / "zeros.ply").normals, std::vector<float>(12, 0.0f));
}

TEST_F(PlyTest, IgnoresElementsAfterTheVertices) {
  const GaussianCloud c = MakeCloud(0, 2, {});
  std::string bytes = HandMadePly(c, Names(c));
  const size_t end = bytes.find("end_header\n");
  ExpectBad(std::string(bytes).insert(bytes.find("element vertex"), "element face 0\n"),
            "comes before 'vertex'");
  bytes.insert(end, "element face 1\nproperty list uchar int vertex_indices\n");
  bytes += std::string("\x03\x00\x00\x00\x00\x01\x00\x00\x00\x02\x00\x00\x00", 13);
  WriteFileAtomic(dir_ / "faces.ply", bytes);
  ExpectSameCloud(c, ReadGaussianPly(dir_ / "faces.ply"));
}

TEST_F(PlyTest, RejectsMalformedFiles) {
  const GaussianCloud c = MakeCloud(1, 5, {"extra"});
  const std::string good = HandMadePly(c, Names(c));
  WriteFileAtomic(dir_ / "good.ply", good);
  ASSERT_NO_THROW(ReadGaussianPly(dir_ / "good.ply"));
  std::string commented = good;
  commented.insert(commented.find("element"), "comment made by hand\nobj_info test\n");
  WriteFileAtomic(dir_ / "commented.ply", commented);
  ExpectSameCloud(ReadGaussianPly(dir_ / "good.ply"), ReadGaussianPly(dir_ / "commented.ply"));
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  };

  ExpectBad(good.substr(0, good.size() - 7), "truncated");
  ExpectBad(good.substr(0, good.find("end_header")), "no end_header");
  ExpectBad(replaced("element vertex 5", "element vertex 6"), "truncated");
  ExpectBad(replaced("element vertex 5", "element vertex 4"), "wrong vertex count");
  ExpectBad(replaced("element vertex 5", "element vertex 99999999999999999"), "truncated");
  ExpectBad(replaced("element vertex 5", "element vertex -1"), "non-negative integer");
  ExpectBad(replaced("property float x", "property double x"), "type 'double'");
  ExpectBad(replaced("property float opacity", "property uchar opacity"), "type 'uchar'");
  ExpectBad(replaced("binary_little_endian", "ascii"), "'ascii' is not supported");
  ExpectBad(replaced("binary_little_endian", "binary_big_endian"), "not supported");
  ExpectBad(replaced("ply\n", "plx\n"), "not a PLY file");
  ExpectBad(replaced("property float opacity\n", ""), "'opacity' is missing");
  ExpectBad(replaced("property float ny\n", ""), "'ny' is missing");
  ExpectBad(replaced("property float extra", "property float x"), "'x' appears twice");
  ExpectBad(replaced("property float f_rest_8\n", ""), "found 8 f_rest");
  ExpectBad(replaced("property float f_rest_3\n", ""), "found 3 f_rest");
  ExpectBad(replaced("property float extra", "property float f_rest_10"), "gap");

  // Non-finite values name the property and the vertex.
  for (float bad :
       {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    GaussianCloud n = c;
    n.opacity_logits[3] = bad;
    ExpectBad(HandMadePly(n, Names(n)), "vertex 3: property 'opacity' is");
    ExpectError([&] { WriteGaussianPly(dir_ / "nan.ply", n); }, "nan.ply",
                "vertex 3: property 'opacity'");
  }
  GaussianCloud n = c;
  n.extra[4] = std::numeric_limits<float>::quiet_NaN();
  ExpectBad(HandMadePly(n, Names(n)), "vertex 4: property 'extra' is NaN");
  n = c;
  n.sh_rest[9 + 2] = -std::numeric_limits<float>::infinity();
  ExpectError([&] { WriteGaussianPly(dir_ / "inf.ply", n); }, "inf.ply",
              "vertex 1: property 'f_rest_2' is infinite");
  EXPECT_FALSE(fs::exists(dir_ / "inf.ply"));

  ExpectError([&] { ReadGaussianPly(dir_ / "missing.ply"); }, "missing.ply", "not found");
}

TEST_F(PlyTest, ValidateChecksSizes) {
  const GaussianCloud good = MakeCloud(2, 4, {"e"});
  EXPECT_NO_THROW(good.Validate("cloud"));
  const std::vector<std::function<void(GaussianCloud*)>> breakers = {
      [](GaussianCloud* c) { c->positions.pop_back(); },
      [](GaussianCloud* c) { c->normals.push_back(0); },
      [](GaussianCloud* c) { c->sh_dc.clear(); },
      [](GaussianCloud* c) { c->sh_degree = 3; },
      [](GaussianCloud* c) { c->sh_degree = 4; },
      [](GaussianCloud* c) { c->log_scales.resize(3); },
      [](GaussianCloud* c) { c->rotations.resize(20); },
      [](GaussianCloud* c) { c->extra_names.push_back("f"); },
  };
  for (size_t i = 0; i < breakers.size(); ++i) {
    GaussianCloud c = good;
    breakers[i](&c);
    SCOPED_TRACE(i);
    ExpectError([&] { c.Validate("cloud"); }, "cloud", "");
    ExpectError([&] { WriteGaussianPly(dir_ / "c.ply", c); }, "c.ply", "");
  }
  GaussianCloud c = good;
  c.extra_names = {"scale_0"};
  ExpectError([&] { WriteGaussianPly(dir_ / "c.ply", c); }, "c.ply", "clashes");
  c.extra_names = {"has blank"};
  ExpectError([&] { WriteGaussianPly(dir_ / "c.ply", c); }, "c.ply", "blanks");
  EXPECT_FALSE(fs::exists(dir_ / "c.ply"));
}

TEST(Ply, RgbToShDc) {
  EXPECT_EQ(RgbToShDc(0.5f), 0.0f);
  EXPECT_FLOAT_EQ(RgbToShDc(1.0f), 0.5f / 0.28209479177387814f);
  EXPECT_FLOAT_EQ(RgbToShDc(0.0f), -0.5f / 0.28209479177387814f);
  // Inverse of 3DGS's SH2RGB: c = 0.5 + C0 * dc.
  EXPECT_NEAR(0.5 + 0.28209479177387814 * RgbToShDc(0.3f), 0.3, 1e-7);
}

TEST(PlyVertexTable, TypedPropertiesRoundTripAndBadFilesAreRefused) {
  const fs::path dir = testing::MakeTempDir("ply_table");
  PlyVertexTable t;
  t.names = {"x", "flag", "count", "weight"};
  t.types = {"float", "char", "uint", "double"};
  t.count = 2;
  t.values = {1.5, -3, 4000000000.0, 0.1, -2.25, 127, 0, 1e-300};
  WritePlyVertexTable(dir / "t.ply", t);
  const PlyVertexTable back = ReadPlyVertexTable(dir / "t.ply");
  EXPECT_EQ(back.names, t.names);
  EXPECT_EQ(back.types, t.types);
  EXPECT_EQ(back.values, t.values);
  EXPECT_EQ(back.Find("count"), 2);
  EXPECT_EQ(back.Find("nx"), -1);
  ExpectError([&] { back.Require("label", "t.ply"); }, "t.ply", "'label' is missing");
  // Cut inside the second vertex (17 bytes each, after the header).
  const std::string bytes = ReadFileBytes(dir / "t.ply");
  const size_t header = bytes.find("end_header\n") + 11;
  WriteFileAtomic(dir / "cut.ply", bytes.substr(0, header + 20));
  ExpectError([&] { ReadPlyVertexTable(dir / "cut.ply"); }, "cut.ply", "truncated");
  WriteFileAtomic(dir / "list.ply",
                  "ply\nformat binary_little_endian 1.0\nelement vertex 1\n"
                  "property list uchar int idx\nend_header\n");
  ExpectError([&] { ReadPlyVertexTable(dir / "list.ply"); }, "list.ply", "only scalar");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sg
