#include "core/io/npy.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/io/file.h"

namespace sg {
namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicSize = 6;
// Upper bound on elements, so a garbled header cannot ask for an absurd allocation.
constexpr int64_t kMaxElements = int64_t{1} << 36;

template <typename T>
T Load(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

template <typename T>
NpyDType DTypeOf();
template <>
NpyDType DTypeOf<float>() {
  return NpyDType::kFloat32;
}
template <>
NpyDType DTypeOf<int32_t>() {
  return NpyDType::kInt32;
}
template <>
NpyDType DTypeOf<int64_t>() {
  return NpyDType::kInt64;
}
template <>
NpyDType DTypeOf<uint8_t>() {
  return NpyDType::kUInt8;
}

// Minimal parser for the Python-literal header dict: {'descr': '<f4', 'fortran_order': False,
// 'shape': (4, 5), }. Only the three keys numpy writes are accepted.
class HeaderParser {
 public:
  HeaderParser(std::string_view text, const std::string& name) : s_(text), name_(name) {}

  void Parse(std::string* descr, bool* fortran, std::vector<int64_t>* shape) {
    bool have_descr = false, have_fortran = false, have_shape = false;
    Skip();
    Expect('{');
    while (true) {
      Skip();
      if (Peek() == '}') break;
      const std::string key = ParseString();
      Skip();
      Expect(':');
      Skip();
      if (key == "descr") {
        *descr = ParseString();
        have_descr = true;
      } else if (key == "fortran_order") {
        *fortran = ParseBool();
        have_fortran = true;
      } else if (key == "shape") {
        *shape = ParseShape();
        have_shape = true;
      } else {
        Fail("unknown header key '" + key + "'");
      }
      Skip();
      if (Peek() == ',') {
        ++i_;
        continue;
      }
      Skip();
      if (Peek() != '}') Fail("expected ',' or '}' in header");
    }
    if (!have_descr || !have_fortran || !have_shape)
      Fail("header lacks one of 'descr', 'fortran_order', 'shape'");
  }

 private:
  char Peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  void Skip() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n')) ++i_;
  }
  void Expect(char c) {
    if (Peek() != c) Fail(std::string("expected '") + c + "' in header");
    ++i_;
  }
  [[noreturn]] void Fail(const std::string& why) const {
    throw Error(name_, "malformed .npy header: " + why);
  }
  std::string ParseString() {
    const char quote = Peek();
    if (quote != '\'' && quote != '"') Fail("expected a quoted string");
    ++i_;
    const size_t start = i_;
    while (i_ < s_.size() && s_[i_] != quote) ++i_;
    if (i_ >= s_.size()) Fail("unterminated string");
    return std::string(s_.substr(start, i_++ - start));
  }
  bool ParseBool() {
    if (s_.substr(i_, 4) == "True") {
      i_ += 4;
      return true;
    }
    if (s_.substr(i_, 5) == "False") {
      i_ += 5;
      return false;
    }
    Fail("expected True or False");
  }
  std::vector<int64_t> ParseShape() {
    Expect('(');
    std::vector<int64_t> shape;
    while (true) {
      Skip();
      if (Peek() == ')') {
        ++i_;
        break;
      }
      if (Peek() < '0' || Peek() > '9') Fail("shape entries must be non-negative integers");
      int64_t v = 0;
      while (Peek() >= '0' && Peek() <= '9') {
        if (v > kMaxElements) Fail("shape entry too large");
        v = v * 10 + (Peek() - '0');
        ++i_;
      }
      shape.push_back(v);
      Skip();
      if (Peek() == ',')
        ++i_;
      else if (Peek() != ')')
        Fail("expected ',' or ')' in shape");
    }
    return shape;
  }

  std::string_view s_;
  const std::string& name_;
  size_t i_ = 0;
};

}  // namespace

const char* NpyDTypeName(NpyDType dtype) {
  switch (dtype) {
    case NpyDType::kFloat32:
      return "<f4";
    case NpyDType::kFloat16:
      return "<f2";
    case NpyDType::kInt32:
      return "<i4";
    case NpyDType::kInt64:
      return "<i8";
    case NpyDType::kUInt8:
      return "|u1";
  }
  return "?";
}

size_t NpyDTypeSize(NpyDType dtype) {
  switch (dtype) {
    case NpyDType::kFloat32:
      return 4;
    case NpyDType::kFloat16:
      return 2;
    case NpyDType::kInt32:
      return 4;
    case NpyDType::kInt64:
      return 8;
    case NpyDType::kUInt8:
      return 1;
  }
  return 0;
}

