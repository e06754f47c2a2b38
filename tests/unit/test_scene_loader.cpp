// glTF loader: the shared third-party scenes load with the expected counts, materials,
// features, lights and cameras. Hand-written files: test_loader_files.cpp; malformed and
// repairable inputs: test_loader_malformed.cpp; geometry edge cases: test_loader_geometry.cpp.
#include <selmlt/scene.h>

#include "loader_test_support.h"
#include "scene/scene_memory.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace selmlt {
namespace {

// ---- shared scenes ---------------------------------------------------------------------

struct SharedCase {
  const char* file;
  bool env_white;
  size_t triangles;
  size_t materials;
  unsigned features_required;  // must be set
  unsigned features_absent;    // must not be set
  bool default_camera;
};

void CheckShared(const SharedCase& c) {
  SCOPED_TRACE(c.file);
  LoadOptions opt;
  opt.env_white = c.env_white;
  Scene s = LoadScene(Scenes() + c.file, opt);
  // Triangle counts of shared/scenes/README.md, exactly: none of these files has a
  // degenerate or non-finite triangle, so nothing is dropped.
  EXPECT_EQ(s.triangles.size(), c.triangles) << AllWarnings(s);
  EXPECT_FALSE(HasWarning(s, "dropped")) << AllWarnings(s);
  EXPECT_EQ(s.triangle_info.size(), s.triangles.size());
  EXPECT_EQ(s.materials.size(), c.materials);
  EXPECT_EQ(s.material_names.size(), s.materials.size());
  EXPECT_EQ((s.features & c.features_required), c.features_required)
      << "features: " << FeatureNames(s.features);
  EXPECT_EQ((s.features & c.features_absent), 0u) << "features: " << FeatureNames(s.features);
  EXPECT_EQ(s.default_camera, c.default_camera);
  if (c.default_camera)
    EXPECT_TRUE(HasWarning(s, "no camera: framing the scene's bounds from +Z (yfov 40 deg)"));
  EXPECT_EQ(bool(s.features & kFeatureEnvironment), c.env_white);

  // Consistency of the flat arrays.
  EXPECT_EQ(s.globals.num_triangles, sl_int(s.triangles.size()));
  EXPECT_EQ(s.globals.num_materials, sl_int(s.materials.size()));
  EXPECT_EQ(s.globals.num_lights, sl_int(s.lights.size()));
  EXPECT_GT(s.globals.scene_radius, 0.f);
  EXPECT_GT(s.globals.ray_epsilon, 0.f);
  EXPECT_EQ(s.globals.rr_depth, 3);
  EXPECT_EQ(s.globals.max_depth, 64);
  double pdf_sum = 0;
  for (const Light& l : s.lights) pdf_sum += l.pdf_select;
  EXPECT_NEAR(pdf_sum, 1.0, 1e-4);
  for (size_t t = 0; t < s.triangles.size(); ++t) {
    const TriangleInfo& ti = s.triangle_info[t];
    ASSERT_GE(ti.material, 0);
    ASSERT_LT(ti.material, sl_int(s.materials.size()));
    ASSERT_GE(ti.object, 0);
    ASSERT_LT(ti.object, sl_int(s.objects.size()));
    for (int k = 0; k < 3; ++k) {
      ASSERT_GE(ti.v[k], 0);
      ASSERT_LT(ti.v[k], sl_int(s.vertices.size()));
    }
    ASSERT_GT(ti.area, 0.f);
    if (ti.light >= 0) {
      ASSERT_LT(ti.light, sl_int(s.lights.size()));
      ASSERT_EQ(s.lights[size_t(ti.light)].type, SL_LIGHT_TRIANGLE);
      ASSERT_EQ(s.lights[size_t(ti.light)].triangle, sl_int(t));
    }
  }
  for (const TextureInfo& ti : s.textures) {
    ASSERT_GT(ti.width, 0);
    ASSERT_GT(ti.height, 0);
    ASSERT_LE(size_t(ti.offset) + size_t(ti.width) * size_t(ti.height), s.texels.size());
  }
  for (int k = 0; k < 3; ++k) EXPECT_LE(s.bounds_min[k], s.bounds_max[k]);
  EXPECT_GT(s.camera.width, 0);
  EXPECT_GT(s.camera.height, 0);
}

constexpr unsigned kTex = kFeatureTextures, kNrm = kFeatureNormalMaps,
                   kTr = kFeatureTransmission, kVol = kFeatureVolume, kCc = kFeatureClearcoat,
                   kPunct = kFeaturePunctualLights, kMask = kFeatureAlphaMask,
                   kSpec = kFeatureSpecular, kMetal = kFeatureMetal, kThin = kFeatureThinShades;

TEST(SceneLoader, SharedCornellBoxMeasured) {
  CheckShared({"conv-cornell-box-measured/cornell-box.gltf", false, 32, 4, kSpec,
               kTex | kTr | kMetal | kPunct, false});
}
// The glass sphere is a thick dielectric (KHR_materials_volume thicknessFactor 1) without
// attenuation: not thin-walled (so no "thin_shades"), but without absorption, so no SL_MAT_VOLUME and no
// "volume" feature (that feature means Beer-Lambert absorption, SL_MAT_VOLUME).
TEST(SceneLoader, SharedCornellBoxSphere) {
  CheckShared({"conv-CornellBox-Sphere/CornellBox-Sphere.gltf", false, 2188, 8,
               kTr | kMetal | kSpec, kTex | kVol | kThin, false});
}
TEST(SceneLoader, SharedVeachMis) {
  CheckShared({"conv-veach-mis/veach-mis.gltf", false, 11052, 10, kCc | kSpec, kTex, false});
}
TEST(SceneLoader, SharedCornellBoxHwrt) {
  CheckShared({"cornell_box_hwrt/cornell_box.glb", false, 32, 8, kSpec, kTex, true});
}
TEST(SceneLoader, SharedEmissiveStrengthTest) {
  CheckShared({"EmissiveStrengthTest/EmissiveStrengthTest.glb", false, 90, 6, kTex, kTr, true});
}
TEST(SceneLoader, SharedTransmissionRoughnessTest) {
  CheckShared({"TransmissionRoughnessTest/TransmissionRoughnessTest.glb", true, 77792, 9,
               kTr | kTex, kPunct, true});
}
TEST(SceneLoader, SharedAttenuationTest) {
  CheckShared({"AttenuationTest/AttenuationTest.glb", true, 292, 18, kTr | kVol, kPunct, true});
}
TEST(SceneLoader, SharedTransmissionTest) {
  // Smooth transmission without KHR_materials_volume: thin walls PT's shadow rays cross.
  CheckShared({"TransmissionTest/TransmissionTest.glb", false, 128775, 14, kTr | kTex | kMask | kThin,
               kPunct, false});
}
TEST(SceneLoader, SharedLightsPunctualLamp) {
  // The paper shade is thin but rough (roughness factor 1, textured): no thin_shades.
  CheckShared({"LightsPunctualLamp/LightsPunctualLamp.gltf", false, 6000, 3,
               kPunct | kTex | kNrm | kTr, kThin, true});
}
TEST(SceneLoader, SharedGlassVaseFlowers) {
  CheckShared({"GlassVaseFlowers/GlassVaseFlowers.glb", true, 14036, 3,
               kTr | kTex | kNrm | kMask, kPunct, true});
}

TEST(SceneLoader, CornellBoxLightAndCamera) {
  Scene s = LoadScene(Scenes() + "conv-cornell-box-measured/cornell-box.gltf", {});
  // One quad light: two emissive triangles, one-sided, radiance 20.
  ASSERT_EQ(s.lights.size(), 2u);
  for (const Light& l : s.lights) {
    EXPECT_EQ(l.type, SL_LIGHT_TRIANGLE);
    EXPECT_EQ(l.two_sided, 0);
    EXPECT_FLOAT_EQ(l.radiance.x, 20.f);
    EXPECT_FLOAT_EQ(l.radiance.y, 20.f);
    EXPECT_FLOAT_EQ(l.radiance.z, 20.f);
    EXPECT_NEAR(l.pdf_select, 0.5, 1e-6);
    EXPECT_NEAR(l.power, 20.0 * l.area * M_PI, 1e-5);
  }
  EXPECT_NEAR(s.lights[0].area + s.lights[1].area, 0.130 * 0.105, 1e-5);
  EXPECT_EQ(s.globals.env_light, -1);
  EXPECT_EQ(s.globals.env_radiance.x, 0.f);
  // Walls are Lambertian: specularFactor 0 still counts as the "specular" feature.
  EXPECT_TRUE(s.features & kFeatureSpecular);
  int white = FindMaterial(s, "anon_diffuse_41");
  ASSERT_GE(white, 0);
  EXPECT_FLOAT_EQ(s.materials[size_t(white)].specular.w, 0.f);
  EXPECT_FLOAT_EQ(s.materials[size_t(white)].base_color.x, 0.73f);

  const Camera& c = s.camera;
  EXPECT_FALSE(s.default_camera);
  EXPECT_NEAR(c.position.x, 0.278, 1e-6);
  EXPECT_NEAR(c.position.y, 0.273, 1e-6);
  EXPECT_NEAR(c.position.z, -0.8, 1e-6);
  EXPECT_NEAR(c.forward.x, 0, 1e-6);
  EXPECT_NEAR(c.forward.y, 0, 1e-6);
  EXPECT_NEAR(c.forward.z, 1, 1e-6);
  EXPECT_NEAR(c.up.y, 1, 1e-6);
  // Right-handed box seen from the front: +X world is on the image's left.
  EXPECT_NEAR(c.right.x, -1, 1e-6);
  EXPECT_EQ(c.width, 512);
  EXPECT_EQ(c.height, 512);
  EXPECT_NEAR(c.tan_half_x, c.tan_half_y, 1e-6);
  EXPECT_TRUE(s.unsupported_extensions.empty());
}

TEST(SceneLoader, CornellBoxSphereMaterials) {
  Scene s = LoadScene(Scenes() + "conv-CornellBox-Sphere/CornellBox-Sphere.gltf", {});
  int glass = FindMaterial(s, "rightSphere"), mirror = FindMaterial(s, "leftSphere");
  ASSERT_GE(glass, 0);
  ASSERT_GE(mirror, 0);
  const Material& g = s.materials[size_t(glass)];
  EXPECT_FLOAT_EQ(g.transmission, 1.f);
  EXPECT_FLOAT_EQ(g.ior, 2.5f);
  EXPECT_FALSE(g.flags & SL_MAT_THIN_WALLED);  // has KHR_materials_volume thickness
  EXPECT_FALSE(g.flags & SL_MAT_VOLUME);       // but no attenuation
  EXPECT_FLOAT_EQ(s.materials[size_t(mirror)].metallic, 1.f);
  EXPECT_TRUE(s.materials[size_t(mirror)].flags & SL_MAT_DOUBLE_SIDED);
}

TEST(SceneLoader, AttenuationVolumes) {
  LoadOptions opt;
  opt.env_white = true;
  Scene s = LoadScene(Scenes() + "AttenuationTest/AttenuationTest.glb", opt);
  int volumes = 0;
  for (const Material& m : s.materials)
    if (m.flags & SL_MAT_VOLUME) {
      ++volumes;
      EXPECT_FALSE(m.flags & SL_MAT_THIN_WALLED);
      EXPECT_GT(m.transmission, 0.f);
      EXPECT_GT(m.sigma_a.x + m.sigma_a.y + m.sigma_a.z, 0.f);
    }
  EXPECT_GT(volumes, 0);
  // The environment light.
  ASSERT_GE(s.globals.env_light, 0);
  const Light& env = s.lights[size_t(s.globals.env_light)];
  EXPECT_EQ(env.type, SL_LIGHT_ENVIRONMENT);
  EXPECT_FLOAT_EQ(s.globals.env_radiance.x, 1.f);
  const double r = s.globals.scene_radius;
  EXPECT_NEAR(env.power, 4 * M_PI * M_PI * r * r, 1e-3 * env.power);
}

TEST(SceneLoader, NoEmitterSceneNeedsEnvWhite) {
  const std::string path = Scenes() + "GlassVaseFlowers/GlassVaseFlowers.glb";
  try {
    LoadScene(path, {});
    FAIL() << "expected a SceneError";
  } catch (const SceneError& e) {
    std::string m = e.what();
    EXPECT_EQ(m.rfind(path + ": no emitter", 0), 0u) << m;
    EXPECT_NE(m.find("--env-white"), std::string::npos) << m;
  }
}

TEST(SceneLoader, EmissiveStrength) {
  Scene s = LoadScene(Scenes() + "EmissiveStrengthTest/EmissiveStrengthTest.glb", {});
  // Five cubes of emissive (0.1, 0.5, 0.9) with strengths 1, 2, 4, 8, 16.
  std::vector<float> greens;
  for (const Material& m : s.materials)
    if (m.emission.y > 0) greens.push_back(m.emission.y);
  std::sort(greens.begin(), greens.end());
  ASSERT_EQ(greens.size(), 5u);
  for (size_t i = 0; i < 5; ++i) EXPECT_NEAR(greens[i], 0.5 * (1 << i), 1e-5);
  // Selection by power: a cube 16x brighter is picked 16x as often per unit area.
  float pmin = 1, pmax = 0;
  for (const Light& l : s.lights) {
    pmin = std::min(pmin, l.pdf_select / l.area);
    pmax = std::max(pmax, l.pdf_select / l.area);
  }
  EXPECT_NEAR(pmax / pmin, 16.0, 1e-3);
}

TEST(SceneLoader, PunctualLampTexturesAndLights) {
  Scene s = LoadScene(Scenes() + "LightsPunctualLamp/LightsPunctualLamp.gltf", {});
  int points = 0;
  for (const Light& l : s.lights)
    if (l.type == SL_LIGHT_POINT) {
      ++points;
      EXPECT_NEAR(l.power, 4 * M_PI * (0.2126 * l.radiance.x + 0.7152 * l.radiance.y +
                                       0.0722 * l.radiance.z),
                  1e-3 * l.power);
    }
  EXPECT_EQ(points, 5);
  // Colour spaces: base colour and emissive sRGB, normal maps linear; sampler clamps.
  bool saw_normal = false, saw_base = false;
  for (const Material& m : s.materials) {
    int b = m.tex[SL_TEX_BASE_COLOR].texture, n = m.tex[SL_TEX_NORMAL].texture;
    if (b >= 0) {
      saw_base = true;
      EXPECT_TRUE(s.textures[size_t(b)].flags & SL_TEXF_SRGB);
      EXPECT_TRUE(s.textures[size_t(b)].flags & SL_TEXF_CLAMP_U);
      EXPECT_TRUE(s.textures[size_t(b)].flags & SL_TEXF_CLAMP_V);
    }
    if (n >= 0) {
      saw_normal = true;
      EXPECT_FALSE(s.textures[size_t(n)].flags & SL_TEXF_SRGB);
    }
  }
  EXPECT_TRUE(saw_base);
  EXPECT_TRUE(saw_normal);
  // Normal-mapped triangles have tangents (from the file or generated).
  for (const TriangleInfo& ti : s.triangle_info)
    if (s.materials[size_t(ti.material)].tex[SL_TEX_NORMAL].texture >= 0 &&
        (ti.flags & SL_TRI_HAS_UV0))
      ASSERT_TRUE(ti.flags & SL_TRI_HAS_TANGENTS);
  EXPECT_TRUE(HasWarning(s, "BLEND"));
}

TEST(SceneLoader, DefaultCameraFramesBounds) {
  Scene s = LoadScene(Scenes() + "cornell_box_hwrt/cornell_box.glb", {});
  EXPECT_TRUE(s.default_camera);
  const double r = s.globals.scene_radius;
  const double d = 1.1 * r / std::sin(20.0 * M_PI / 180.0);
  EXPECT_NEAR(s.camera.position.x, s.globals.scene_center.x, 1e-5);
  EXPECT_NEAR(s.camera.position.z, s.globals.scene_center.z + d, 1e-4);
  EXPECT_FLOAT_EQ(s.camera.forward.z, -1.f);
  EXPECT_NEAR(s.camera.tan_half_y, std::tan(20.0 * M_PI / 180.0), 1e-6);
  EXPECT_EQ(s.camera.width, 512);
  EXPECT_EQ(s.camera.height, 512);
}

TEST(SceneLoader, CameraImageSizeFromAspect) {
  const std::string path = Scenes() + "conv-veach-mis/veach-mis.gltf";  // aspect 4:3
  Scene a = LoadScene(path, {});
  EXPECT_EQ(a.camera.width, 512);
  EXPECT_EQ(a.camera.height, 384);
  LoadOptions o;
  o.width = 800;
  Scene b = LoadScene(path, o);
  EXPECT_EQ(b.camera.height, 600);
  o.width = 0;
  o.height = 300;
  Scene c = LoadScene(path, o);
  EXPECT_EQ(c.camera.width, 400);
  EXPECT_NEAR(c.camera.tan_half_x / c.camera.tan_half_y, 4.0 / 3.0, 1e-5);
  o.camera = 1;
  try {
    LoadScene(path, o);
    FAIL() << "camera 1 should not exist";
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": ", 0), 0u) << e.what();
  }
}

