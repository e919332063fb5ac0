// Shared by the libFuzzer targets: the readers take paths, so each input is written to a file in
// a folder of the fuzzing process. A reader refusing bad input throws sg::Error, which is the
// expected outcome; any other exception, a crash or a sanitizer report is a finding.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/error.h"

namespace sg::fuzz {

inline const std::filesystem::path& Folder() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d =
        std::filesystem::temp_directory_path() / ("sg_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline void WriteBytes(const std::filesystem::path& path, const std::string& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  std::fwrite(bytes.data(), 1, bytes.size(), f);
  std::fclose(f);
}

// Writes the input to Folder()/name and reads it with `read`.
inline int ReadFile(const uint8_t* data, size_t size, const std::string& name,
                    const std::function<void(const std::filesystem::path&)>& read) {
  const std::filesystem::path path = Folder() / name;
  WriteBytes(path, std::string(reinterpret_cast<const char*>(data), size));
  try {
    read(path);
  } catch (const Error&) {
  }
  return 0;
}

// For readers of several files: the input is split at "\n@@@\n" into files named `names`
// (missing parts are empty files), all in Folder()/model, which `read` gets.
inline int ReadFiles(const uint8_t* data, size_t size, const std::vector<std::string>& names,
                     const std::function<void(const std::filesystem::path&)>& read) {
  const std::string input(reinterpret_cast<const char*>(data), size), marker = "\n@@@\n";
  const std::filesystem::path dir = Folder() / "model";
  std::filesystem::create_directories(dir);
  size_t start = 0;
  for (const std::string& name : names) {
    const size_t end = std::min(input.find(marker, start), input.size());
    WriteBytes(dir / name, start < input.size() ? input.substr(start, end - start) : std::string());
    start = end == input.size() ? input.size() : end + marker.size();
  }
  try {
    read(dir);
  } catch (const Error&) {
  }
  return 0;
}

}  // namespace sg::fuzz