int64_t NpyArray::size() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::string NpyArray::ShapeString() const {
  std::ostringstream s;
  s << "(";
  for (size_t i = 0; i < shape.size(); ++i) s << (i ? ", " : "") << shape[i];
  if (shape.size() == 1) s << ",";
  s << ")";
  return s.str();
}

std::vector<float> NpyArray::ToFloat() const {
  const int64_t n = size();
  std::vector<float> out(static_cast<size_t>(n));
  const uint8_t* p = bytes.data();
  for (int64_t i = 0; i < n; ++i) {
    switch (dtype) {
      case NpyDType::kFloat32:
        out[i] = Load<float>(p + 4 * i);
        break;
      case NpyDType::kFloat16:
        out[i] = HalfToFloat(Load<uint16_t>(p + 2 * i));
        break;
      case NpyDType::kInt32:
        out[i] = static_cast<float>(Load<int32_t>(p + 4 * i));
        break;
      case NpyDType::kInt64:
        out[i] = static_cast<float>(Load<int64_t>(p + 8 * i));
        break;
      case NpyDType::kUInt8:
        out[i] = p[i];
        break;
    }
  }
  return out;
}

std::vector<int64_t> NpyArray::ToInt64() const {
  const int64_t n = size();
  std::vector<int64_t> out(static_cast<size_t>(n));
  const uint8_t* p = bytes.data();
  for (int64_t i = 0; i < n; ++i) {
    switch (dtype) {
      case NpyDType::kFloat32:
        out[i] = static_cast<int64_t>(Load<float>(p + 4 * i));
        break;
      case NpyDType::kFloat16:
        out[i] = static_cast<int64_t>(HalfToFloat(Load<uint16_t>(p + 2 * i)));
        break;
      case NpyDType::kInt32:
        out[i] = Load<int32_t>(p + 4 * i);
        break;
      case NpyDType::kInt64:
        out[i] = Load<int64_t>(p + 8 * i);
        break;
      case NpyDType::kUInt8:
        out[i] = p[i];
        break;
    }
  }
  return out;
}

template <typename T>
NpyArray NpyArray::FromVector(std::vector<int64_t> shape, const std::vector<T>& values) {
  NpyArray a;
  a.dtype = DTypeOf<T>();
  a.shape = std::move(shape);
  if (a.size() != static_cast<int64_t>(values.size()))
    throw Error("NpyArray", "shape " + a.ShapeString() + " does not match " +
                                std::to_string(values.size()) + " values");
  a.bytes.resize(values.size() * sizeof(T));
  if (!values.empty()) std::memcpy(a.bytes.data(), values.data(), a.bytes.size());
  return a;
}
template NpyArray NpyArray::FromVector(std::vector<int64_t>, const std::vector<float>&);
template NpyArray NpyArray::FromVector(std::vector<int64_t>, const std::vector<int32_t>&);
template NpyArray NpyArray::FromVector(std::vector<int64_t>, const std::vector<int64_t>&);
template NpyArray NpyArray::FromVector(std::vector<int64_t>, const std::vector<uint8_t>&);

NpyArray ParseNpy(std::string_view bytes, const std::string& name) {
  if (bytes.size() < kMagicSize + 4 || std::memcmp(bytes.data(), kMagic, kMagicSize) != 0)
    throw Error(name, "not a .npy file (bad magic)");
  const uint8_t major = static_cast<uint8_t>(bytes[6]);
  size_t header_len = 0, offset = 0;
  if (major == 1) {
    header_len = Load<uint16_t>(reinterpret_cast<const uint8_t*>(bytes.data()) + 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) throw Error(name, "truncated .npy header");
    header_len = Load<uint32_t>(reinterpret_cast<const uint8_t*>(bytes.data()) + 8);
    offset = 12;
  } else {
    throw Error(name, "unsupported .npy version " + std::to_string(major));
  }
  if (bytes.size() < offset + header_len) throw Error(name, "truncated .npy header");
  std::string descr;
  bool fortran = false;
  NpyArray a;
  HeaderParser(bytes.substr(offset, header_len), name).Parse(&descr, &fortran, &a.shape);
  if (fortran) throw Error(name, "Fortran-order arrays are not supported (save with C order)");
  if (descr == "<f4")
    a.dtype = NpyDType::kFloat32;
  else if (descr == "<f2")
    a.dtype = NpyDType::kFloat16;
  else if (descr == "<i4")
    a.dtype = NpyDType::kInt32;
  else if (descr == "<i8")
    a.dtype = NpyDType::kInt64;
  else if (descr == "|u1" || descr == "<u1")
    a.dtype = NpyDType::kUInt8;
  else if (!descr.empty() && descr[0] == '>')
    throw Error(name, "big-endian dtype '" + descr + "' is not supported");
  else
    throw Error(name, "unsupported dtype '" + descr + "' (float32, float16, int32, int64, uint8)");
  int64_t n = 1;
  for (int64_t d : a.shape) {
    if (d != 0 && n > kMaxElements / d)
      throw Error(name, "shape " + a.ShapeString() + " too large");
    n *= d;
  }
  const size_t payload = static_cast<size_t>(n) * NpyDTypeSize(a.dtype);
  const size_t available = bytes.size() - offset - header_len;
  if (available < payload)
    throw Error(name, "truncated: shape " + a.ShapeString() + " needs " + std::to_string(payload) +
                          " bytes of data, file has " + std::to_string(available));
  if (available > payload)
    throw Error(name, "has " + std::to_string(available - payload) +
                          " bytes after the data of shape " + a.ShapeString());
  const auto* data = reinterpret_cast<const uint8_t*>(bytes.data()) + offset + header_len;
  a.bytes.assign(data, data + payload);
  return a;
}

