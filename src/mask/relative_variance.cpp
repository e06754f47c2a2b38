// The variance rule's measure of hard light (issue 19): per region, the OMC estimator's
// relative variance per sample.
//
// Why this and not the impulse noise: ordinary Monte Carlo noise has a relative variance
// per sample of order one (diffuse interreflection under IBPT: 0.3-3), whatever the image
// around it holds; light OMC cannot sample well (a caustic seen in a mirror, a lamp behind
// glass) arrives as rare samples many times the mean, and its relative variance per sample
// is hundreds to millions. Relative to the region's own mean, the verdict does not depend
// on the brightest thing elsewhere in the image, and a noiseless image has no hard region.
// Pooling the variance over the region (rather than judging pixels) is what makes 16
// samples per pixel enough: a region of n pixels holds 16 n samples of the same transport.
#include "selmlt/mask.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "mask/mask_internal.h"

namespace selmlt {
std::vector<float> RegionRelativeVariance(const MaskSamples& samples, const std::vector<int>& regions,
                                          std::vector<float>* per_pixel) {
  const Image& all = samples.indirect;
  const Image& first = samples.first;
  mask_detail::RequireDimensions("RegionRelativeVariance", all.width, all.height);
  if (!(samples.first_spp > 0 && samples.first_spp < samples.spp))
    throw std::invalid_argument("RegionRelativeVariance: the first part has " + std::to_string(samples.first_spp) +
                                " of " + std::to_string(samples.spp) +
                                " samples per pixel; it needs at least one, and the rest at least one");
  if (first.width != all.width || first.height != all.height || first.channels != all.channels)
    throw std::invalid_argument("RegionRelativeVariance: the first part's image is " + std::to_string(first.width) +
                                "x" + std::to_string(first.height) + ", the whole's " + std::to_string(all.width) +
                                "x" + std::to_string(all.height));
  if (all.channels != 1 && all.channels < 3)
    throw std::invalid_argument("RegionRelativeVariance: image has " + std::to_string(all.channels) +
                                " channels, not RGB or grey");
  const size_t n = all.pixels();
  mask_detail::RequireSize("RegionRelativeVariance", "the image data", all.data.size(), n * size_t(all.channels));
  mask_detail::RequireSize("RegionRelativeVariance", "the first part's data", first.data.size(),
                           n * size_t(all.channels));
  mask_detail::RequireSize("RegionRelativeVariance", "the region map", regions.size(), n);
  int count = 0;
  for (int id : regions) {
    if (id < 0) throw std::invalid_argument("RegionRelativeVariance: negative region id " + std::to_string(id));
    count = std::max(count, id + 1);
  }

  // The two parts' means per pixel: m1 of k1 samples, m2 of the other k2. Under the Sobol
  // source the parts are two blocks of one stratified sequence, negatively correlated, so
  // (m1 - m2)^2 over-states the variance of smooth light a little; rare bright samples,
  // what the rule looks for, are not stratified away, so the verdicts are unchanged.
  const double k = double(samples.spp), k1 = double(samples.first_spp), k2 = k - k1;
  const double parts = 1.0 / k1 + 1.0 / k2;
  std::vector<double> var(n, 0.0);
  std::vector<char> used(n, 0);
  // Sums in double: a region can hold millions of pixels.
  std::vector<double> var_sum(size_t(count), 0.0), mean_sum(size_t(count), 0.0);
  std::vector<size_t> pixels(size_t(count), 0);
  for (size_t p = 0; p < n; ++p) {
    const double m = PixelLuminance(all, p), m1 = PixelLuminance(first, p);
    const double m2 = (k * m - k1 * m1) / k2;
    const double v = (m1 - m2) * (m1 - m2) / parts;
    if (!std::isfinite(m) || !std::isfinite(v)) continue;
    const size_t r = size_t(regions[p]);
    var[p] = v;
    used[p] = 1;
    var_sum[r] += v;
    mean_sum[r] += m;
    ++pixels[r];
  }
  std::vector<double> value(size_t(count), 0.0), mean(size_t(count), 0.0);
  for (size_t r = 0; r < value.size(); ++r) {
    if (pixels[r] == 0) continue;
    mean[r] = mean_sum[r] / double(pixels[r]);
    // No light seen (or a region of negative light, which radiance is not): nothing to judge.
    if (mean[r] > 0) value[r] = var_sum[r] / double(pixels[r]) / (mean[r] * mean[r]);
  }

  std::vector<float> out(n);
  for (size_t p = 0; p < n; ++p) out[p] = float(std::min(value[size_t(regions[p])], 3.0e38));
  if (per_pixel) {
    per_pixel->assign(n, 0.f);
    for (size_t p = 0; p < n; ++p) {
      const double m = mean[size_t(regions[p])];
      if (used[p] && m > 0) (*per_pixel)[p] = float(std::min(var[p] / (m * m), 3.0e38));
    }
  }
  return out;
}

}  // namespace selmlt
