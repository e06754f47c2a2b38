// --omc auto's decision (src/render/omc_choice.h): the candidate whose relMSE per second
// is lower, from two independent renders of each; a known variance and a known time give
// the cost exactly, and a candidate that looks quiet only because it misses light pays
// for what it misses.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "render/omc_choice.h"

using namespace selmlt;

namespace {

// Two renders that differ from `mean` by +-e in every value: (a - b)^2 / 2 = 2 e^2.
OmcTrial Trial(const char* method, float mean, float e, long spp, double seconds) {
  OmcTrial t;
  t.method = ParseOmcMethod(method);
  t.a = Image(8, 4, 3);
  t.b = Image(8, 4, 3);
  for (size_t i = 0; i < t.a.data.size(); ++i) {
    t.a.data[i] = mean + e;
    t.b.data[i] = mean - e;
  }
  t.spp = spp;
  t.seconds = seconds;
  return t;
}

}  // namespace

TEST(OmcChoice, CostIsTheTrialImagesRelativeVarianceTimesItsSeconds) {
  OmcTrial t = Trial("pt", 0.5f, 0.1f, 4, 2.0);
  Image mean = TrialMean({t});
  // The mean of the two renders: per value (a - b)^2 / 4 = e^2 = 0.01, relative to
  // mean^2 + 0.01 = 0.26, for the 2 s both renders took.
  EXPECT_NEAR(TrialCost(t, mean), 0.01 / 0.26 * 2.0, 1e-6);
}

TEST(OmcChoice, TheLowerVarianceOrTheFasterCandidateWins) {
  std::vector<double> costs;
  // Equal time: the quieter one.
  EXPECT_EQ(CheaperTrial({Trial("pt", 0.5f, 0.2f, 4, 1.0), Trial("ibpt", 0.5f, 0.1f, 4, 1.0)}, &costs), 1u);
  EXPECT_NEAR(costs[0] / costs[1], 4.0, 1e-4);
  // Equal noise per render: the one that took less time.
  EXPECT_EQ(CheaperTrial({Trial("pt", 0.5f, 0.1f, 4, 1.0), Trial("ibpt", 0.5f, 0.1f, 4, 3.0)}, &costs), 0u);
  EXPECT_NEAR(costs[1] / costs[0], 3.0, 1e-4);
  // Twice the noise (4x the variance) in a third of the time loses.
  EXPECT_EQ(CheaperTrial({Trial("pt", 0.5f, 0.2f, 4, 1.0), Trial("ibpt", 0.5f, 0.1f, 4, 3.0)}), 1u);
}

TEST(OmcChoice, AQuietCandidateThatMissesLightPaysForIt) {
  // Two renders that agree exactly (no measured variance) on an image darker than the other
  // candidate's: the light it misses is error, counted as its variance.
  OmcTrial dark = Trial("pt", 0.1f, 0.0f, 4, 1.0), right = Trial("ibpt", 0.5f, 0.05f, 4, 1.0);
  std::vector<double> costs;
  EXPECT_EQ(CheaperTrial({dark, right}, &costs), 1u);
  EXPECT_GT(costs[0], 10 * costs[1]);
  // Agreeing means move nothing: the quieter one still wins.
  EXPECT_EQ(CheaperTrial({Trial("pt", 0.5f, 0.01f, 4, 1.0), right}), 0u);
  EXPECT_THROW(CheaperTrial({right}), std::invalid_argument);
}

TEST(OmcChoice, NonFiniteValuesCountAsNothingAndBadTrialsAreRefused) {
  OmcTrial t = Trial("pt", 0.5f, 0.1f, 4, 1.0);
  const double clean = TrialCost(t, TrialMean({t}));
  t.a.data[3] = std::numeric_limits<float>::infinity();
  EXPECT_LT(TrialCost(t, TrialMean({Trial("pt", 0.5f, 0.1f, 4, 1.0)})), clean);
  t.seconds = 0;
  EXPECT_THROW(TrialCost(t, TrialMean({t})), std::invalid_argument);
  EXPECT_THROW(TrialMean({}), std::invalid_argument);
}

