// Impulse noise of the OMC indirect image (METHOD.md section 3, steps 2-4).
//
// A median filter is the detector because a firefly is one extreme sample among ordinary
// neighbours: the median ignores it, so |pixel - median| is large exactly there, while
// smooth shading (which the median reproduces) gives nothing.
#include "selmlt/mask.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "mask/mask_internal.h"

namespace selmlt {

std::vector<float> ImpulseNoise(const Image& indirect, int median) {
  if (median != 3 && median != 5)
    throw std::invalid_argument("ImpulseNoise: median neighbourhood " + std::to_string(median) +
                                " is not 3 or 5");
  mask_detail::RequireDimensions("ImpulseNoise", indirect.width, indirect.height);
  // A one-channel image is treated as grey, as CompareImages does; two channels have no
  // meaning as RGB.
  if (indirect.channels != 1 && indirect.channels < 3)
    throw std::invalid_argument("ImpulseNoise: image has " + std::to_string(indirect.channels) +
                                " channels, not RGB or grey");
  mask_detail::RequireSize("ImpulseNoise", "the image data", indirect.data.size(),
                           indirect.pixels() * size_t(indirect.channels));

  const int w = indirect.width, h = indirect.height;
  const int nc = indirect.channels >= 3 ? 3 : 1;
  const int r = median / 2;

  // A NaN or Inf from a broken sample must neither become the image maximum (it would
  // flatten every other pixel's noise to 0) nor poison its neighbours' medians, so it is
  // replaced by 0 before the filter sees it.
  auto value = [&](int x, int y, int c) {
    const float v = indirect.at(x, y, c);
    return std::isfinite(v) ? v : 0.f;
  };

  // Differences are kept in double so that two finite floats of opposite sign near
  // FLT_MAX cannot overflow to Inf.
  std::vector<double> raw(indirect.pixels(), 0.0);
  double image_max = 0.0;
  float window[25];
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int x0 = std::max(0, x - r), x1 = std::min(w - 1, x + r);
      const int y0 = std::max(0, y - r), y1 = std::min(h - 1, y + r);
      double noise = 0.0;
      for (int c = 0; c < nc; ++c) {
        int k = 0;
        for (int yy = y0; yy <= y1; ++yy)
          for (int xx = x0; xx <= x1; ++xx) window[k++] = value(xx, yy, c);
        // The window is clipped at the border, so it can hold an even number of values
        // (4, 6 for 3x3; 12, 16, 20 for 5x5). There the lower of the two middle values
        // is taken: it is always a value of the image (no invented average), and on
        // dark-background renders it leans to the background, so a firefly touching the
        // border still stands out against its few neighbours.
        float* mid = window + (k - 1) / 2;
        std::nth_element(window, mid, window + k);
        noise = std::max(noise, std::fabs(double(value(x, y, c)) - double(*mid)));
      }
      raw[size_t(y) * w + x] = noise;
      image_max = std::max(image_max, noise);
    }

  std::vector<float> out(indirect.pixels(), 0.f);
  // No noise anywhere (a flat or empty image): all 0, rather than 0/0.
  if (image_max > 0.0)
    for (size_t i = 0; i < raw.size(); ++i) out[i] = float(raw[i] / image_max);
  return out;
}

}  // namespace selmlt
