// Tone curve, block means and the error measures used against the reference images.
#include "selmlt/image.h"

#include <cmath>

#include "image/image_internal.h"

namespace selmlt {

float LinearToSrgb(float v) { return float(detail::SrgbD(double(v))); }

Image BlockMean(const Image& image, int n) {
  if (n < 1) throw ImageError("BlockMean: block size " + std::to_string(n) + " < 1");
  if (image.data.size() != image.pixels() * size_t(image.channels))
    throw ImageError("BlockMean: image has inconsistent data");
  Image out(image.width / n, image.height / n, image.channels);
  const double inv = 1.0 / (double(n) * n);
  for (int by = 0; by < out.height; ++by)
    for (int bx = 0; bx < out.width; ++bx)
      for (int c = 0; c < image.channels; ++c) {
        double sum = 0;
        for (int y = by * n; y < (by + 1) * n; ++y)
          for (int x = bx * n; x < (bx + 1) * n; ++x) sum += image.at(x, y, c);
        out.at(bx, by, c) = float(sum * inv);
      }
  return out;
}

namespace {
// Channel index of RGB channel c: a one-channel image counts as grey.
inline int Src(const Image& im, int c) { return im.channels >= 3 ? c : 0; }

void CheckRgb(const Image& im, const char* what) {
  if (im.channels != 1 && im.channels < 3)
    throw ImageError(std::string("CompareImages: the ") + what + " image has " +
                     std::to_string(im.channels) + " channels, not RGB");
  if (im.data.size() != im.pixels() * size_t(im.channels))
    throw ImageError(std::string("CompareImages: the ") + what + " image has inconsistent data");
}
}  // namespace

double PixelLuminance(const Image& im, size_t p) {
  const float* px = &im.data[p * size_t(im.channels)];
  return im.channels >= 3 ? RgbLuminance(px) : double(px[0]);
}

double MeanLuminance(const Image& image) {
  if (image.pixels() == 0) return 0.0;
  double sum = 0;
  for (size_t p = 0; p < image.pixels(); ++p) sum += PixelLuminance(image, p);
  return sum / double(image.pixels());
}

ImageMetrics CompareImages(const Image& test, const Image& reference, const std::vector<char>* select) {
  if (test.width != reference.width || test.height != reference.height)
    throw ImageError("CompareImages: size mismatch, test " + std::to_string(test.width) + "x" +
                     std::to_string(test.height) + ", reference " +
                     std::to_string(reference.width) + "x" + std::to_string(reference.height));
  CheckRgb(test, "test");
  CheckRgb(reference, "reference");
  if (test.pixels() == 0) throw ImageError("CompareImages: empty images");
  if (select && select->size() != test.pixels()) throw ImageError("CompareImages: the selection is not one flag per pixel");
  double rel = 0, mse = 0, ldr = 0, lum_t = 0, lum_r = 0;
  size_t count = 0;
  for (int y = 0; y < test.height; ++y)
    for (int x = 0; x < test.width; ++x) {
      if (select && !(*select)[size_t(y) * size_t(test.width) + size_t(x)]) continue;
      ++count;
      for (int c = 0; c < 3; ++c) {
        const double t = test.at(x, y, Src(test, c));
        const double r = reference.at(x, y, Src(reference, c));
        const double d = t - r;
        mse += d * d;
        rel += d * d / (r * r + kRelMseEpsilon);
        const double d8 = double(detail::ToSrgb8(t) - detail::ToSrgb8(r));
        ldr += d8 * d8;
      }
      const size_t p = size_t(y) * size_t(test.width) + size_t(x);
      lum_t += PixelLuminance(test, p);
      lum_r += PixelLuminance(reference, p);
    }
  ImageMetrics m;
  if (count == 0) return m;
  const double n = double(count) * 3.0;
  m.rel_mse = rel / n;
  m.mse = mse / n;
  m.ldr_mse = ldr / n;
  m.mean_ratio = lum_t / lum_r;
  return m;
}

}  // namespace selmlt
