// Private helpers shared by the image sources.
#pragma once

#include <cmath>

namespace selmlt::detail {

// Exact piecewise sRGB curve in double precision; NaN -> 0, clamped to [0,1].
inline double SrgbD(double v) {
  if (!(v > 0.0)) return 0.0;  // also NaN
  if (v >= 1.0) return 1.0;
  return v < 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

// round(255 * srgb(clamp(v, 0, 1))) as an integer in 0..255.
inline int ToSrgb8(double v) { return int(std::lround(255.0 * SrgbD(v))); }

}  // namespace selmlt::detail