std::string EncodeNpy(const NpyArray& a) {
  if (a.bytes.size() != static_cast<size_t>(a.size()) * NpyDTypeSize(a.dtype))
    throw Error("npy", "payload size does not match shape " + a.ShapeString());
  std::string header = std::string("{'descr': '") + NpyDTypeName(a.dtype) +
                       "', 'fortran_order': False, 'shape': " + a.ShapeString() + ", }";
  // Pad with spaces so the data starts on a 64-byte boundary, newline-terminated (numpy's layout).
  size_t total = kMagicSize + 2 + 2 + header.size() + 1;
  bool v2 = false;
  if (header.size() + 1 + 64 > 65535) {
    v2 = true;
    total += 2;
  }
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  std::string out(kMagic, kMagicSize);
  out.push_back(static_cast<char>(v2 ? 2 : 1));
  out.push_back('\0');
  if (v2) {
    const uint32_t len = static_cast<uint32_t>(header.size());
    out.append(reinterpret_cast<const char*>(&len), 4);
  } else {
    const uint16_t len = static_cast<uint16_t>(header.size());
    out.append(reinterpret_cast<const char*>(&len), 2);
  }
  out += header;
  out.append(reinterpret_cast<const char*>(a.bytes.data()), a.bytes.size());
  return out;
}

NpyArray ReadNpy(const std::filesystem::path& path) {
  return ParseNpy(ReadFileBytes(path), path.string());
}

void WriteNpy(const std::filesystem::path& path, const NpyArray& array) {
  WriteFileAtomic(path, EncodeNpy(array));
}

float HalfToFloat(uint16_t h) {
  const uint32_t sign = static_cast<uint32_t>(h & 0x8000) << 16;
  const uint32_t exp = (h >> 10) & 0x1f;
  uint32_t mant = h & 0x3ff;
  uint32_t bits;
  if (exp == 0) {
    if (mant == 0) {
      bits = sign;
    } else {  // subnormal: normalise
      int e = -1;
      do {
        ++e;
        mant <<= 1;
      } while ((mant & 0x400) == 0);
      bits = sign | static_cast<uint32_t>(127 - 15 - e) << 23 | (mant & 0x3ff) << 13;
    }
  } else if (exp == 31) {
    bits = sign | 0x7f800000u | mant << 13;
  } else {
    bits = sign | (exp + 127 - 15) << 23 | mant << 13;
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

uint16_t FloatToHalf(float f) {
  uint32_t x;
  std::memcpy(&x, &f, 4);
  const uint16_t sign = static_cast<uint16_t>((x >> 16) & 0x8000);
  const uint32_t abs = x & 0x7fffffff;
  if (abs >= 0x7f800000u)  // Inf or NaN
    return static_cast<uint16_t>(sign | 0x7c00 | (abs > 0x7f800000u ? 0x200 : 0));
  if (abs >= 0x477ff000u) return static_cast<uint16_t>(sign | 0x7c00);  // overflow to Inf
  if (abs < 0x38800000u) {  // subnormal or zero in half precision
    const float magnitude = std::fabs(f);
    return static_cast<uint16_t>(sign |
                                 static_cast<uint16_t>(std::nearbyint(magnitude * 16777216.0f)));
  }
  // Normal: rebias the exponent and round the mantissa to nearest even.
  const uint32_t rebased = abs - (static_cast<uint32_t>(127 - 15) << 23);
  const uint32_t round = 0xfff + ((rebased >> 13) & 1);
  return static_cast<uint16_t>(sign | ((rebased + round) >> 13));
}

}  // namespace sg
