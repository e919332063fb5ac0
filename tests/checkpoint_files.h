// Comparing checkpoint files whole: a resumed run must write the very bytes of the uninterrupted
// one, Adam's moments and counters, growing statistics and RNG states included.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <string>

#include "core/io/checkpoint.h"
#include "core/io/file.h"

namespace sg::testing {

// Expects the two files to be byte for byte the same; when they are not, also names what differs
// (metadata keys, tensors, companions) so that a failure says which state was not restored.
inline void ExpectIdenticalCheckpointFiles(const std::filesystem::path& a,
                                           const std::filesystem::path& b) {
  const std::string x = ReadFileBytes(a), y = ReadFileBytes(b);
  if (x == y) return;
  size_t first = 0;
  while (first < std::min(x.size(), y.size()) && x[first] == y[first]) ++first;
  ADD_FAILURE() << a << " (" << x.size() << " bytes) and " << b << " (" << y.size()
                << " bytes) differ from byte " << first;
  ParameterStore sa, sb;
  const CheckpointInfo ia = ReadCheckpoint(a, &sa), ib = ReadCheckpoint(b, &sb);
  if (ia.iteration != ib.iteration)
    ADD_FAILURE() << "iterations " << ia.iteration << " and " << ib.iteration;
  for (const auto& [key, value] : ia.metadata) {
    const auto it = ib.metadata.find(key);
    if (it == ib.metadata.end() || it->second != value)
      ADD_FAILURE() << "metadata '" << key << "' differs";
  }
  if (sa.Names() != sb.Names()) {
    ADD_FAILURE() << "different tensors";
    return;
  }
  for (int t = 0; t < sa.NumTensors(); ++t) {
    const TensorView p = sa.Get(t), q = sb.Get(t);
    if (p.size() != q.size() || std::memcmp(p.data, q.data, sizeof(double) * p.size()) != 0)
      ADD_FAILURE() << "tensor " << sa.Name(t) << " differs";
    if (sa.Companions(t) != sb.Companions(t)) {
      ADD_FAILURE() << "companions of " << sa.Name(t) << " differ";
      continue;
    }
    for (const auto& [key, cols] : sa.Companions(t))
      if (std::memcmp(sa.FindCompanion(t, key), sb.FindCompanion(t, key),
                      sizeof(double) * p.rows * cols) != 0)
        ADD_FAILURE() << "companion " << key << " of " << sa.Name(t) << " differs";
  }
}

}  // namespace sg::testing
