// Standard 3DGS PLY (binary little-endian): x y z nx ny nz f_dc_0..2 f_rest_* opacity scale_0..2
// rot_0..3. Scales are logs, opacity a logit, rotation a quaternion (w, x, y, z), as in 3DGS, so
// the files open in the usual Gaussian-splatting viewers.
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

// SH degree-0 coefficient that encodes an RGB colour in [0, 1] (3DGS's RGB2SH).
float RgbToShDc(float rgb);

}  // namespace sg
