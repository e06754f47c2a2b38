// --omc auto: see omc_choice.h. Why per unit time and over the whole image: the selective
// image's OMC part is what a user waits for, and the method whose relMSE per second is
// lower gives the better image at any budget (both converge at 1/t). PT wins where light
// sub-paths cannot connect (under a water surface) or cost more than they add (a diffuse
// room), IBPT where they carry caustics; ../shared/refs/peers.csv shows the same split for
// Tungsten's integrators.
#include "render/omc_choice.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace selmlt {

Image TrialMean(const std::vector<OmcTrial>& trials) {
  if (trials.empty()) throw std::invalid_argument("TrialMean: no trial");
  Image mean = trials[0].a;
  for (float& v : mean.data) v = 0.0f;
  const float w = 1.0f / float(2 * trials.size());
  for (const OmcTrial& t : trials) {
    if (t.a.data.size() != mean.data.size() || t.b.data.size() != mean.data.size())
      throw std::invalid_argument("TrialMean: trials of different sizes");
    for (size_t i = 0; i < mean.data.size(); ++i) {
      const float s = t.a.data[i] + t.b.data[i];
      if (std::isfinite(s)) mean.data[i] += w * s;
    }
  }
  return mean;
}

Image TrialMedian(const std::vector<OmcTrial>& trials) {
  if (trials.size() != 2) throw std::invalid_argument("TrialMedian: two trials");
  Image m = trials[0].a;
  for (const OmcTrial& t : trials)
    if (t.a.data.size() != m.data.size() || t.b.data.size() != m.data.size())
      throw std::invalid_argument("TrialMedian: trials of different sizes");
  for (size_t i = 0; i < m.data.size(); ++i) {
    float v[4] = {trials[0].a.data[i], trials[0].b.data[i], trials[1].a.data[i], trials[1].b.data[i]};
    for (float& x : v) x = std::isfinite(x) ? x : 0.0f;
    std::sort(v, v + 4);
    m.data[i] = 0.5f * (v[1] + v[2]);
  }
  return m;
}

namespace {

double Relative(double d2, double m) { return d2 / (m * m + kRelMseEpsilon); }

// Mean over the image's values of f(i), skipping non-finite terms.
template <class F>
double MeanOver(const Image& mean, F&& f) {
  double sum = 0;
  for (size_t i = 0; i < mean.data.size(); ++i) {
    const double v = f(i);
    if (std::isfinite(v)) sum += v;
  }
  return sum / double(mean.data.size());
}

// The relative variance of the trial's image (a + b) / 2.
double TrialVariance(const OmcTrial& t, const Image& mean) {
  return MeanOver(mean, [&](size_t i) {
    const double d = double(t.a.data[i]) - double(t.b.data[i]);
    return Relative(0.25 * d * d, mean.data[i]);
  });
}

double Total(const OmcTrial& t) {
  double sum = 0;
  for (size_t i = 0; i < t.a.data.size(); ++i)
    if (std::isfinite(t.a.data[i] + t.b.data[i])) sum += double(t.a.data[i]) + double(t.b.data[i]);
  return sum;
}

}  // namespace

bool MissesLightStrategyLight(const OmcTrial& x, const OmcTrial& y) {
  if (y.a_light.data.empty() || !x.a_light.data.empty()) return false;
  const size_t n = size_t(y.a.width) * y.a.height;
  // The pixels are chosen from y's first render and judged on its second: a pixel picked
  // for a bright splat in one render is not brighter for it in the other.
  double lx_a = 0, lx_b = 0, ly = 0;
  long count = 0;
  for (size_t p = 0; p < n; ++p) {
    const double all = PixelLuminance(y.a, p), light = PixelLuminance(y.a_light, p);
    if (!(all > 0) || !(light > kLightStrategyShare * all)) continue;
    const double xa = PixelLuminance(x.a, p), xb = PixelLuminance(x.b, p), yb = PixelLuminance(y.b, p);
    if (!std::isfinite(xa + xb + yb)) continue;
    lx_a += xa, lx_b += xb, ly += yb, ++count;
  }
  if (count < kMissedLightMinPixels || double(count) < kMissedLightMinShare * double(n) || !(ly > 0)) return false;
  return std::min(lx_a, lx_b) < kMissedLightRatio * ly;
}

namespace {

// `image` averaged over each value's 3x3 neighbourhood (fewer at the borders).
Image Blur3x3(const Image& image) {
  Image out = image;
  const int w = image.width, h = image.height, ch = image.channels;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < ch; ++c) {
        double sum = 0;
        int n = 0;
        for (int yy = std::max(0, y - 1); yy <= std::min(h - 1, y + 1); ++yy)
          for (int xx = std::max(0, x - 1); xx <= std::min(w - 1, x + 1); ++xx) {
            const float v = image.data[(size_t(yy) * w + xx) * ch + c];
            if (std::isfinite(v)) sum += v, ++n;
          }
        out.data[(size_t(y) * w + x) * ch + c] = n > 0 ? float(sum / n) : 0.0f;
      }
  return out;
}

}  // namespace

