// Anti-aliasing of the binary composite along mask borders (METHOD.md section 3, last
// point).
//
// With a binary alpha, OMC and MMLT meet along object outlines, and their different noise
// and bias make a pixel-wide seam that stair-steps. The paper smooths the final LDR image
// guided by G-buffer edges; here only pixels where both happen are touched: a mask change
// inside one surface (an override of one part) is not an outline, and an outline without
// a mask change has no seam, so the rest of the image stays exactly as rendered.
#include "selmlt/mask.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "mask/mask_internal.h"

namespace selmlt {
namespace {

// How different two first hits must be to count as an outline. Loose enough to catch a
// silhouette against a wall behind it or a crease, tight enough that a curved surface
// sampled by neighbouring pixels is not an edge.
constexpr float kDepthRelative = 0.1f;  // relative depth difference
constexpr float kNormalCos = 0.8f;      // cosine between normals (about 37 degrees)

bool DepthEdge(float a, float b) {
  const bool fa = std::isfinite(a), fb = std::isfinite(b);
  // A miss may store Inf: finite against non-finite is an edge, two misses are not.
  if (!fa || !fb) return fa != fb;
  return std::fabs(a - b) > kDepthRelative * std::max(std::fabs(a), std::fabs(b));
}

bool NormalEdge(const sl_float4& a, const sl_float4& b) {
  const double la = double(a.x) * a.x + double(a.y) * a.y + double(a.z) * a.z;
  const double lb = double(b.x) * b.x + double(b.y) * b.y + double(b.z) * b.z;
  // No normal (a miss writes zeros) says nothing about the surface.
  if (!(la > 0.0) || !(lb > 0.0)) return false;
  const double dot = double(a.x) * b.x + double(a.y) * b.y + double(a.z) * b.z;
  return dot / std::sqrt(la * lb) < double(kNormalCos);
}

bool GBufferEdge(const GBufferTexel& a, const GBufferTexel& b) {
  return a.object != b.object || a.material != b.material || DepthEdge(a.depth, b.depth) ||
         NormalEdge(a.normal, b.normal);
}

}  // namespace

size_t AntiAliasMaskEdges(Image* ldr, const std::vector<float>& alpha, const std::vector<GBufferTexel>& gbuffer) {
  if (!ldr) throw std::invalid_argument("AntiAliasMaskEdges: no image");
  const int w = ldr->width, h = ldr->height;
  mask_detail::RequireDimensions("AntiAliasMaskEdges", w, h);
  if (ldr->channels < 1) throw std::invalid_argument("AntiAliasMaskEdges: image has no channels");
  mask_detail::RequireSize("AntiAliasMaskEdges", "the image data", ldr->data.size(),
                           ldr->pixels() * size_t(ldr->channels));
  mask_detail::RequireSize("AntiAliasMaskEdges", "the mask", alpha.size(), ldr->pixels());
  mask_detail::RequireSize("AntiAliasMaskEdges", "the G-buffer", gbuffer.size(), ldr->pixels());

  static const int kDx[4] = {1, -1, 0, 0};
  static const int kDy[4] = {0, 0, 1, -1};
  std::vector<char> selected(ldr->pixels(), 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t p = size_t(y) * w + x;
      bool mask_change = false, outline = false;
      for (int k = 0; k < 4; ++k) {
        const int qx = x + kDx[k], qy = y + kDy[k];
        if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
        const size_t q = size_t(qy) * w + qx;
        mask_change |= alpha[q] != alpha[p];
        outline |= GBufferEdge(gbuffer[p], gbuffer[q]);
      }
      selected[p] = mask_change && outline;
    }

  // A 3x3 tent (centre 4, sides 2, corners 1), over both sides of the edge: it blends the
  // two renders across the seam while the centre weight keeps the pixel's own colour
  // dominant, so outlines soften rather than smear. Every output is read from the
  // unmodified input, so the result does not depend on the scan order. At the image
  // border the missing weights are dropped and the rest renormalised. Sums in double:
  // a uniform neighbourhood then gives back its value bit for bit, so such a pixel does
  // not count as changed. Only RGB is filtered; a fourth (alpha) channel is left alone.
  const Image src = *ldr;
  const int nc = std::min(ldr->channels, 3);
  size_t changed = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (!selected[size_t(y) * w + x]) continue;
      bool differs = false;
      for (int c = 0; c < nc; ++c) {
        double sum = 0.0, weight = 0.0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int qx = x + dx, qy = y + dy;
            if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
            const double wt = double((2 - std::abs(dx)) * (2 - std::abs(dy)));
            sum += wt * src.at(qx, qy, c);
            weight += wt;
          }
        const float v = float(sum / weight);
        if (v != src.at(x, y, c)) {
          ldr->at(x, y, c) = v;
          differs = true;
        }
      }
      changed += differs;
    }
  return changed;
}

}  // namespace selmlt
