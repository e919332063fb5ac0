#include "core/optim/loop_checkpoints.h"

#include <algorithm>

#include "core/error.h"
#include "core/io/checkpoint.h"

namespace sg {
namespace {

constexpr const char* kSamplerKey = "sampler";

// Copies every tensor and companion of `from` into `to`, which must hold the same tensors.
void RestoreStore(const ParameterStore& from, const std::string& where, ParameterStore* to) {
  if (from.Names() != to->Names())
    throw Error(where, "holds other tensors than this run trains (another config or method?)");
  for (int t = 0; t < from.NumTensors(); ++t) {
    const TensorView source = from.Get(t), target = to->Get(t);
    if (source.rows != target.rows || source.cols != target.cols)
      throw Error(where, "tensor '" + from.Name(t) + "' is " + std::to_string(source.rows) + "x" +
                             std::to_string(source.cols) + ", this run's is " +
                             std::to_string(target.rows) + "x" + std::to_string(target.cols));
    std::copy(source.data, source.data + source.size(), target.data);
    for (const auto& [key, cols] : from.Companions(t)) {
      const double* values = from.FindCompanion(t, key);
      std::copy(values, values + static_cast<int64_t>(source.rows) * cols,
                to->Companion(t, key, cols));
    }
  }
}

}  // namespace

void ArmLoopCheckpoints(const LoopCheckpoints& checkpoints, ParameterStore* store, Adam* adam,
                        ViewSampler* sampler, TrainingLoopOptions* loop, TrainingHooks* hooks) {
  if (checkpoints.resuming()) {
    const std::string where = checkpoints.resume.string();
    ParameterStore saved;
    const CheckpointInfo info = ReadCheckpoint(checkpoints.resume, &saved);
    RestoreStore(saved, where, store);
    LoadAdamCounters(info.metadata, where, adam);
    const auto it = info.metadata.find(kSamplerKey);
    if (it == info.metadata.end()) throw Error(where, "checkpoint lacks its view sampler");
    sampler->SetState(it->second);
    loop->first_iteration = info.iteration + 1;
  }
  loop->checkpoint_every = checkpoints.every;
  loop->stop_after = checkpoints.stop_after;
  if (!checkpoints.write) return;
  hooks->checkpoint = [write = checkpoints.write, store, adam, sampler](int64_t it, bool final) {
    if (final) return;  // the pipeline saves the finished state in its own format
    std::map<std::string, std::string> metadata;
    SaveAdamCounters(*adam, &metadata);
    metadata[kSamplerKey] = sampler->State();
    write(it, metadata, *store);
  };
}

}  // namespace sg
