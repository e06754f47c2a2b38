// --mmlt-gate measured's arithmetic (src/render/mmlt_trial.h): MMLT's error split into the
// part time reduces and the part it does not, the split of the time, and the decision.
#include <gtest/gtest.h>

#include "render/mmlt_trial.h"

#include <cmath>

using namespace selmlt;

namespace {

TrialMeasurement At(double t, double b, double c) {
  TrialMeasurement m;
  m.t_mcmc = t;
  m.mcmc = b / t + c;
  return m;
}

}  // namespace

// Two exact points of b / t + c give b and c back; an error that did not fall is all c;
// one that fell faster than 1/t is all b (so neither is ever negative).
TEST(MmltTrial, FitSplitsWhatTimeReducesFromWhatItDoesNot) {
  McmcError e = FitMcmcError(At(1.0, 6.0, 0.5), At(2.0, 6.0, 0.5));
  EXPECT_NEAR(e.b, 6.0, 1e-12);
  EXPECT_NEAR(e.c, 0.5, 1e-12);
  e = FitMcmcError(At(1.0, 0.0, 2.0), At(3.0, 0.0, 2.5));  // rose: nothing is b
  EXPECT_EQ(e.b, 0.0);
  EXPECT_EQ(e.c, 2.5);
  TrialMeasurement early = At(1.0, 10.0, 0.0), late = At(2.0, 1.0, 0.0);  // fell 10x in twice the time
  e = FitMcmcError(early, late);
  EXPECT_EQ(e.c, 0.0);
  EXPECT_NEAR(e.b, late.mcmc * late.t_mcmc, 1e-12);
  e = FitMcmcError(late, late);  // one time twice: no slope to fit
  EXPECT_EQ(e.b, 0.0);
  EXPECT_EQ(e.c, late.mcmc);
}

// The split minimises a / t_omc + b / t_mcmc: sqrt(b) / (sqrt(a) + sqrt(b)), bounded.
TEST(MmltTrial, ShareBalancesTheTwoParts) {
  EXPECT_NEAR(BestMcmcShare(4.0, {1.0, 0.0}), 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(BestMcmcShare(1.0, {1.0, 7.0}), 0.5, 1e-12);  // c takes no part
  EXPECT_EQ(BestMcmcShare(1.0, {0.0, 0.0}), 0.05);
  EXPECT_EQ(BestMcmcShare(0.0, {1.0, 0.0}), 0.95);
}

// MMLT is kept exactly when the error predicted with it is below the OMC method's alone,
// each over the time each part will have had.
TEST(MmltTrial, KeepsMmltOnlyWhereItLowersThePredictedError) {
  TrialMeasurement m;
  m.omc_with = 1.0;       // the easy pixels' OMC error x seconds
  m.omc_without = 100.0;  // with the hard ones too: they are where OMC is noisy
  m.t_mcmc = 1.0;
  // MMLT's hard pixels: b = 4, c = 0. 10 s of OMC so far, 10 left, half to MMLT:
  // with = 1 / 15 + 4 / 6, without = 100 / 20.
  TrialPrediction p = PredictTrial(m, {4.0, 0.0}, 10.0, 0.5, 10.0);
  EXPECT_NEAR(p.with_mmlt, 1.0 / 15.0 + 4.0 / 6.0, 1e-12);
  EXPECT_NEAR(p.without_mmlt, 5.0, 1e-12);
  EXPECT_TRUE(p.keep);
  // The same MMLT with an error no time reduces above the OMC method's: dropped.
  p = PredictTrial(m, {4.0, 5.0}, 10.0, 0.5, 10.0);
  EXPECT_FALSE(p.keep);
  // Or with a bias (light its bootstrap missed) as large: dropped too.
  m.bias = 5.0;
  p = PredictTrial(m, {4.0, 0.0}, 10.0, 0.5, 10.0);
  EXPECT_NEAR(p.with_mmlt, 1.0 / 15.0 + 4.0 / 6.0 + 5.0, 1e-12);
  EXPECT_FALSE(p.keep);
  m.bias = 0;
  // An OMC method nearly as good on the hard pixels as elsewhere: MMLT costs its time.
  m.omc_without = 1.2;
  p = PredictTrial(m, {0.1, 0.0}, 10.0, 0.5, 10.0);
  EXPECT_NEAR(p.without_mmlt, 0.06, 1e-12);
  EXPECT_FALSE(p.keep);
}

// MMLT's light against the OMC method's where it renders: off by more than 10 % and three
// standard errors means its normalisation missed light (a NaN ratio too).
TEST(MmltTrial, AScaleOffTheOmcMethodsIsCaught) {
  TrialMeasurement m;
  m.scale = 1.05;
  m.scale_error = 0.01;
  EXPECT_FALSE(ScaleIsOff(m));
  m.scale = 0.011;  // the water pool's
  EXPECT_TRUE(ScaleIsOff(m));
  m.scale = 1.3;
  m.scale_error = 0.05;
  EXPECT_TRUE(ScaleIsOff(m));
  m.scale_error = 0.2;  // within the noise of both totals
  EXPECT_FALSE(ScaleIsOff(m));
  m.scale = std::nan("");
  EXPECT_TRUE(ScaleIsOff(m));
}
