#include "core/io/file.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "core/error.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

std::string UniqueSuffix() {
  static thread_local std::mt19937_64 rng(std::random_device{}() ^
                                          static_cast<uint64_t>(::getpid()));
  std::ostringstream s;
  s << std::hex << rng();
  return s.str();
}

}  // namespace

std::string ReadFileBytes(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path, "file not found");
  if (fs::is_directory(path, ec)) throw Error(path, "is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw Error(path, "read failed");
  return buffer.str();
}

void WriteFileAtomic(const fs::path& path, std::string_view bytes) {
  const fs::path parent = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw Error(parent, "cannot create folder: " + ec.message());
  const fs::path tmp = parent / ("." + path.filename().string() + ".tmp-" + UniqueSuffix());
  {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw Error(path, std::string("cannot write: ") + std::strerror(errno));
    const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size() &&
                    std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
    const int saved = errno;
    std::fclose(f);
    if (!ok) {
      fs::remove(tmp, ec);
      throw Error(path, std::string("write failed: ") + std::strerror(saved));
    }
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error(path, "cannot move into place: " + ec.message());
  }
}

StagedDirectory::StagedDirectory(fs::path final_path, bool overwrite)
    : final_(std::move(final_path)), overwrite_(overwrite) {
  std::error_code ec;
  if (fs::exists(final_, ec) && !overwrite_ && !fs::is_empty(final_, ec))
    throw Error(final_, "already exists and is not empty (choose another --out or remove it)");
  const fs::path parent = final_.has_parent_path() ? final_.parent_path() : fs::path(".");
  // The folders created here are removed again if nothing is committed.
  for (fs::path p = parent; !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    created_parents_.push_back(p);
    if (p == p.parent_path()) break;
  }
  fs::create_directories(parent, ec);
  if (ec) throw Error(parent, "cannot create folder: " + ec.message());
  staging_ = parent / ("." + final_.filename().string() + ".staging-" + UniqueSuffix());
  fs::create_directories(staging_, ec);
  if (ec) throw Error(staging_, "cannot create folder: " + ec.message());
}

StagedDirectory::~StagedDirectory() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
    for (const fs::path& p : created_parents_) fs::remove(p, ec);  // innermost first; only if empty
  }
}

void StagedDirectory::Commit() {
  std::error_code ec;
  if (fs::exists(final_, ec)) {
    fs::remove_all(final_, ec);
    if (ec) throw Error(final_, "cannot replace: " + ec.message());
  }
  fs::rename(staging_, final_, ec);
  if (ec) throw Error(final_, "cannot move into place: " + ec.message());
  committed_ = true;
}

}  // namespace sg
