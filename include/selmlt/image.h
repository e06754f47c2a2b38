// Images on the host: float RGB(A) buffers, their files, tone mapping and error metrics.
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace selmlt {

struct ImageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A float image, rows top to bottom, `channels` interleaved floats per pixel.
struct Image {
  int width = 0, height = 0, channels = 3;
  std::vector<float> data;

  Image() = default;
  Image(int w, int h, int c = 3) : width(w), height(h), channels(c), data(size_t(w) * h * c, 0.f) {}
  float& at(int x, int y, int c) { return data[(size_t(y) * width + x) * channels + c]; }
  float at(int x, int y, int c) const { return data[(size_t(y) * width + x) * channels + c]; }
  size_t pixels() const { return size_t(width) * height; }
};

// One named layer of a multilayer EXR: "" is the main RGB image, others become
// "<name>.R", "<name>.G", ... (or "<name>.<channel_names[i]>" when given).
struct ImageLayer {
  std::string name;
  Image image;
  std::vector<std::string> channel_names;  // empty: R,G,B(,A) or Y for one channel
};

// Writes a (multilayer) OpenEXR file, float32, atomically: to a temporary file beside
// the target, then renamed. `attributes` become string attributes of the header.
// NaN/Inf values are written as 0 (and counted in the return value, so callers can warn).
// Throws ImageError naming the path when it cannot be written.
size_t WriteExr(const std::string& path, const std::vector<ImageLayer>& layers,
                const std::map<std::string, std::string>& attributes = {});

// For a signal handler about to end the process at once: removes the temporary file of
// the image being written now, if any (async-signal-safe: one unlink), so that no
// half-written file is left beside the target.
void RemovePartialImageFile() noexcept;

// Writes an 8-bit sRGB PNG of `image` scaled by 2^exposure, clamped, atomically
// (WritePngSrgb of ToneMapSrgb).
void WritePng(const std::string& path, const Image& image, float exposure_ev = 0.f);

// The low-dynamic-range image a PNG holds: RGB scaled by 2^exposure, clamped to [0, 1],
// sRGB-encoded (NaN -> 0). Post-processing of the displayed image works on this.
Image ToneMapSrgb(const Image& image, float exposure_ev = 0.f);
// Writes sRGB-encoded RGB values in [0, 1] as an 8-bit PNG, atomically.
void WritePngSrgb(const std::string& path, const Image& srgb);

// Reads the main RGB of an image file (EXR or anything OpenImageIO reads). Throws
// ImageError naming the path. `layer` selects "<layer>.R/G/B" of a multilayer EXR.
Image ReadImage(const std::string& path, const std::string& layer = "");

// sRGB transfer curve of a linear value in [0,1].
float LinearToSrgb(float v);

// Averages over n x n blocks (the last partial row/column of blocks is dropped).
Image BlockMean(const Image& image, int n);

struct ImageMetrics {
  double rel_mse = 0;     // mean (T-R)^2 / (R^2 + 0.01)
  double mse = 0;         // mean (T-R)^2, linear
  double ldr_mse = 0;     // mean (T8-R8)^2, T8 = round(255 srgb(clamp(T,0,1)))
  double mean_ratio = 0;  // mean luminance T / mean luminance R
};
// Both images must have the same size; RGB channels only. Throws ImageError otherwise.
// With `select` (one flag per pixel), over the selected pixels only (none: all zero).
ImageMetrics CompareImages(const Image& test, const Image& reference, const std::vector<char>* select = nullptr);

// Rec. 709 luminance of one linear RGB triple.
inline double RgbLuminance(double r, double g, double b) { return 0.2126 * r + 0.7152 * g + 0.0722 * b; }
inline double RgbLuminance(const float* rgb) { return RgbLuminance(rgb[0], rgb[1], rgb[2]); }
double MeanLuminance(const Image& image);  // mean of PixelLuminance over the pixels
// Pixel p's luminance: RgbLuminance of an RGB(A) image, the one channel of a grey one.
double PixelLuminance(const Image& image, size_t p);

// relMSE's floor: (T - R)^2 / (R^2 + kRelMseEpsilon), so that black pixels stay finite.
constexpr double kRelMseEpsilon = 0.01;

}  // namespace selmlt
