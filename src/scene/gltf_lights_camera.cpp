// The glTF loader's lights and camera (gltf_loader_internal.h): emissive triangles and
// KHR_lights_punctual lights as the renderer's light list, and the camera the file names
// (or a default one framing the scene).
#include "gltf_loader_internal.h"

namespace selmlt::gltf {

// ---- lights -----------------------------------------------------------------------------

void Loader::BuildLights() {
  int black_textured = 0;
  for (size_t t = 0; t < scene_.triangles.size(); ++t) {
    TriangleInfo& info = scene_.triangle_info[t];
    const Material& m = scene_.materials[size_t(info.material)];
    double lum = RgbLuminance(m.emission.x, m.emission.y, m.emission.z);
    if (!(lum > 0)) continue;
    double scale = 1;
    if (m.tex[SL_TEX_EMISSIVE].texture >= 0) {
      scale = EmissiveTextureMean(m.tex[SL_TEX_EMISSIVE].texture);
      if (!(scale > 0)) {
        ++black_textured;
        continue;
      }
    }
    Light l{};
    l.type = SL_LIGHT_TRIANGLE;
    l.triangle = sl_int(t);
    l.two_sided = (m.flags & SL_MAT_DOUBLE_SIDED) ? 1 : 0;
    l.radiance = {m.emission.x, m.emission.y, m.emission.z, 0};
    l.area = info.area;
    l.power = float(lum * info.area * kPi * (l.two_sided ? 2 : 1) * scale);
    info.light = sl_int(scene_.lights.size());
    scene_.lights.push_back(l);
  }
  if (black_textured)
    Warn(std::to_string(black_textured) +
         " emissive triangle(s) have an all-black emissive texture: not lights");

  for (const Instance& inst : light_instances_) {
    const tinygltf::Node& node = model_.nodes[size_t(inst.node)];
    const tinygltf::Value* ext = FindExt(node.extensions, "KHR_lights_punctual");
    int li = ToIndex(Number(ext, "light", -1));
    if (li < 0 || size_t(li) >= model_.lights.size())
      Fail("node " + std::to_string(inst.node) + " refers to light " + std::to_string(li) +
           " which does not exist");
    const tinygltf::Light& src = model_.lights[size_t(li)];
    double c[3] = {1, 1, 1};
    for (size_t k = 0; k < 3 && k < src.color.size(); ++k)
      c[k] = Clamp(src.color[k], 0, kMaxRadiance, light_clamped_);
    const double I = Clamp(src.intensity, 0, kMaxRadiance, light_clamped_);
    Light l{};
    l.triangle = -1;
    l.radiance = {Clamp(c[0] * I, 0, kMaxRadiance, light_clamped_),
                  Clamp(c[1] * I, 0, kMaxRadiance, light_clamped_),
                  Clamp(c[2] * I, 0, kMaxRadiance, light_clamped_), 0};
    V3 p = TransformPoint(inst.world, {0, 0, 0});
    V3 d = Normalize(TransformVector(inst.world, {0, 0, -1}));
    l.position = {float(p.x), float(p.y), float(p.z), 1};
    l.direction = {float(d.x), float(d.y), float(d.z), 0};
    if (src.type == "point") {
      l.type = SL_LIGHT_POINT;
    } else if (src.type == "spot") {
      l.type = SL_LIGHT_SPOT;
      // Clamp maps NaN to the lower end; 0 < outer <= pi/2, 0 <= inner <= outer.
      const double outer = Clamp(src.spot.outerConeAngle, 1e-6, kPi / 2, light_clamped_);
      const double inner = Clamp(src.spot.innerConeAngle, 0.0, outer, light_clamped_);
      l.cos_inner = float(std::cos(inner));
      l.cos_outer = float(std::cos(outer));
    } else if (src.type == "directional") {
      l.type = SL_LIGHT_DIRECTIONAL;
    } else {
      Fail("light " + std::to_string(li) + " has unknown type '" + src.type + "'");
    }
    if ((l.type != SL_LIGHT_POINT) && Length(d) == 0)
      Fail("light " + std::to_string(li) + " on node " + std::to_string(inst.node) +
           " has no direction (singular transform)");
    if (RgbLuminance(l.radiance.x, l.radiance.y, l.radiance.z) <= 0) continue;
    scene_.lights.push_back(l);
  }
  if (light_clamped_)
    Warn("clamped " + std::to_string(light_clamped_) +
         " out-of-range light value(s) (negative, NaN or huge colours and intensities, spot "
         "cone angles outside 0 <= inner <= outer <= pi/2)");

  if (options_.env_white) {
    Light l{};
    l.type = SL_LIGHT_ENVIRONMENT;
    l.triangle = -1;
    l.radiance = {1, 1, 1, 0};
    scene_.lights.push_back(l);
  }
  if (options_.env_map)
    AddEnvironmentMap(scene_, *options_.env_map, options_.env_strength, options_.env_rotate, options_.env_name);
  if (scene_.lights.empty())
    Fail("no emitter (no emissive material and no KHR_lights_punctual light); pass --env FILE or "
         "--env-white to light it with an environment");
  FinalizeLights(scene_);
}

// ---- camera -----------------------------------------------------------------------------

void Loader::BuildCamera() {
  Camera& cam = scene_.camera;
  const int want = options_.camera;
  const int ncams = int(camera_instances_.size());
  if (want < 0 || (want >= ncams && !(ncams == 0 && want == 0)))
    Fail("camera " + std::to_string(want) + " requested but the scene has " +
         std::to_string(ncams) + " camera(s)");
  double aspect = 1, yfov = 40.0 * kPi / 180.0;
  bool use_default = ncams == 0;
  if (ncams > 0) {
    const Instance& inst = camera_instances_[size_t(want)];
    const int ci = model_.nodes[size_t(inst.node)].camera;
    const tinygltf::Camera& src = model_.cameras[size_t(ci)];
    if (src.type == "orthographic") {
      Warn("camera " + std::to_string(ci) +
           " is orthographic (not supported): framing the scene's bounds from +Z (yfov 40 deg)");
      use_default = true;
    } else {
      yfov = src.perspective.yfov;
      if (!(yfov > 0) || !(yfov < kPi)) Fail("camera " + std::to_string(ci) + " has invalid yfov");
      if (src.perspective.aspectRatio > 0 && std::isfinite(src.perspective.aspectRatio))
        aspect = src.perspective.aspectRatio;
      V3 pos = TransformPoint(inst.world, {0, 0, 0});
      V3 fwd = Normalize(TransformVector(inst.world, {0, 0, -1}));
      V3 up0 = TransformVector(inst.world, {0, 1, 0});
      V3 up = Normalize(up0 - fwd * Dot(fwd, up0));
      if (Length(fwd) == 0 || Length(up) == 0)
        Fail("camera " + std::to_string(ci) + " has a singular transform");
      V3 right = Normalize(Cross(fwd, up));
      if (Det3(inst.world) < 0) right = right * -1.0;
      cam.position = {float(pos.x), float(pos.y), float(pos.z), 1};
      cam.forward = {float(fwd.x), float(fwd.y), float(fwd.z), 0};
      cam.up = {float(up.x), float(up.y), float(up.z), 0};
      cam.right = {float(right.x), float(right.y), float(right.z), 0};
    }
  }
  if (use_default) {
    if (ncams == 0) Warn("no camera: framing the scene's bounds from +Z (yfov 40 deg)");
    scene_.default_camera = true;
    const SceneGlobals& g = scene_.globals;
    double r = std::max(double(g.scene_radius), 1e-6);
    double d = 1.1 * r / std::sin(20.0 * kPi / 180.0);
    cam.position = {g.scene_center.x, g.scene_center.y, float(g.scene_center.z + d), 1};
    cam.forward = {0, 0, -1, 0};
    cam.up = {0, 1, 0, 0};
    cam.right = {1, 0, 0, 0};
    yfov = 40.0 * kPi / 180.0;
    aspect = 1;
  }
  // In double, so that an absurd aspect ratio is refused rather than overflowing an int.
  double w = options_.width, h = options_.height;
  if (w > 0 && h > 0) {
  } else if (w > 0) {
    h = std::max(1.0, std::round(w / aspect));
  } else if (h > 0) {
    w = std::max(1.0, std::round(h * aspect));
  } else {
    w = 512;
    h = std::max(1.0, std::round(512 / aspect));
  }
  constexpr double kMaxImageSize = 16384;
  if (!(w <= kMaxImageSize && h <= kMaxImageSize))
    Fail("the camera's aspect ratio " + NumText(aspect) + " gives a " + NumText(w) + "x" +
         NumText(h) +
         " image (over the 16384 limit); pass --width and --height");
  cam.width = int(w);
  cam.height = int(h);
  cam.tan_half_y = float(std::tan(0.5 * yfov));
  cam.tan_half_x = float(cam.tan_half_y * double(w) / double(h));
}


}  // namespace selmlt::gltf
