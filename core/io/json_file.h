// JSON text and files with the project's error type: a parse failure names the file and the
// parser's position ("invalid JSON: parse error at line 2, column 14: ...").
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/error.h"
#include "core/io/file.h"

namespace sg {

// `Json` is nlohmann::json, or nlohmann::ordered_json where file order matters.
template <typename Json = nlohmann::json>
Json ParseJson(const std::string& text, const std::string& where,
               typename Json::parser_callback_t callback = nullptr) {
  try {
    return Json::parse(text, callback);
  } catch (const nlohmann::json::exception& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line L, column C: ...".
    std::string message = e.what();
    const size_t bracket = message.find("] ");
    if (bracket != std::string::npos) message = message.substr(bracket + 2);
    throw Error(where, "invalid JSON: " + message);
  }
}

template <typename Json = nlohmann::json>
Json ReadJsonFile(const std::filesystem::path& path) {
  return ParseJson<Json>(ReadFileBytes(path), path.string());
}

}  // namespace sg
