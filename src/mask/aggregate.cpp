// Per-region aggregation of the noise (METHOD.md section 3, steps 7-8).
//
// 0.5 * (average + maximum) of the values above tau: the average alone would let a
// region's many quiet pixels drown one firefly, yet one firefly on a glossy surface is
// exactly the evidence of hard transport, so the maximum weighs in too. Values at or below
// tau (residual noise of any render) are left out so that they do not dilute the average.
#include "selmlt/mask.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "mask/mask_internal.h"

namespace selmlt {

std::vector<float> AggregateRegions(const std::vector<float>& noise, const std::vector<int>& regions,
                                    float tau) {
  mask_detail::RequireSize("AggregateRegions", "the region map", regions.size(), noise.size());
  int count = 0;
  for (int id : regions) {
    if (id < 0) throw std::invalid_argument("AggregateRegions: negative region id " + std::to_string(id));
    count = std::max(count, id + 1);
  }

  // Sums in double: a region can hold millions of pixels.
  std::vector<double> sum(size_t(count), 0.0), max(size_t(count), 0.0);
  std::vector<size_t> n(size_t(count), 0);
  for (size_t i = 0; i < noise.size(); ++i) {
    // "Above tau" is strict, and a NaN compares false, so it takes no part.
    if (!(noise[i] > tau)) continue;
    const size_t r = size_t(regions[i]);
    sum[r] += noise[i];
    max[r] = std::max(max[r], double(noise[i]));
    ++n[r];
  }
  std::vector<double> value(size_t(count), 0.0);
  for (size_t r = 0; r < value.size(); ++r)
    if (n[r] > 0) value[r] = 0.5 * (sum[r] / double(n[r]) + max[r]);

  std::vector<float> out(noise.size());
  for (size_t i = 0; i < noise.size(); ++i) out[i] = float(value[size_t(regions[i])]);
  return out;
}

}  // namespace selmlt
