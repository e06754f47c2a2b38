// Scene helpers that do not depend on the file format: feature names and kernel build
// options, and the light-selection setup shared by the loader and by hand-built scenes.
#include <selmlt/image.h>
#include <selmlt/scene.h>

#include <algorithm>
#include <cmath>

namespace selmlt {

namespace {

struct FeatureName {
  unsigned bit;
  const char* name;
  const char* define;
};

const FeatureName kFeatures[] = {
    {kFeatureTextures, "textures", "-DSL_FEATURE_TEXTURES"},
    {kFeatureNormalMaps, "normal_maps", "-DSL_FEATURE_NORMAL_MAPS"},
    {kFeatureTransmission, "transmission", "-DSL_FEATURE_TRANSMISSION"},
    {kFeatureVolume, "volume", "-DSL_FEATURE_VOLUME"},
    {kFeatureClearcoat, "clearcoat", "-DSL_FEATURE_CLEARCOAT"},
    {kFeaturePunctualLights, "punctual_lights", "-DSL_FEATURE_PUNCTUAL_LIGHTS"},
    {kFeatureAlphaMask, "alpha_mask", "-DSL_FEATURE_ALPHA_MASK"},
    {kFeatureEnvironment, "environment", "-DSL_FEATURE_ENVIRONMENT"},
    {kFeatureSpecular, "specular", "-DSL_FEATURE_SPECULAR"},
    {kFeatureMetal, "metal", "-DSL_FEATURE_METAL"},
    {kFeatureThinShades, "thin_shades", "-DSL_FEATURE_THIN_SHADES"},
    {kFeatureEnvMap, "environment_map", "-DSL_FEATURE_ENV_MAP"},
    {kFeatureAnisotropy, "anisotropy", "-DSL_FEATURE_ANISOTROPY"},
    {kFeatureSheen, "sheen", "-DSL_FEATURE_SHEEN"},
    {kFeatureDispersion, "dispersion", "-DSL_FEATURE_DISPERSION"},
};

constexpr double kPi = 3.14159265358979323846;

}  // namespace

std::string FeatureNames(unsigned features) {
  std::string out;
  for (const auto& f : kFeatures) {
    if (!(features & f.bit)) continue;
    if (!out.empty()) out += ' ';
    out += f.name;
  }
  return out.empty() ? "none" : out;
}

bool EveryMaterialLambertian(const Scene& scene) {
  for (const Material& m : scene.materials) {
    // Textures scale these factors, so zero factors stay zero at every texel.
    const bool sheen = m.sheen.x > 0 || m.sheen.y > 0 || m.sheen.z > 0;
    if (m.metallic != 0 || m.transmission != 0 || m.clearcoat != 0 || sheen || m.specular.w != 0 ||
        (m.flags & SL_MAT_VOLUME))
      return false;
  }
  return true;
}

std::string KernelDefines(const Scene& scene) {
  std::string out = FeatureDefines(scene.features);
  if (EveryMaterialLambertian(scene)) out += out.empty() ? "-DSL_LAMBERTIAN_ONLY" : " -DSL_LAMBERTIAN_ONLY";
  return out;
}

std::string FeatureDefines(unsigned features) {
  std::string out;
  for (const auto& f : kFeatures) {
    if (!(features & f.bit)) continue;
    if (!out.empty()) out += ' ';
    out += f.define;
  }
  return out;
}

void FinalizeLights(Scene& scene) {
  SceneGlobals& g = scene.globals;
  // Bounding sphere of the bounds box and the ray offset scaled to the scene.
  double center[3], half2 = 0, maxabs = 0;
  for (int k = 0; k < 3; ++k) {
    double lo = scene.bounds_min[k], hi = scene.bounds_max[k];
    if (!(hi >= lo)) lo = hi = 0;
    center[k] = 0.5 * (lo + hi);
    half2 += 0.25 * (hi - lo) * (hi - lo);
    maxabs = std::max({maxabs, std::fabs(lo), std::fabs(hi)});
  }
  const double radius = std::sqrt(half2);
  g.scene_center = {float(center[0]), float(center[1]), float(center[2]), 0.f};
  g.scene_radius = float(radius);
  // The offset must be well above the scene's scale of detail (1e-4 of its size) and above
  // the float rounding of positions where the scene lies: a hit point far from the
  // origin is off by an ulp or two of its coordinates (2 ulps: 2 x 2^-23 |x|). Scaling by
  // |x| itself (as before) made it 10 m for a 1 m room at 1e5 from the origin, and every
  // ray after the first hit started outside the room (tests/stress: FarFromOrigin).
  g.ray_epsilon = float(std::max(1e-4 * std::max(1e-3, radius), 2.0 * std::ldexp(maxabs, -23)));
  g.num_triangles = sl_int(scene.triangles.size());
  g.num_materials = sl_int(scene.materials.size());

  // Powers: analytic lights from their definition and the scene radius; a triangle light
  // keeps the power the loader gave it (which accounts for emissive textures) unless
  // none was set.
  const double r2 = radius * radius;
  double total = 0;
  g.env_light = -1;
  g.env_radiance = {0, 0, 0, 0};
  for (size_t i = 0; i < scene.lights.size(); ++i) {
    Light& l = scene.lights[i];
    const double lum = std::max(0.0, RgbLuminance(l.radiance.x, l.radiance.y, l.radiance.z));
    switch (l.type) {
      case SL_LIGHT_TRIANGLE:
        if (!(l.power > 0)) l.power = float(lum * l.area * kPi * (l.two_sided ? 2 : 1));
        break;
      case SL_LIGHT_POINT:
        l.power = float(4 * kPi * lum);
        break;
      case SL_LIGHT_SPOT:
        l.power = float(2 * kPi * (1 - 0.5 * (double(l.cos_inner) + l.cos_outer)) * lum);
        break;
      case SL_LIGHT_DIRECTIONAL:
        l.power = float(kPi * r2 * lum);
        break;
      case SL_LIGHT_ENVIRONMENT:
        l.power = float(4 * kPi * kPi * r2 * lum);
        if (g.env_light < 0) {
          g.env_light = sl_int(i);
          g.env_radiance = {l.radiance.x, l.radiance.y, l.radiance.z, 0.f};
        }
        break;
      default:
        break;
    }
    if (!std::isfinite(l.power) || l.power < 0) l.power = 0;
    total += l.power;
  }
  const size_t n = scene.lights.size();
  for (auto& l : scene.lights)
    l.pdf_select = total > 0 ? float(l.power / total) : float(1.0 / double(n));
  g.num_lights = sl_int(n);
}

}  // namespace selmlt
