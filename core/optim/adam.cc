#include "core/optim/adam.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "core/error.h"

namespace sg {
namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

double ExponentialSchedule::At(int64_t step) const {
  // 3DGS get_expon_lr_func.
  if (step < 0 || (lr_init == 0.0 && lr_final == 0.0)) return 0.0;
  double delay = 1.0;
  if (lr_delay_steps > 0) {
    const double s = std::clamp(static_cast<double>(step) / lr_delay_steps, 0.0, 1.0);
    delay = lr_delay_mult + (1.0 - lr_delay_mult) * std::sin(0.5 * kPi * s);
  }
  if (max_steps <= 0 || lr_final == lr_init) return delay * lr_init;
  if (step >= max_steps) return delay * lr_final;  // exact endpoints, not exp(log(x))
  if (step == 0) return delay * lr_init;
  const double t = static_cast<double>(step) / max_steps;
  return delay * std::exp(std::log(lr_init) * (1.0 - t) + std::log(lr_final) * t);
}

void ExponentialSchedule::Validate(const std::string& where) const {
  if (!(lr_init >= 0.0) || !(lr_final >= 0.0) || !std::isfinite(lr_init) ||
      !std::isfinite(lr_final))
    throw Error(where, "learning rates must be finite and >= 0 (lr_init " +
                           std::to_string(lr_init) + ", lr_final " + std::to_string(lr_final) +
                           ")");
  if (max_steps > 0 && lr_init != lr_final && (lr_init == 0.0 || lr_final == 0.0))
    throw Error(where, "an exponential schedule needs both rates > 0 (lr_init " +
                           std::to_string(lr_init) + ", lr_final " + std::to_string(lr_final) +
                           ")");
  if (!std::isfinite(lr_delay_mult) || lr_delay_mult < 0.0)
    throw Error(where, "lr_delay_mult must be finite and >= 0");
}

void AdamSettings::Validate(const std::string& where) const {
  lr.Validate(where);
  if (!(beta1 >= 0.0 && beta1 < 1.0) || !(beta2 >= 0.0 && beta2 < 1.0))
    throw Error(where, "betas must lie in [0, 1) (beta1 " + std::to_string(beta1) + ", beta2 " +
                           std::to_string(beta2) + ")");
  if (!(eps > 0.0) || !std::isfinite(eps)) throw Error(where, "eps must be finite and > 0");
}

Adam::Adam(ParameterStore& store, AdamSettings defaults) : store_(store), defaults_(defaults) {
  defaults_.Validate("Adam defaults");
}

void Adam::Configure(const std::string& tensor, const AdamSettings& settings) {
  settings.Validate("Adam settings of '" + tensor + "'");
  settings_[tensor] = settings;
}

const AdamSettings& Adam::Settings(int tensor) const {
  const auto it = settings_.find(store_.Name(tensor));
  return it == settings_.end() ? defaults_ : it->second;
}

int64_t Adam::StepCount(int tensor) const {
  store_.Name(tensor);  // range check
  return tensor < static_cast<int>(step_counts_.size()) ? step_counts_[tensor] : 0;
}

void Adam::SetStepCount(int tensor, int64_t count) {
  store_.Name(tensor);
  if (count < 0) throw Error("Adam::SetStepCount '" + store_.Name(tensor) + "'", "negative count");
  if (tensor >= static_cast<int>(step_counts_.size())) step_counts_.resize(tensor + 1, 0);
  step_counts_[tensor] = count;
}

double Adam::NextLearningRate(int tensor) const {
  return lr_scale_ * Settings(tensor).lr.At(iteration_ + 1);
}

void Adam::ScaleLearningRates(double factor) {
  if (!(factor > 0) || !std::isfinite(factor))
    throw Error("Adam", "learning-rate factor must be finite and > 0");
  lr_scale_ *= factor;
}

void Adam::Step(const std::vector<const double*>& gradients) {
  const int n = store_.NumTensors();
  if (static_cast<int>(gradients.size()) != n)
    throw Error("Adam::Step", std::to_string(gradients.size()) + " gradients for " +
                                  std::to_string(n) + " tensors");
  for (int i = 0; i < n; ++i) {
    if (gradients[i] == nullptr) continue;
    const TensorView x = store_.Get(i);
    // 0 * g sums to NaN exactly when some g is not finite; unlike allFinite(), the sum vectorises.
    if (std::isfinite((Eigen::Map<const Eigen::ArrayXd>(gradients[i], x.size()) * 0.0).sum()))
      continue;
    for (int64_t k = 0; k < x.size(); ++k) {
      if (!std::isfinite(gradients[i][k]))
        throw NonFiniteError("Adam::Step '" + store_.Name(i) + "'",
                             "gradient not finite at row " + std::to_string(k / x.cols) +
                                 ", column " + std::to_string(k % x.cols) + " (" +
                                 std::to_string(gradients[i][k]) + ")");
    }
  }
  if (static_cast<int>(step_counts_.size()) < n) step_counts_.resize(n, 0);
  const int64_t step = iteration_ + 1;
  for (int i = 0; i < n; ++i) {
    const double* g = gradients[i];
    if (g == nullptr) continue;
    const AdamSettings& s = Settings(i);
    const TensorView x = store_.Get(i);
    double* m = store_.Companion(i, kFirstMoment);
    double* v = store_.Companion(i, kSecondMoment);
    const int64_t t = ++step_counts_[i];
    // torch.optim.Adam's arithmetic: step_size = lr / bc1, denom = sqrt(v) / sqrt(bc2) + eps, but
    // multiplying by 1 / sqrt(bc2) (one division less per element; rounding differs by an ulp).
    const double bias1 = 1.0 - std::pow(s.beta1, static_cast<double>(t));
    const double inverse_bias2_sqrt =
        1.0 / std::sqrt(1.0 - std::pow(s.beta2, static_cast<double>(t)));
    const double step_size = lr_scale_ * s.lr.At(step) / bias1;
    // Eigen, because its sqrt vectorises where std::sqrt (which may set errno) does not; in
    // chunks that stay in L1, so that each array is read and written once.
    constexpr int64_t kChunk = 1024;
    for (int64_t begin = 0; begin < x.size(); begin += kChunk) {
      const int64_t count = std::min(kChunk, x.size() - begin);
      Eigen::Map<Eigen::ArrayXd> xs(x.data + begin, count), ms(m + begin, count),
          vs(v + begin, count);
      const Eigen::Map<const Eigen::ArrayXd> gs(g + begin, count);
      ms = s.beta1 * ms + (1.0 - s.beta1) * gs;
      vs = s.beta2 * vs + (1.0 - s.beta2) * gs.square();
      xs -= step_size * ms / (vs.sqrt() * inverse_bias2_sqrt + s.eps);
    }
  }
  iteration_ = step;
}

void SaveAdamCounters(const Adam& adam, std::map<std::string, std::string>* metadata) {
  (*metadata)["adam.iteration"] = std::to_string(adam.iteration());
  std::ostringstream scale;
  scale << std::setprecision(17) << adam.learning_rate_scale();
  (*metadata)["adam.lr_scale"] = scale.str();
  for (int t = 0; t < adam.store_.NumTensors(); ++t)
    (*metadata)["adam.steps." + adam.store_.Name(t)] = std::to_string(adam.StepCount(t));
}

void LoadAdamCounters(const std::map<std::string, std::string>& metadata, const std::string& where,
                      Adam* adam) {
  auto value = [&](const std::string& key) -> const std::string& {
    const auto it = metadata.find(key);
    if (it == metadata.end()) throw Error(where, "checkpoint lacks '" + key + "'");
    return it->second;
  };
  try {
    adam->set_iteration(std::stoll(value("adam.iteration")));
    for (int t = 0; t < adam->store_.NumTensors(); ++t)
      adam->SetStepCount(t, std::stoll(value("adam.steps." + adam->store_.Name(t))));
    // Checkpoints written before the scale was stored ran at scale 1.
    if (metadata.count("adam.lr_scale")) adam->lr_scale_ = std::stod(metadata.at("adam.lr_scale"));
  } catch (const std::logic_error&) {  // std::stoll / std::stod on a malformed number
    throw Error(where, "malformed Adam counters");
  }
  if (!(adam->lr_scale_ > 0.0) || !std::isfinite(adam->lr_scale_))
    throw Error(where, "adam.lr_scale must be a positive number");
}

}  // namespace sg
