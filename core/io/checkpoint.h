// Stage checkpoints: a parameter store (every tensor with its companions: optimiser moments,
// growing statistics) plus string metadata (the resolved config, RNG states, step counts), in a
// versioned binary file written atomically. The reader checks the magic, version, every size
// against the file length, and a checksum over the payload before trusting any of it.
//
// Layout (little-endian): "SGCKPT01", u32 version, u32 stage, i64 iteration,
//   u32 #metadata, (str key, str value)*, u32 #tensors,
//   (str name, i32 rows, i32 cols, f64[rows*cols], u32 #companions, (str key, i32 cols,
//   f64[rows*cols])*)*, u64 FNV-1a of everything before it. A str is u32 length + bytes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>

#include "core/optim/parameter_store.h"

namespace sg {

struct CheckpointInfo {
  int stage = 0;
  int64_t iteration = 0;
  std::map<std::string, std::string> metadata;
};

void WriteCheckpoint(const std::filesystem::path& path, const CheckpointInfo& info,
                     const ParameterStore& store);

// Fills an empty store; errors name the file and what is wrong.
CheckpointInfo ReadCheckpoint(const std::filesystem::path& path, ParameterStore* store);

}  // namespace sg
