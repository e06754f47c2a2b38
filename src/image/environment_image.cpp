// Reading an environment map (--env) and refusing one the renderer cannot use.
#include <selmlt/image.h>
#include <selmlt/scene.h>

#include <cmath>

namespace selmlt {

EnvImage ReadEnvironmentMap(const std::string& path) {
  Image img;
  try {
    img = ReadImage(path);
  } catch (const ImageError& e) {
    throw ImageError(std::string("environment map ") + e.what());
  }
  const std::string where = "environment map " + path + ": ";
  if (img.width != 2 * img.height)
    throw ImageError(where + "is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                     ", not an equirectangular image twice as wide as high");
  for (size_t i = 0; i < img.data.size(); ++i)
    if (!std::isfinite(img.data[i]) || img.data[i] < 0) {
      const size_t p = i / 3;
      throw ImageError(where + "texel (" + std::to_string(p % size_t(img.width)) + ", " +
                       std::to_string(p / size_t(img.width)) + ") is " +
                       (std::isfinite(img.data[i]) ? "negative" : "not finite"));
    }
  return {img.width, img.height, std::move(img.data)};
}

}  // namespace selmlt
