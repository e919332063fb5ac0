// NumPy .npy arrays: little-endian float32/float16/int32/int64/uint8, C order, header versions 1.0,
// 2.0 and 3.0. The payload is kept as raw bytes with its dtype; typed access converts on demand.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace sg {

enum class NpyDType { kFloat32, kFloat16, kInt32, kInt64, kUInt8 };

const char* NpyDTypeName(NpyDType dtype);  // the numpy descr, e.g. "<f4"
size_t NpyDTypeSize(NpyDType dtype);

struct NpyArray {
  NpyDType dtype = NpyDType::kFloat32;
  std::vector<int64_t> shape;
  std::vector<uint8_t> bytes;  // C order, little-endian

  int64_t size() const;             // number of elements
  std::string ShapeString() const;  // "(4, 120, 160)"

  // All elements converted to float / int64 (float16 is widened exactly).
  std::vector<float> ToFloat() const;
  std::vector<int64_t> ToInt64() const;

  template <typename T>
  static NpyArray FromVector(std::vector<int64_t> shape, const std::vector<T>& values);
};

// Parses .npy bytes; `name` is used in error messages (normally the file path).
NpyArray ParseNpy(std::string_view bytes, const std::string& name);
std::string EncodeNpy(const NpyArray& array);

NpyArray ReadNpy(const std::filesystem::path& path);
void WriteNpy(const std::filesystem::path& path, const NpyArray& array);

// IEEE half <-> float, round-to-nearest-even.
float HalfToFloat(uint16_t h);
uint16_t FloatToHalf(float f);

}  // namespace sg