namespace {

// A 16x16 trial whose values are `inside` in the first `region` pixels and `outside` in
// the rest, each render off by +-e there (+-e_in inside); IBPT's `a_light` holds
// `share` of its first render inside the region and a tenth of it outside.
struct Pattern {
  float inside, outside, e_in, e;
};
OmcTrial Patterned(const char* method, Pattern v, int region, double seconds, float share = -1) {
  OmcTrial t;
  t.method = ParseOmcMethod(method);
  t.a = t.b = Image(16, 16, 3);
  if (share >= 0) t.a_light = Image(16, 16, 3);
  for (int p = 0; p < 256; ++p) {
    const bool in = p < region;
    for (int c = 0; c < 3; ++c) {
      const size_t i = size_t(p) * 3 + c;
      t.a.data[i] = (in ? v.inside : v.outside) + (in ? v.e_in : v.e);
      t.b.data[i] = (in ? v.inside : v.outside) - (in ? v.e_in : v.e);
      if (share >= 0) t.a_light.data[i] = t.a.data[i] * (in ? share : 0.1f);
    }
  }
  t.spp = 4;
  t.seconds = seconds;
  return t;
}

}  // namespace

// The glass torus's case: IBPT's light strategy carries a caustic on an eighth of the
// image, noisy there; the path tracer's two renders agree on a dark floor. The difference
// between the two is hidden in IBPT's variance, so the costs alone choose the path tracer.
TEST(OmcChoice, ACandidateDarkWhereTheLightStrategyCarriesTheLightMissesIt) {
  const Pattern caustic_ibpt{1.0f, 0.5f, 0.9f, 0.1f}, dark_pt{0.02f, 0.5f, 0.0f, 0.05f};
  OmcTrial ibpt = Patterned("ibpt", caustic_ibpt, 32, 1.0, 0.95f);
  OmcTrial pt = Patterned("pt", dark_pt, 32, 1.0);
  OmcTrial ibpt_unsplit = ibpt;
  ibpt_unsplit.a_light = Image();
  std::vector<double> costs;
  ASSERT_EQ(CheaperTrial({pt, ibpt_unsplit}, &costs), 0u) << "the costs alone must choose pt here";
  EXPECT_TRUE(std::isfinite(costs[0]));
  EXPECT_TRUE(MissesLightStrategyLight(pt, ibpt));
  EXPECT_EQ(CheaperTrial({pt, ibpt}, &costs), 1u);
  EXPECT_TRUE(std::isinf(costs[0]));
  EXPECT_FALSE(MissesLightStrategyLight(ibpt, pt));  // only a candidate without the strategy
}

TEST(OmcChoice, OneFireflyDoesNotHideMissedLightAndLightFoundIsNotMissed) {
  const Pattern caustic_ibpt{1.0f, 0.5f, 0.9f, 0.1f};
  OmcTrial ibpt = Patterned("ibpt", caustic_ibpt, 32, 1.0, 0.95f);
  // One render of the path tracer caught a firefly worth twice the region's light.
  OmcTrial pt = Patterned("pt", {0.02f, 0.5f, 0.0f, 0.05f}, 32, 1.0);
  for (int c = 0; c < 3; ++c) pt.b.data[size_t(5) * 3 + c] = 2.0f * 32 * 0.1f / 0.5f;
  EXPECT_TRUE(MissesLightStrategyLight(pt, ibpt));
  // Both renders hold most of the light: nothing is missed, and the quieter wins.
  OmcTrial found = Patterned("pt", {0.8f, 0.5f, 0.05f, 0.05f}, 32, 1.0);
  EXPECT_FALSE(MissesLightStrategyLight(found, ibpt));
  EXPECT_EQ(CheaperTrial({found, ibpt}), 0u);
  // Too few such pixels (8 of 256, under kMissedLightMinPixels) say nothing.
  OmcTrial few_ibpt = Patterned("ibpt", caustic_ibpt, 8, 1.0, 0.95f);
  EXPECT_FALSE(MissesLightStrategyLight(Patterned("pt", {0.02f, 0.5f, 0.0f, 0.05f}, 8, 1.0), few_ibpt));
}

