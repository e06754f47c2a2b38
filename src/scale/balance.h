// How a pass of a job is shared out among its members.
//
// All members run their passes in step (one exchange of their state per pass), each
// sized to about pass_seconds of its own measured rate, so a slow device does less work
// per pass rather than holding the others up. Near a sample or mutation target the work
// left is divided in proportion to those rates. Every member computes the same division
// from the same exchanged numbers, so no member decides alone.
#pragma once

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

namespace selmlt {

// `want[i]`: the work (paths or mutations) member i can do in one pass; `per_count[i]`:
// the work one of its counts stands for (pixels per sample per pixel; effective chains
// per mutation per chain; 0: it has nothing to do). `remaining` <= 0: no target. Returns
// counts per member: their work is at most want[i], and sums to the work remaining when
// less than all of it is left (overshooting by less than one count of a member where the
// counts are not all the same size).
inline std::vector<long> ShareOutPass(const std::vector<double>& want, const std::vector<double>& per_count,
                                      double remaining) {
  const size_t n = want.size();
  std::vector<long> counts(n, 0);
  double total = 0;
  for (size_t i = 0; i < n; ++i)
    if (per_count[i] > 0 && want[i] > 0) total += want[i];
  if (total <= 0) return counts;
  if (remaining <= 0 || total <= remaining) {
    for (size_t i = 0; i < n; ++i)
      if (per_count[i] > 0 && want[i] > 0) counts[i] = std::max<long>(1, std::lround(want[i] / per_count[i]));
    return counts;
  }
  std::vector<double> frac(n, -1.0);
  double given = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!(per_count[i] > 0 && want[i] > 0)) continue;
    const double share = remaining * want[i] / total / per_count[i];
    counts[i] = long(std::floor(share));
    frac[i] = share - double(counts[i]);
    given += double(counts[i]) * per_count[i];
  }
  // The rest by largest remainder (ties: lower index), one count each, until none is left.
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return frac[a] > frac[b]; });
  for (size_t i : order) {
    if (frac[i] < 0 || given >= remaining - 1e-9) break;
    ++counts[i];
    given += per_count[i];
  }
  return counts;
}

}  // namespace selmlt