// ---- features --------------------------------------------------------------------------

TEST(SceneLoader, FeatureNamesAndDefines) {
  EXPECT_EQ(FeatureNames(0), "none");
  EXPECT_EQ(FeatureDefines(0), "");
  EXPECT_EQ(FeatureNames(kFeatureTextures | kFeatureMetal), "textures metal");
  EXPECT_EQ(FeatureDefines(kFeatureVolume | kFeatureEnvironment),
            "-DSL_FEATURE_VOLUME -DSL_FEATURE_ENVIRONMENT");
  EXPECT_EQ(FeatureNames(0x3ff),
            "textures normal_maps transmission volume clearcoat punctual_lights alpha_mask "
            "environment specular metal");
  EXPECT_EQ(FeatureDefines(0x3ff),
            "-DSL_FEATURE_TEXTURES -DSL_FEATURE_NORMAL_MAPS -DSL_FEATURE_TRANSMISSION "
            "-DSL_FEATURE_VOLUME -DSL_FEATURE_CLEARCOAT -DSL_FEATURE_PUNCTUAL_LIGHTS "
            "-DSL_FEATURE_ALPHA_MASK -DSL_FEATURE_ENVIRONMENT -DSL_FEATURE_SPECULAR "
            "-DSL_FEATURE_METAL");
}

