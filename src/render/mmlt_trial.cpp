#include "render/mmlt_trial.h"

#include <algorithm>
#include <cmath>

namespace selmlt {

const double kMutationCost = 0.7;

double OmcSampleCost(OmcMethod omc) {
  if (omc == OmcMethod::kPt) return 0.35;
  if (omc == OmcMethod::kLt) return 0.45;
  return 1.0;
}

McmcError FitMcmcError(const TrialMeasurement& early, const TrialMeasurement& late) {
  const double dx = 1.0 / early.t_mcmc - 1.0 / late.t_mcmc;
  const double b = dx > 0 ? (early.mcmc - late.mcmc) / dx : 0.0;
  if (!(b > 0)) return {0.0, std::max(0.0, late.mcmc)};
  const double c = late.mcmc - b / late.t_mcmc;
  if (c < 0) return {std::max(0.0, late.mcmc) * late.t_mcmc, 0.0};
  return {b, c};
}

double BestMcmcShare(double omc_with, const McmcError& e) {
  const double s = std::sqrt(std::max(0.0, e.b)), o = std::sqrt(std::max(0.0, omc_with));
  return s + o > 0 ? std::clamp(s / (s + o), 0.05, 0.95) : 0.5;
}

bool ScaleIsOff(const TrialMeasurement& m) {
  return !(std::fabs(m.scale - 1.0) <= std::max(0.1, 3.0 * m.scale_error));
}

TrialPrediction PredictTrial(const TrialMeasurement& now, const McmcError& e, double omc_seconds, double share,
                             double left) {
  TrialPrediction p;
  const double t_omc = omc_seconds + (1 - share) * left, t_mcmc = now.t_mcmc + share * left;
  p.with_mmlt = now.omc_with / t_omc + e.b / t_mcmc + e.c + now.bias;
  p.without_mmlt = now.omc_without / (omc_seconds + left);
  p.keep = p.with_mmlt < p.without_mmlt;
  return p;
}

}  // namespace selmlt
