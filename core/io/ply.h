// Standard 3DGS PLY (binary little-endian): x y z nx ny nz f_dc_0..2 f_rest_* opacity scale_0..2
// rot_0..3. Scales are logs, opacity a logit, rotation a quaternion (w, x, y, z), as in 3DGS, so
// the files open in the usual Gaussian-splatting viewers. Also the vertex table of any binary
// little-endian PLY (meshes such as ScanNet's, with typed properties and faces).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace sg {

struct GaussianCloud {
  int sh_degree = 0;  // 0..3; f_rest has 3 * ((sh_degree + 1)^2 - 1) entries per Gaussian
  std::vector<float> positions;  // N x 3
  std::vector<float> normals;    // N x 3 (zeros in 3DGS files)
  std::vector<float> sh_dc;      // N x 3
  std::vector<float> sh_rest;    // N x (3 * K), in file order f_rest_0.. (channel-major as 3DGS)
  std::vector<float> opacity_logits;  // N
  std::vector<float> log_scales;      // N x 3
  std::vector<float> rotations;       // N x 4, (w, x, y, z)
  // Further float properties (e.g. a SuperG id written for viewers), N x extra_names.size().
  std::vector<std::string> extra_names;
  std::vector<float> extra;

  size_t size() const { return opacity_logits.size(); }
  // Throws if the array sizes disagree with size() and sh_degree.
  void Validate(const std::string& where) const;
};

GaussianCloud ReadGaussianPly(const std::filesystem::path& path);
void WriteGaussianPly(const std::filesystem::path& path, const GaussianCloud& cloud);

// The vertices of a PLY mesh or point cloud: every scalar property of the `vertex` element,
// whatever its type (char to double), as doubles. Elements after it (a mesh's faces) are skipped.
struct PlyVertexTable {
  std::vector<std::string> names;
  std::vector<std::string> types;  // as in the header: "float", "uchar", "ushort", ...
  size_t count = 0;
  std::vector<double> values;  // count x names.size(), row-major

  int Find(const std::string& name) const;  // -1 when absent
  // The column of `name`; an error naming the file and the missing property when absent.
  int Require(const std::string& name, const std::string& where) const;
  double at(size_t vertex, int column) const { return values[vertex * names.size() + column]; }
};

// Binary little-endian only (what mesh tools and ScanNet write); non-finite floats are refused.
PlyVertexTable ReadPlyVertexTable(const std::filesystem::path& path);
// Writes the table with its types (each value must fit its type) and an empty face element, so
// that mesh tools open it as a mesh.
void WritePlyVertexTable(const std::filesystem::path& path, const PlyVertexTable& table);

// SH degree-0 coefficient that encodes an RGB colour in [0, 1] (3DGS's RGB2SH).
float RgbToShDc(float rgb);

}  // namespace sg
