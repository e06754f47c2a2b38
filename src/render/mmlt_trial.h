// --mmlt-gate measured (issue 19): whether MMLT's share of a selective render lowers the
// image's error, decided from what the first passes of both parts measure. The numbers
// are sums over pixels, each weighted as relMSE weighs it; the driver measures them
// (src/render/selective.cpp, Selective::Measure) and these functions decide.
#pragma once

#include <selmlt/render.h>

namespace selmlt {

// Under sample budgets the trial's clock is work, not seconds, so that a seed's decision is
// the same in every run: the cost of one pixel sample of an OMC method (pt, lt,
// ibpt) and of one MMLT mutation, in IBPT pixel samples (a camera and a light sub-path
// each). Ratios of rates measured at 128x128 on the bench scenes (bench/RESULTS.md, "The
// trial under sample budgets").
double OmcSampleCost(OmcMethod omc);
extern const double kMutationCost;

// One measurement during the trial.
struct TrialMeasurement {
  // The OMC part's variance x seconds (its error after t seconds of OMC passes is this
  // over t): with MMLT, of D + (1 - alpha) I; without, of D + I.
  double omc_with = 0, omc_without = 0;
  double mcmc = 0;    // MMLT's error now, from two independent half-images
  double t_mcmc = 0;  // after this many seconds of mutations (the bootstrap not counted)
  // MMLT's error that both halves share (its image against the OMC method's, less both
  // variances; >= 0): light the whole bootstrap missed. Counted as not falling with time.
  double bias = 0;
  // MMLT's indirect light over the OMC method's (alpha x I), summed over the image, and
  // the standard error of that ratio from both parts' measured variances.
  double scale = 1, scale_error = 0;
};

// Whether MMLT's image holds other light than the OMC method's where it renders: the
// ratio of their totals off 1 by more than 10 % and three standard errors. Then MMLT's
// normalisation (the bootstrap) missed light, which no split of the time repairs (the
// water pool: 1 % of the pool floor's light), and MMLT is not used whatever its noise.
bool ScaleIsOff(const TrialMeasurement& m);

// MMLT's error as E(t) = b / t + c: b the part more mutations reduce, c the part they do
// not within a render (the bootstrap's scale and start states, chains that have not yet
// spread from where they started).
struct McmcError {
  double b = 0, c = 0;
};

// b and c through two measurements at different times, each clamped >= 0 (an error that
// did not fall is all c; one that fell faster than 1/t is all b).
McmcError FitMcmcError(const TrialMeasurement& early, const TrialMeasurement& late);

// The share of the time MMLT's passes get that makes omc / t_omc + b / t_mcmc least,
// sqrt(b) / (sqrt(omc) + sqrt(b)), within [0.05, 0.95].
double BestMcmcShare(double omc_with, const McmcError& e);

struct TrialPrediction {
  double with_mmlt = 0, without_mmlt = 0;  // predicted error sums at the end of the budget
  bool keep = false;                       // MMLT goes on: with_mmlt < without_mmlt
};

// The errors at the end when `left` seconds remain, MMLT's passes taking `share` of them:
// with MMLT, omc_with / t_omc + b / t_mcmc + c + bias; without, omc_without over all the OMC time
// (the passes so far, `omc_seconds`, and all that is left).
TrialPrediction PredictTrial(const TrialMeasurement& now, const McmcError& e, double omc_seconds, double share,
                             double left);

}  // namespace selmlt
