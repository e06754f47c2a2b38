// Environment maps (--env): the tables with which the kernels sample a map (their layout
// and density: kernels/lights/environment.h). Reading one: src/image/environment_image.cpp.
#include <selmlt/image.h>
#include <selmlt/scene.h>

#include <cmath>

namespace selmlt {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Appends the normalised running sums of w (w.size() + 1 values, 0 first, 1 last); a
// row of zeros gets a uniform cdf (it is never drawn: its row weight is 0).
void AppendCdf(const std::vector<double>& w, std::vector<float>* out) {
  double total = 0;
  for (double x : w) total += x;
  double acc = 0;
  out->push_back(0.f);
  for (size_t i = 0; i < w.size(); ++i) {
    acc += total > 0 ? w[i] : 1.0;
    out->push_back(i + 1 == w.size() ? 1.f : float(acc / (total > 0 ? total : double(w.size()))));
  }
}
}  // namespace

void AddEnvironmentMap(Scene& scene, const EnvImage& image, float strength, float rotate_deg, const std::string& what) {
  const int W = image.width, H = image.height;
  if (W <= 0 || H <= 0 || image.rgb.size() != size_t(W) * H * 3)
    throw SceneError("environment map " + what + ": inconsistent image");
  if (!(strength >= 0) || !std::isfinite(strength))
    throw SceneError("environment map " + what + ": strength must be finite and >= 0");
  if (!std::isfinite(rotate_deg)) throw SceneError("environment map " + what + ": the turn must be finite");
  std::vector<float>& m = scene.env_map;
  m.assign(image.rgb.begin(), image.rgb.end());
  for (size_t i = 0; i < m.size(); ++i) {
    m[i] *= strength;
    if (!std::isfinite(m[i]))
      throw SceneError("environment map " + what + ": strength " + std::to_string(strength) + " makes texel (" +
                       std::to_string(i / 3 % size_t(W)) + ", " + std::to_string(i / 3 / size_t(W)) + ") infinite");
  }
  // Row and column weights: luminance x sin(theta) at the texel centres (the map's
  // solid angle per texel is 2 pi^2 sin(theta) / (W H)); the mean radiance for the
  // light's power is the same sum over the sphere's 4 pi.
  std::vector<double> row_w(size_t(H), 0.0);
  std::vector<std::vector<double>> col_w(static_cast<size_t>(H), std::vector<double>(static_cast<size_t>(W)));
  double mean[3] = {0, 0, 0}, solid = 0;
  for (int y = 0; y < H; ++y) {
    const double s = std::sin(kPi * (y + 0.5) / H);
    for (int x = 0; x < W; ++x) {
      const float* t = &m[(size_t(y) * W + x) * 3];
      col_w[size_t(y)][size_t(x)] = RgbLuminance(t) * s;
      row_w[size_t(y)] += col_w[size_t(y)][size_t(x)];
      for (int c = 0; c < 3; ++c) mean[c] += t[c] * s;
    }
    solid += s * W;
  }
  double total = 0;
  for (double w : row_w) total += w;
  if (!(total > 0)) throw SceneError("environment map " + what + ": black (no texel sends light)");
  AppendCdf(row_w, &m);
  for (int y = 0; y < H; ++y) AppendCdf(col_w[size_t(y)], &m);

  Light l{};
  l.type = SL_LIGHT_ENVIRONMENT;
  l.triangle = -1;
  l.radiance = {float(mean[0] / solid), float(mean[1] / solid), float(mean[2] / solid), 0.f};
  // One environment: a map takes the place of --env-white's (in place: triangles refer
  // to lights by index).
  bool replaced = false;
  for (Light& other : scene.lights)
    if (other.type == SL_LIGHT_ENVIRONMENT && !replaced) other = l, replaced = true;
  if (!replaced) scene.lights.push_back(l);
  scene.globals.env_width = W;
  scene.globals.env_height = H;
  const double a = rotate_deg * kPi / 180.0;
  scene.globals.env_rot_cos = float(std::cos(a));
  scene.globals.env_rot_sin = float(std::sin(a));
  scene.features |= kFeatureEnvironment | kFeatureEnvMap;
}

}  // namespace selmlt