// The Lambertian-only kernels (kernels/bsdf/bsdf.h) only where no material has a lobe
// beyond base / pi: each of metal, glass, coat, sheen and a specular layer rules them out.
TEST(SceneLoader, LambertianOnlyWhereEveryMaterialIsLambertian) {
  Scene s;
  Material diffuse{};
  diffuse.base_color = sl_float4{0.5f, 0.5f, 0.5f, 1.0f};
  diffuse.roughness = 0.4f;  // no lobe of the Lambertian model depends on it
  diffuse.ior = 1.5f;
  diffuse.specular = sl_float4{1.0f, 1.0f, 1.0f, 0.0f};  // specularFactor 0
  s.materials = {diffuse, diffuse};
  s.features = kFeatureSpecular;
  EXPECT_TRUE(EveryMaterialLambertian(s));
  EXPECT_EQ(KernelDefines(s), "-DSL_FEATURE_SPECULAR -DSL_LAMBERTIAN_ONLY");
  for (int k = 0; k < 6; ++k) {
    Material m = diffuse;
    if (k == 0) m.metallic = 0.1f;
    if (k == 1) m.transmission = 1.0f;
    if (k == 2) m.clearcoat = 0.5f;
    if (k == 3) m.sheen = sl_float4{0.0f, 0.2f, 0.0f, 0.5f};
    if (k == 4) m.specular.w = 1.0f;  // the glTF default: a dielectric layer over the base
    if (k == 5) m.flags |= SL_MAT_VOLUME;
    s.materials = {diffuse, m};
    EXPECT_FALSE(EveryMaterialLambertian(s)) << k;
    EXPECT_EQ(KernelDefines(s), "-DSL_FEATURE_SPECULAR") << k;
  }
}

TEST(SceneLoader, FinalizeLightsByPower) {
  Scene s;
  s.bounds_min[0] = s.bounds_min[1] = s.bounds_min[2] = -1;
  s.bounds_max[0] = s.bounds_max[1] = s.bounds_max[2] = 1;
  Light a{}, b{};
  a.type = b.type = SL_LIGHT_POINT;
  a.radiance = {1, 1, 1, 0};
  b.radiance = {3, 3, 3, 0};
  s.lights = {a, b};
  FinalizeLights(s);
  EXPECT_NEAR(s.lights[0].pdf_select, 0.25, 1e-6);
  EXPECT_NEAR(s.lights[1].pdf_select, 0.75, 1e-6);
  EXPECT_EQ(s.globals.num_lights, 2);
  EXPECT_EQ(s.globals.env_light, -1);
  EXPECT_NEAR(s.globals.scene_radius, std::sqrt(3.0), 1e-6);
  // All zero: uniform.
  s.lights[0].radiance = s.lights[1].radiance = {0, 0, 0, 0};
  FinalizeLights(s);
  EXPECT_NEAR(s.lights[0].pdf_select, 0.5, 1e-6);
}


}  // namespace
}  // namespace selmlt
