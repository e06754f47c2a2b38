// Connected G-buffer regions (METHOD.md section 3, step 6).
//
// Regions, not pixels, decide the mask: a firefly is evidence that the whole surface it
// sits on has hard light transport, so the decision has to spread over every pixel that
// sees the same object with the same material.
#include "selmlt/mask.h"

#include <stdexcept>
#include <string>

#include "mask/mask_internal.h"

namespace selmlt {

std::vector<int> ConnectedRegions(const std::vector<GBufferTexel>& gbuffer, int width, int height,
                                  int connectivity, int* count) {
  if (connectivity != 4 && connectivity != 8)
    throw std::invalid_argument("ConnectedRegions: connectivity " + std::to_string(connectivity) +
                                " is not 4 or 8");
  mask_detail::RequireDimensions("ConnectedRegions", width, height);
  mask_detail::RequireSize("ConnectedRegions", "the G-buffer", gbuffer.size(), size_t(width) * size_t(height));

  static const int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static const int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};

  // Misses carry object = material = -1, so they join each other by the same rule and
  // form regions of their own, as the header asks.
  auto same = [&](size_t a, size_t b) {
    return gbuffer[a].object == gbuffer[b].object && gbuffer[a].material == gbuffer[b].material;
  };

  // Flood fill started from each unlabelled pixel in scan order: that order is what makes
  // the ids follow the scan order of each region's first pixel, with no renumbering. An
  // explicit stack instead of recursion, because one region can cover the whole image.
  std::vector<int> label(gbuffer.size(), -1);
  std::vector<size_t> stack;
  int next = 0;
  for (size_t start = 0; start < gbuffer.size(); ++start) {
    if (label[start] >= 0) continue;
    const int id = next++;
    label[start] = id;
    stack.push_back(start);
    while (!stack.empty()) {
      const size_t p = stack.back();
      stack.pop_back();
      const int px = int(p % size_t(width)), py = int(p / size_t(width));
      for (int k = 0; k < connectivity; ++k) {
        const int qx = px + kDx[k], qy = py + kDy[k];
        if (qx < 0 || qy < 0 || qx >= width || qy >= height) continue;
        const size_t q = size_t(qy) * size_t(width) + size_t(qx);
        if (label[q] >= 0 || !same(p, q)) continue;
        label[q] = id;
        stack.push_back(q);
      }
    }
  }
  if (count) *count = next;
  return label;
}

}  // namespace selmlt
