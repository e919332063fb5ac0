#include "experiments/language/learned_language.h"

#include <iomanip>
#include <sstream>

#include "core/error.h"
#include "core/model/language_field.h"
#include "core/optim/adam.h"
#include "core/optim/stochastic_driver.h"
#include "core/optim/training_loop.h"
#include "experiments/language/average_language.h"
#include "experiments/language/registration_language.h"
#include "losses/costs/language_cost.h"

namespace sg {

LearnedLanguageOptions LearnedLanguageOptions::FromConfig(const Config& c) {
  LearnedLanguageOptions o;
  o.latent_dim = static_cast<int>(c.GetInt("stage3.latent_dim"));
  o.hidden = static_cast<int>(c.GetInt("stage3.mlp_hidden"));
  o.iterations = static_cast<int>(c.GetInt("stage3.iterations"));
  o.lr = c.GetDouble("stage3.lr");
  o.lr_final_factor = c.GetDouble("stage3.lr_final_factor");
  o.seed = static_cast<uint64_t>(c.GetInt("stage3.seed"));
  o.init = c.GetString("stage3.init");
  if (o.init == "registration") o.registration_lambda = RegistrationLambda(c);
  o.init_iterations = static_cast<int>(c.GetInt("stage3.init_iterations"));
  o.init_lr = c.GetDouble("stage3.init_lr");
  return o;
}

double LearnedLanguage::Fit(const LanguageProblem& problem, ParameterStore* out) {
  const LearnedLanguageOptions& o = options_;
  if (problem.views.empty()) throw Error("stage 3", "no training view has supervised pixels");
  LanguageFieldShape shape;
  shape.latent = o.latent_dim;
  shape.hidden = o.hidden;
  shape.out = problem.feature_dim;
  const uint64_t seed = o.seed;
  std::mt19937_64 rng(seed);
  ParameterStore store;
  LanguageField::AddTensors(problem.centres, shape, rng, &store);

  const int iterations = o.iterations;
  AdamSettings settings;
  settings.lr = {o.lr, o.lr * o.lr_final_factor, 0, 1.0, iterations};
  Adam adam(store, settings);
  const double* position = store.Get(LanguageField::kPosition).data;
  const std::string& init = o.init;
  if (init != "random" && !checkpoints_.resuming()) {  // a resumed run is past its init
    // Fit the field to the features of a training-free method first (one full-batch cost), then
    // train as usual.
    const RowMatrix<double> initial = init == "average"
                                          ? AverageFeatures(problem)
                                          : RegisterFeatures(problem, o.registration_lambda);
    AdamSettings fit_settings;
    fit_settings.lr = ExponentialSchedule::Constant(o.init_lr);
    Adam fit_adam(store, fit_settings);
    StochasticDriver fit(store, fit_adam, [&](ceres::Problem&, StochasticDriver& drv) {
      drv.AddResidualBlock(0, new LanguageFeatureFitCost(initial, shape, position), nullptr,
                           LanguageField::TensorNames());
    });
    fit.SetConstant(LanguageField::kPosition);
    TrainingLoopOptions run;
    run.iterations = o.init_iterations;
    run.stage = "stage 3 init (fit to the " + init + " features)";
    Train(fit, seed, run);
    for (int t = 0; t < store.NumTensors(); ++t)  // the main run starts with fresh moments
      for (const char* m : {Adam::kFirstMoment, Adam::kSecondMoment})
        if (double* moment = store.Companion(t, m))
          std::fill(moment, moment + store.Get(t).size(), 0.0);
  }
  StochasticDriver driver(store, adam, [&](ceres::Problem&, StochasticDriver& drv) {
    for (size_t v = 0; v < problem.views.size(); ++v)
      drv.AddResidualBlock(static_cast<int>(v),
                           new LanguageCosineCost(problem.views[v], shape, position), nullptr,
                           LanguageField::TensorNames());
  });
  driver.SetConstant(LanguageField::kPosition);
  TrainingLoopOptions run;
  run.iterations = iterations;
  run.stage = "stage 3";
  TrainingHooks hooks;
  ViewSampler sampler(seed);
  ArmLoopCheckpoints(checkpoints_, &store, &adam, &sampler, &run, &hooks);
  Train(driver, sampler, run, hooks);

  // The mean loss over all training views, and the decoded features.
  double loss = 0;
  for (int v : driver.Views()) loss += driver.EvaluateView(v);
  loss /= static_cast<double>(problem.views.size());
  LanguageDecoding<double> decoding;
  std::vector<const double*> decoder;
  for (const std::string& name : MlpTensorNames(LanguageField::kDecoder))
    decoder.push_back(store.Get(name).data);
  DecodeLanguage<double>(shape, problem.num_superg, store.Get(LanguageField::kLatent).data,
                         decoder.data(), position, &decoding);
  for (int t = 0; t < store.NumTensors(); ++t) {
    const TensorView v = store.Get(t);
    out->Add(store.Name(t), v.rows, v.cols, std::vector<double>(v.data, v.data + v.size()));
  }
  const RowMatrix<double>& F = decoding.features;
  out->Add(LanguageField::kFeatures, F.rows(), F.cols(),
           std::vector<double>(F.data(), F.data() + F.size()));
  return loss;
}

}  // namespace sg
