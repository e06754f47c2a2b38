// --omc auto's decision (src/render/omc_choice.h): the candidate whose relMSE per second
// is lower, from two independent renders of each; a known variance and a known time give
// the cost exactly, and a candidate that looks quiet only because it misses light pays
// for what it misses.
#include <gtest/gtest.h>

#include <limits>

#include "render/omc_choice.h"

using namespace selmlt;

namespace {

// Two renders that differ from `mean` by +-e in every value: (a - b)^2 / 2 = 2 e^2.
OmcTrial Trial(const char* method, float mean, float e, long spp, double seconds) {
  OmcTrial t;
  t.method = method;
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
