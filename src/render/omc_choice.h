// --omc auto (issue 19, item 4): which OMC method renders a selective image, from a short
// trial of each candidate before the mask.
#pragma once

#include <selmlt/image.h>
#include <selmlt/render.h>

#include <cstdint>
#include <vector>

namespace selmlt {

// One candidate's trial: two renders of `spp` samples per pixel each with independent
// random numbers (two seeds: under the Sobol source two halves of one sequence are not
// independent), their combined (direct + indirect) images, and the time both took.
struct OmcTrial {
  OmcMethod method = OmcMethod::kIbpt;
  Image a, b;
  Image a_light;  // IBPT: the part of `a` its light strategy splatted (empty for others)
  long spp = 0;
  double seconds = 0;
  // The same two renders after their first spp / 2 samples, and the samples per pixel the
  // render's budget buys this candidate: with both, its cost is carried to the end of the
  // budget by ConvergenceSlope (empty or 0: the trial's cost as it is).
  Image a_half, b_half;
  double end_spp = 0;
};

// What a candidate's image costs: relMSE at unit sampling time, that is the relative
// variance of its trial image (the mean of its two renders) times the seconds that image
// took. Per pixel value, Var(mean) = E (a - b)^2 / 4, relative to `mean`^2 + 0.01 as
// relMSE (selmlt compare) is. Non-finite values count as nothing (the kernels drop them).
double TrialCost(const OmcTrial& t, const Image& mean);

// The mean of every trial's renders: the common image each cost is relative to.
Image TrialMean(const std::vector<OmcTrial>& trials);

// Per value, the median of the two trials' four renders (the mean of the middle two): what
// CheaperTrial measures relative to. relMSE divides by the true value; a firefly in one
// render would also raise a mean, and so hide its own error (a value 4x the mean's at most).
Image TrialMedian(const std::vector<OmcTrial>& trials);

// How the candidate's per-sample figure (samples x relative variance, constant for
// independent samples) changes per doubling of the samples, from its renders at spp / 2
// and spp relative to `normaliser`. Owen-scrambled Sobol points make it fall: on the
// measured Cornell box 6-7 % from 4 to 8 spp for PT, 2 % for IBPT, whose light sub-paths
// land in pixels unstratified; a trial of a few samples that takes the figure as constant
// misjudges the two by 1.3x at a minute's budget (bench/RESULTS.md, "`--omc auto` carries
// its trial to the end of the budget"). Clamped to [kMinSlopePerDoubling, 1].
double ConvergenceSlope(const OmcTrial& t, const Image& normaliser);

// The factor that carries the trial's cost to the end of the budget: slope to the power of
// kDoublingsCounted of the doublings from spp to end_spp (at most kMaxDoublings). Not all of
// them: the gain per doubling shrinks as the samples grow, and the later doublings of the
// measured Cornell box gain 0.6 (PT) and 0.4 (IBPT) of what the first one would over as
// many (bench/RESULTS.md). 1 without end_spp.
double CostToTheEnd(const OmcTrial& t, double slope);

// The index of the cheaper of two trials (the first among equals), with their costs.
// A method that misses rare bright paths (light in a lampshade, for the path tracer)
// looks quiet in a few samples: its renders agree with each other and are darker than
// the other method's. So the two trial images are compared too: E (X1 - X2)^2 is the sum
// of both variances when both measured theirs truly, and what the difference holds
// beyond that is added to the cost of the darker one (the one missing light).
// Where the trial has too few samples to hold the rare paths (a caustic seen by the path
// tracer: its two renders agree on a dark floor), that comparison fails; IBPT's light
// strategy says where such light is. In the pixels where it carries more than
// kLightStrategyShare of IBPT's first render, a candidate without that strategy whose
// either render holds less than kMissedLightRatio of IBPT's second render's light there
// (a firefly can fill one render, not both) misses light: its cost is infinite. The
// pixels must be at least kMissedLightMinPixels and kMissedLightMinShare of the image.
// Each candidate's variance is carried to the end of the budget by CostToTheEnd (the
// missed light is not: it is not noise that samples average away).
size_t CheaperTrial(const std::vector<OmcTrial>& trials, std::vector<double>* costs = nullptr,
                    std::vector<double>* slopes = nullptr);

// The weight of the losing trial's image (the mean of its two renders) in the final image,
// where both candidates estimate the same image: inverse-variance weights from the trial,
// the winner's variance carried to the `final_spp` samples per pixel it ends with as
// CostToTheEnd carries its cost (Var(N) = Var(2 spp) x 2 spp / N x slope^(counted
// doublings)). The losing renders are then not wasted: PT's win on a diffuse room at the
// README's 64 spp leaves IBPT's 2 x 8 trial samples, worth about 30 of PT's.
double LoserTrialWeight(const OmcTrial& winner, const OmcTrial& loser, const Image& normaliser, double slope,
                        double final_spp);

// Whether `x` (no light strategy) misses light that `y`'s light strategy carries, as above.
bool MissesLightStrategyLight(const OmcTrial& x, const OmcTrial& y);

// The trial's two renders of each candidate run under the image's seed XOR these.
inline constexpr uint32_t kTrialSeedMix[2] = {0x5bd1e995u, 0x27d4eb2fu};

inline constexpr double kMinSlopePerDoubling = 0.9;
inline constexpr double kMaxDoublings = 12;
inline constexpr double kDoublingsCounted = 0.6;
inline constexpr double kOutlierTile = 8;

inline constexpr double kLightStrategyShare = 0.9;
inline constexpr double kMissedLightRatio = 0.5;
inline constexpr long kMissedLightMinPixels = 16;
inline constexpr double kMissedLightMinShare = 0.001;

}  // namespace selmlt