double ConvergenceSlope(const OmcTrial& t, const Image& normaliser) {
  const Image &a = t.a, &b = t.b, &ah = t.a_half, &bh = t.b_half;
  for (const Image* x : {&b, &ah, &bh, &normaliser})
    if (x->width != a.width || x->height != a.height || x->channels != a.channels)
      throw std::invalid_argument("ConvergenceSlope: images of different sizes");
  // Relative to the normaliser's 3x3 means: a normaliser per value holds the very renders
  // differenced, lower where they came out low, and reads the slope 1 % a doubling too
  // flat on the measured Cornell box (bench/RESULTS.md).
  const Image norm = Blur3x3(normaliser);
  constexpr int kTiles = 8;
  std::vector<double> full(kTiles * kTiles, 0.0), half(kTiles * kTiles, 0.0);
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const int tile = (y * kTiles / a.height) * kTiles + x * kTiles / a.width;
      for (int c = 0; c < a.channels; ++c) {
        const size_t i = (size_t(y) * a.width + x) * a.channels + c;
        const double d = double(a.data[i]) - double(b.data[i]), dh = double(ah.data[i]) - double(bh.data[i]);
        if (!std::isfinite(d) || !std::isfinite(dh)) continue;
        full[tile] += Relative(d * d, norm.data[i]);
        half[tile] += Relative(dh * dh, norm.data[i]);
      }
    }
  // figure(spp) / figure(spp / 2) = 2 E (a - b)^2 / E (a_half - b_half)^2 over the image,
  // without the tiles that hold kOutlierTile times the median tile's sum in either (a
  // firefly in the first half reads as a steep fall, in the second as a rise).
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const double full_median = median(full), half_median = median(half);
  double sum_full = 0, sum_half = 0;
  for (size_t k = 0; k < full.size(); ++k)
    if (full[k] <= kOutlierTile * full_median && half[k] <= kOutlierTile * half_median)
      sum_full += full[k], sum_half += half[k];
  if (!(sum_half > 0)) return 1.0;
  return std::clamp(2.0 * sum_full / sum_half, kMinSlopePerDoubling, 1.0);
}

double CostToTheEnd(const OmcTrial& t, double slope) {
  if (!(t.end_spp > double(t.spp))) return 1.0;
  return std::pow(slope, kDoublingsCounted * std::min(kMaxDoublings, std::log2(t.end_spp / double(t.spp))));
}

double LoserTrialWeight(const OmcTrial& winner, const OmcTrial& loser, const Image& normaliser, double slope,
                        double final_spp) {
  const double trial_spp = 2.0 * double(winner.spp);
  if (!(final_spp > 0) || trial_spp <= 0) return 0.0;
  const double doublings = std::clamp(std::log2(final_spp / trial_spp), 0.0, kMaxDoublings);
  const double v_winner = TrialVariance(winner, normaliser) * trial_spp / final_spp * std::pow(slope, kDoublingsCounted * doublings);
  const double v_loser = TrialVariance(loser, normaliser);
  if (!(v_winner > 0) || !std::isfinite(v_winner)) return 0.0;
  if (!(v_loser > 0) || !std::isfinite(v_loser)) return 0.0;
  return v_winner / (v_winner + v_loser);
}

double TrialCost(const OmcTrial& t, const Image& mean) {
  if (t.spp < 1 || !(t.seconds > 0)) throw std::invalid_argument("TrialCost: a trial without samples or time");
  return TrialVariance(t, mean) * t.seconds;
}

size_t CheaperTrial(const std::vector<OmcTrial>& trials, std::vector<double>* costs, std::vector<double>* slopes) {
  if (trials.size() != 2) throw std::invalid_argument("CheaperTrial: two trials");
  const Image mean = TrialMedian(trials);
  std::vector<double> var(2), c(2);
  for (size_t k = 0; k < 2; ++k) {
    if (trials[k].spp < 1 || !(trials[k].seconds > 0)) throw std::invalid_argument("CheaperTrial: a trial without samples or time");
    var[k] = TrialVariance(trials[k], mean);
  }
  std::vector<double> slope(2, 1.0);
  for (size_t k = 0; k < 2; ++k)
    if (!trials[k].a_half.data.empty()) slope[k] = ConvergenceSlope(trials[k], mean);
  const OmcTrial &x = trials[0], &y = trials[1];
  const double between = MeanOver(mean, [&](size_t i) {
    const double d = 0.5 * (double(x.a.data[i]) + double(x.b.data[i]) - double(y.a.data[i]) - double(y.b.data[i]));
    return Relative(d * d, mean.data[i]);
  });
  std::vector<double> missed(2, 0.0);
  missed[Total(x) < Total(y) ? 0 : 1] = std::max(0.0, between - var[0] - var[1]);
  for (size_t k = 0; k < 2; ++k) c[k] = (var[k] * CostToTheEnd(trials[k], slope[k]) + missed[k]) * trials[k].seconds;
  for (size_t k = 0; k < 2; ++k)
    if (MissesLightStrategyLight(trials[k], trials[1 - k])) c[k] = std::numeric_limits<double>::infinity();
  if (costs) *costs = c;
  if (slopes) *slopes = slope;
  return c[1] < c[0] ? 1 : 0;
}

}  // namespace selmlt
