#include "core/io/checkpoint.h"

#include <cmath>
#include <cstring>

#include "core/error.h"
#include "core/io/file.h"

namespace sg {
namespace {

constexpr char kMagic[8] = {'S', 'G', 'C', 'K', 'P', 'T', '0', '1'};
constexpr uint32_t kVersion = 1;

uint64_t Fnv1a(const char* data, size_t n) {
  uint64_t h = 1469598103934665603ull;
  for (size_t i = 0; i < n; ++i) h = (h ^ static_cast<unsigned char>(data[i])) * 1099511628211ull;
  return h;
}

class Writer {
 public:
  template <typename T>
  void Put(T v) {
    bytes.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void Str(const std::string& s) {
    Put(static_cast<uint32_t>(s.size()));
    bytes += s;
  }
  void Doubles(const double* v, size_t n) {
    if (n > 0) bytes.append(reinterpret_cast<const char*>(v), n * sizeof(double));
  }
  std::string bytes;
};

class Reader {
 public:
  Reader(const std::filesystem::path& path, const std::string& bytes, size_t end)
      : path_(path), bytes_(bytes), end_(end) {}
  template <typename T>
  T Get(const char* what) {
    Need(sizeof(T), what);
    T v;
    std::memcpy(&v, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::string Str(const char* what) {
    const uint32_t n = Get<uint32_t>(what);
    Need(n, what);
    std::string s = bytes_.substr(at_, n);
    at_ += n;
    return s;
  }
  std::vector<double> Doubles(int64_t n, const std::string& what) {
    if (n < 0 || static_cast<uint64_t>(n) > (end_ - at_) / sizeof(double))
      throw Error(path_, "truncated or corrupt checkpoint (" + what + " needs " +
                             std::to_string(n) + " values)");
    std::vector<double> v(static_cast<size_t>(n));
    if (!v.empty()) std::memcpy(v.data(), bytes_.data() + at_, v.size() * sizeof(double));
    at_ += v.size() * sizeof(double);
    for (double x : v)
      if (!std::isfinite(x)) throw Error(path_, "non-finite value in " + what);
    return v;
  }
  size_t at() const { return at_; }

 private:
  void Need(size_t n, const char* what) const {
    if (n > end_ - at_)
      throw Error(path_, std::string("truncated or corrupt checkpoint (at ") + what + ")");
  }
  const std::filesystem::path& path_;
  const std::string& bytes_;
  size_t end_, at_ = sizeof(kMagic);
};

}  // namespace

void WriteCheckpoint(const std::filesystem::path& path, const CheckpointInfo& info,
                     const ParameterStore& store) {
  Writer w;
  w.bytes.append(kMagic, sizeof(kMagic));
  w.Put(kVersion);
  w.Put(static_cast<uint32_t>(info.stage));
  w.Put(static_cast<int64_t>(info.iteration));
  w.Put(static_cast<uint32_t>(info.metadata.size()));
  for (const auto& [key, value] : info.metadata) {
    w.Str(key);
    w.Str(value);
  }
  w.Put(static_cast<uint32_t>(store.NumTensors()));
  for (int i = 0; i < store.NumTensors(); ++i) {
    const TensorView t = store.Get(i);
    w.Str(store.Name(i));
    w.Put(static_cast<int32_t>(t.rows));
    w.Put(static_cast<int32_t>(t.cols));
    w.Doubles(t.data, static_cast<size_t>(t.size()));
    const auto companions = store.Companions(i);
    w.Put(static_cast<uint32_t>(companions.size()));
    for (const auto& [key, cols] : companions) {
      w.Str(key);
      w.Put(static_cast<int32_t>(cols));
      w.Doubles(store.FindCompanion(i, key), static_cast<size_t>(t.rows) * cols);
    }
  }
  w.Put(Fnv1a(w.bytes.data(), w.bytes.size()));
  WriteFileAtomic(path, w.bytes);
}

CheckpointInfo ReadCheckpoint(const std::filesystem::path& path, ParameterStore* store) {
  if (store->NumTensors() != 0) throw Error(path, "checkpoint must be read into an empty store");
  const std::string bytes = ReadFileBytes(path);
  if (bytes.size() < sizeof(kMagic) + 8 || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    throw Error(path, "not a supergseg checkpoint (bad magic)");
  const size_t end = bytes.size() - sizeof(uint64_t);
  uint64_t stored;
  std::memcpy(&stored, bytes.data() + end, sizeof(stored));
  if (stored != Fnv1a(bytes.data(), end))
    throw Error(path, "checkpoint checksum mismatch (truncated or corrupt)");
  Reader r(path, bytes, end);
  const uint32_t version = r.Get<uint32_t>("version");
  if (version != kVersion)
    throw Error(path, "checkpoint version " + std::to_string(version) + " (this build reads " +
                          std::to_string(kVersion) + ")");
  CheckpointInfo info;
  info.stage = static_cast<int>(r.Get<uint32_t>("stage"));
  info.iteration = r.Get<int64_t>("iteration");
  if (info.iteration < 0) throw Error(path, "negative iteration");
  const uint32_t entries = r.Get<uint32_t>("metadata count");
  for (uint32_t e = 0; e < entries; ++e) {
    std::string key = r.Str("metadata key");
    info.metadata[key] = r.Str("metadata value");
  }
  const uint32_t tensors = r.Get<uint32_t>("tensor count");
  for (uint32_t i = 0; i < tensors; ++i) {
    const std::string name = r.Str("tensor name");
    const int32_t rows = r.Get<int32_t>("rows"), cols = r.Get<int32_t>("cols");
    if (rows < 0 || cols < 0) throw Error(path, "tensor '" + name + "' has a negative size");
    const int index =
        store->Add(name, rows, cols, r.Doubles(int64_t(rows) * cols, "tensor '" + name + "'"));
    const uint32_t companions = r.Get<uint32_t>("companion count");
    for (uint32_t c = 0; c < companions; ++c) {
      const std::string key = r.Str("companion key");
      const int32_t ccols = r.Get<int32_t>("companion cols");
      if (ccols < 0) throw Error(path, "companion '" + key + "' has a negative size");
      const std::vector<double> v = r.Doubles(int64_t(rows) * ccols, "companion '" + key + "'");
      std::copy(v.begin(), v.end(), store->Companion(index, key, ccols));
    }
  }
  if (r.at() != end) throw Error(path, "trailing bytes after the last tensor");
  return info;
}

}  // namespace sg