// One firefly in one render of a quiet candidate: relative to the four renders' mean its
// error is capped (the mean rises with it) and the quiet candidate would win; relative to
// their median it counts as relMSE counts it, against the pixel's true value.
TEST(OmcChoice, AFireflyIsMeasuredAgainstTheMedianNotAgainstItself) {
  OmcTrial ibpt = Patterned("ibpt", {0.1f, 0.1f, 0.02f, 0.02f}, 0, 1.0);
  OmcTrial pt = Patterned("pt", {0.1f, 0.1f, 0.005f, 0.005f}, 0, 1.0);
  for (int c = 0; c < 3; ++c) pt.a.data[size_t(c)] = 50.0f, pt.b.data[size_t(c)] = 0.1f;
  const Image mean = TrialMean({pt, ibpt});
  EXPECT_LT(TrialCost(pt, mean), TrialCost(ibpt, mean));
  const Image median = TrialMedian({pt, ibpt});
  EXPECT_NEAR(median.data[0], 0.1f, 0.03f);
  EXPECT_EQ(CheaperTrial({pt, ibpt}), 1u);
}

namespace {

// `t` with renders after half its samples that differ by +-e_half (Trial's differ by +-e):
// the per-sample figure moves by 2 e^2 / e_half^2 from spp / 2 to spp.
OmcTrial WithHalves(OmcTrial t, float mean, float e_half, double end_spp) {
  t.a_half = t.b_half = t.a;
  for (size_t i = 0; i < t.a.data.size(); ++i) {
    t.a_half.data[i] = mean + e_half;
    t.b_half.data[i] = mean - e_half;
  }
  t.end_spp = end_spp;
  return t;
}

}  // namespace

TEST(OmcChoice, TheConvergenceSlopeIsTheFiguresRatioBetweenHalfAndAllTheSamples) {
  const float e_half = 0.1f;
  const Image mean = TrialMean({Trial("pt", 0.5f, 0.1f, 8, 1.0)});
  // Independent samples: the variance halves with twice the samples, the figure stays.
  EXPECT_NEAR(ConvergenceSlope(WithHalves(Trial("pt", 0.5f, e_half * std::sqrt(0.5f), 8, 1.0), 0.5f, e_half, 0), mean),
              1.0, 1e-5);
  // Stratified ones: 3 % less per doubling.
  EXPECT_NEAR(ConvergenceSlope(WithHalves(Trial("pt", 0.5f, e_half * std::sqrt(0.485f), 8, 1.0), 0.5f, e_half, 0), mean),
              0.97, 1e-5);
  // Clamped: none falls faster than kMinSlopePerDoubling a doubling, none rises.
  EXPECT_EQ(ConvergenceSlope(WithHalves(Trial("pt", 0.5f, e_half * 0.5f, 8, 1.0), 0.5f, e_half, 0), mean),
            kMinSlopePerDoubling);
  EXPECT_EQ(ConvergenceSlope(WithHalves(Trial("pt", 0.5f, e_half, 8, 1.0), 0.5f, e_half, 0), mean), 1.0);
}

TEST(OmcChoice, AFireflyInOneTileDoesNotMoveTheSlope) {
  // 16x16: each of the 8 x 8 tiles holds 2 x 2 pixels. A firefly in one tile's half
  // renders would make the slope of the whole image 0.2 (a steep fall: a false gain); its
  // tile is left out.
  OmcTrial t = Patterned("pt", {0.5f, 0.5f, 0.0707f, 0.0707f}, 0, 1.0);
  t.spp = 8;
  t = WithHalves(t, 0.5f, 0.1f, 0);
  const Image mean = TrialMedian({t, t});
  const double clean = ConvergenceSlope(t, mean);
  for (int c = 0; c < 3; ++c) t.a_half.data[size_t(c)] = 40.0f;
  EXPECT_NEAR(ConvergenceSlope(t, mean), clean, 1e-6);
  EXPECT_NEAR(clean, 1.0, 0.01);
}

TEST(OmcChoice, TheCostIsCarriedToTheSamplesTheBudgetBuys) {
  // PT 10 % dearer at the trial's 8 spp, but its figure falls 5 % a doubling where IBPT's
  // stays: at 1024 spp (7 doublings, of which kDoublingsCounted count) it is 0.95^4.2 x 1.1
  // = 0.89 of IBPT's.
  const float e = 0.1f;
  OmcTrial pt = WithHalves(Trial("pt", 0.5f, e * std::sqrt(0.55f), 8, 1.0), 0.5f, e * std::sqrt(1.1f / 0.95f), 1024);
  OmcTrial ibpt = WithHalves(Trial("ibpt", 0.5f, e * std::sqrt(0.5f), 8, 1.0), 0.5f, e, 1024);
  std::vector<double> costs, slopes;
  EXPECT_EQ(CheaperTrial({pt, ibpt}, &costs, &slopes), 0u);
  EXPECT_NEAR(slopes[0], 0.95, 1e-4);
  EXPECT_NEAR(slopes[1], 1.0, 1e-4);
  EXPECT_NEAR(costs[0] / costs[1], 1.1 * std::pow(0.95, 7 * kDoublingsCounted), 1e-3);
  // At the trial's own samples the trial's costs stand.
  pt.end_spp = ibpt.end_spp = 8;
  EXPECT_EQ(CheaperTrial({pt, ibpt}, &costs), 1u);
  EXPECT_NEAR(costs[0] / costs[1], 1.1, 1e-3);
  // No further than kMaxDoublings.
  EXPECT_NEAR(CostToTheEnd(pt, 0.95), 1.0, 1e-12);
  pt.end_spp = 8 * std::pow(2.0, 30);
  EXPECT_NEAR(CostToTheEnd(pt, 0.95), std::pow(0.95, kMaxDoublings * kDoublingsCounted), 1e-9);
}

TEST(OmcChoice, TheLosersRendersWeighByTheirVarianceAgainstTheWinnersAtItsEnd) {
  // Variances e^2 per value of each trial image (mean of its two renders): the winner's
  // 0.01 at 2 x 8 spp, the loser's 0.04. At the trial's own 16 spp the weight is
  // 0.01 / (0.01 + 0.04); at 64 spp (two doublings) with a flat figure the winner's
  // variance is a quarter, and with a slope of 0.9 per doubling another 0.9^(2 x 0.6).
  const OmcTrial winner = Trial("pt", 0.5f, 0.1f, 8, 1.0), loser = Trial("ibpt", 0.5f, 0.2f, 8, 1.0);
  const Image norm = TrialMean({winner, loser});
  EXPECT_NEAR(LoserTrialWeight(winner, loser, norm, 1.0, 16), 0.2, 1e-6);
  EXPECT_NEAR(LoserTrialWeight(winner, loser, norm, 1.0, 64), 0.0025 / (0.0025 + 0.04), 1e-6);
  const double v = 0.0025 * std::pow(0.9, 2 * kDoublingsCounted);
  EXPECT_NEAR(LoserTrialWeight(winner, loser, norm, 0.9, 64), v / (v + 0.04), 1e-6);
  // Fewer final samples than the trial's: no doubling counts against the winner.
  EXPECT_NEAR(LoserTrialWeight(winner, loser, norm, 0.9, 8), 0.01 * 2 / (0.01 * 2 + 0.04), 1e-6);
  // A loser with no measured variance, or no final samples: nothing merged.
  EXPECT_EQ(LoserTrialWeight(winner, Trial("ibpt", 0.5f, 0.0f, 8, 1.0), norm, 1.0, 64), 0.0);
  EXPECT_EQ(LoserTrialWeight(winner, loser, norm, 1.0, 0), 0.0);
}
