// glTF loader on small hand-written files (tests/support/mini_gltf.h): node transforms,
// primitive modes, default and clamped materials, punctual lights, cameras, volumes.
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

// ---- hand-written glTF files (tests/support/mini_gltf.h) ------------------------------

TEST(SceneLoader, MiniQuadLoads) {
  std::string dir = TempDir();
  Scene s = LoadScene(Write(dir, "quad.gltf", Quad().Json()), {});
  ASSERT_EQ(s.triangles.size(), 2u);
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_NEAR(s.triangle_info[0].area, 0.5, 1e-6);
  EXPECT_EQ(s.objects.size(), 1u);
  EXPECT_EQ(s.objects[0].name, "tri");
  EXPECT_EQ(s.objects[0].mesh, "m");
  EXPECT_EQ(s.material_names[0], "glow");
  EXPECT_FALSE(s.triangle_info[0].flags & SL_TRI_HAS_NORMALS);
  // Front face +Z: e1 x e2 along +Z.
  const Triangle& t = s.triangles[0];
  EXPECT_GT(t.e1.x * t.e2.y - t.e1.y * t.e2.x, 0.f);
  // glTF's default metallicFactor is 1: an emissive-only material is a metal.
  EXPECT_EQ(s.features, unsigned(kFeatureMetal));
  EXPECT_TRUE(s.default_camera);
}

TEST(SceneLoader, NodeTransformsAndMirroring) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  // Parent translates by (10,0,0); the mesh child mirrors x.
  g.node = R"({"name":"parent","translation":[10,0,0],"children":[1]})";
  g.extra_nodes = R"(,{"name":"child","mesh":0,"scale":[-2,1,1]})";
  Scene s = LoadScene(Write(dir, "mirror.gltf", g.Json()), {});
  ASSERT_EQ(s.triangles.size(), 2u);
  EXPECT_FLOAT_EQ(s.triangles[0].v0.x, 10.f);
  EXPECT_FLOAT_EQ(s.bounds_min[0], 8.f);
  EXPECT_FLOAT_EQ(s.bounds_max[0], 10.f);
  EXPECT_NEAR(s.triangle_info[0].area, 1.0, 1e-6);
  // The mirrored quad still faces +Z: the winding was swapped, the normal kept.
  for (const Triangle& t : s.triangles) EXPECT_GT(t.e1.x * t.e2.y - t.e1.y * t.e2.x, 0.f);
  const Vertex& v = s.vertices[size_t(s.triangle_info[0].v[0])];
  EXPECT_NEAR(v.normal.z, 1.0, 1e-6);
  EXPECT_TRUE(s.triangle_info[0].flags & SL_TRI_HAS_NORMALS);
  EXPECT_EQ(s.objects[0].name, "child");
}

TEST(SceneLoader, StripsFansAndSkippedLines) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.indices = {0, 1, 3, 2};  // strip: (0,1,3), (3,2 swapped...) two CCW triangles
  g.prim_extra = R"(,"mode":5)";
  Scene s = LoadScene(Write(dir, "strip.gltf", g.Json()), {});
  ASSERT_EQ(s.triangles.size(), 2u);
  for (const Triangle& t : s.triangles) EXPECT_GT(t.e1.x * t.e2.y - t.e1.y * t.e2.x, 0.f);
  g.indices = {0, 1, 2, 3};
  g.prim_extra = R"(,"mode":6)";
  s = LoadScene(Write(dir, "fan.gltf", g.Json()), {});
  ASSERT_EQ(s.triangles.size(), 2u);
  for (const Triangle& t : s.triangles) EXPECT_GT(t.e1.x * t.e2.y - t.e1.y * t.e2.x, 0.f);
  // A lines-only file has nothing to render.
  g.prim_extra = R"(,"mode":1)";
  ExpectError(Write(dir, "lines.gltf", g.Json()), "no triangles");
}

TEST(SceneLoader, DefaultMaterialWhenNone) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.prim_extra = "";
  std::string json = g.Json();
  json.replace(json.find(",\"material\":0"), std::strlen(",\"material\":0"), "");
  Scene s = LoadScene(Write(dir, "nomat.gltf", json), LoadOptions{true, 0, 0, 0});
  ASSERT_EQ(s.materials.size(), 2u);
  EXPECT_EQ(s.material_names[1], "default");
  EXPECT_EQ(s.triangle_info[0].material, 1);
  EXPECT_FLOAT_EQ(s.materials[1].roughness, 1.f);
  EXPECT_FLOAT_EQ(s.materials[1].metallic, 0.f);
  EXPECT_FLOAT_EQ(s.materials[1].base_color.x, 1.f);
}

TEST(SceneLoader, MaterialClampingOneWarning) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.material =
      R"({"emissiveFactor":[1,1,1],"pbrMetallicRoughness":{"baseColorFactor":[-1,2,0.5,1],)"
      R"("roughnessFactor":3,"metallicFactor":-0.5},"alphaMode":"MASK","alphaCutoff":0.25,)"
      R"("extensions":{"KHR_materials_ior":{"ior":0.5},)"
      R"("KHR_materials_transmission":{"transmissionFactor":0.5},)"
      R"("KHR_materials_clearcoat":{"clearcoatFactor":0.7,"clearcoatRoughnessFactor":0.2}}})";
  g.top = R"("extensionsUsed":["KHR_materials_ior","KHR_materials_transmission","KHR_materials_clearcoat"],)";
  Scene s = LoadScene(Write(dir, "clamp.gltf", g.Json()), {});
  const Material& m = s.materials[0];
  EXPECT_EQ(m.base_color.x, 0.f);
  EXPECT_EQ(m.base_color.y, 1.f);
  EXPECT_EQ(m.roughness, 1.f);
  EXPECT_EQ(m.metallic, 0.f);
  EXPECT_EQ(m.ior, 1.f);
  EXPECT_FLOAT_EQ(m.alpha_cutoff, 0.25f);
  EXPECT_TRUE(m.flags & SL_MAT_ALPHA_MASK);
  EXPECT_TRUE(m.flags & SL_MAT_THIN_WALLED);
  EXPECT_FLOAT_EQ(m.clearcoat, 0.7f);
  EXPECT_EQ(s.material_names[0], "material0");
  int clamp_warnings = 0;
  for (const auto& w : s.warnings)
    if (w.find("clamped 5 ") != std::string::npos) ++clamp_warnings;
  EXPECT_EQ(clamp_warnings, 1) << AllWarnings(s);
  EXPECT_EQ(s.features & (kFeatureAlphaMask | kFeatureTransmission | kFeatureClearcoat),
            kFeatureAlphaMask | kFeatureTransmission | kFeatureClearcoat);
}

// KHR_materials_anisotropy and KHR_materials_sheen are read (strength, rotation as its
// cosine and sine, sheen colour and roughness), turn their kernel features on and are not
// reported unsupported; a zero strength or a black sheen leaves the feature off.
TEST(SceneLoader, AnisotropyAndSheen) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.material =
      R"({"pbrMetallicRoughness":{"metallicFactor":1,"roughnessFactor":0.2},"extensions":{)"
      R"("KHR_materials_anisotropy":{"anisotropyStrength":0.6,"anisotropyRotation":0.5236},)"
      R"("KHR_materials_sheen":{"sheenColorFactor":[0.9,0.5,2],"sheenRoughnessFactor":0.4}}})";
  g.top = R"("extensionsUsed":["KHR_materials_anisotropy","KHR_materials_sheen"],)";
  Scene s = LoadScene(Write(dir, "aniso.gltf", g.Json()), LoadOptions{true, 0, 0, 0});
  const Material& m = s.materials[0];
  EXPECT_FLOAT_EQ(m.anisotropy.x, 0.6f);
  EXPECT_NEAR(m.anisotropy.y, std::cos(0.5236), 1e-6);
  EXPECT_NEAR(m.anisotropy.z, std::sin(0.5236), 1e-6);
  EXPECT_FLOAT_EQ(m.sheen.x, 0.9f);
  EXPECT_FLOAT_EQ(m.sheen.z, 1.0f);  // clamped
  EXPECT_FLOAT_EQ(m.sheen.w, 0.4f);
  EXPECT_EQ(m.tex[SL_TEX_ANISOTROPY].texture, -1);
  EXPECT_EQ(s.features & (kFeatureAnisotropy | kFeatureSheen), kFeatureAnisotropy | kFeatureSheen);
  EXPECT_TRUE(s.unsupported_extensions.empty()) << AllWarnings(s);
  EXPECT_NE(FeatureNames(s.features).find("anisotropy"), std::string::npos);
  EXPECT_NE(FeatureDefines(s.features).find("-DSL_FEATURE_SHEEN"), std::string::npos);

  g.material =
      R"({"extensions":{"KHR_materials_anisotropy":{"anisotropyStrength":0},)"
      R"("KHR_materials_sheen":{"sheenColorFactor":[0,0,0]}}})";
  Scene off = LoadScene(Write(dir, "aniso-off.gltf", g.Json()), LoadOptions{true, 0, 0, 0});
  EXPECT_EQ(off.features & (kFeatureAnisotropy | kFeatureSheen), 0u);
}

// KHR_materials_dispersion is read where it can disperse: transmission through a volume
// (KHR_materials_volume with a thickness). On a thin wall, or without transmission, it is
// left out with a warning that says why; it is never reported unsupported.
TEST(SceneLoader, Dispersion) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.top = R"("extensionsUsed":["KHR_materials_transmission","KHR_materials_volume","KHR_materials_dispersion"],)";
  g.material =
      R"({"extensions":{"KHR_materials_transmission":{"transmissionFactor":1},)"
      R"("KHR_materials_volume":{"thicknessFactor":0.5},"KHR_materials_dispersion":{"dispersion":0.36}}})";
  Scene s = LoadScene(Write(dir, "disp.gltf", g.Json()), LoadOptions{true, 0, 0, 0});
  EXPECT_FLOAT_EQ(s.materials[0].dispersion, 0.36f);
  EXPECT_TRUE(s.materials[0].flags & SL_MAT_DISPERSIVE);
  EXPECT_FALSE(s.materials[0].flags & SL_MAT_THIN_WALLED);
  EXPECT_TRUE(s.features & kFeatureDispersion);
  EXPECT_NE(FeatureDefines(s.features).find("-DSL_FEATURE_DISPERSION"), std::string::npos);
  EXPECT_NE(FeatureNames(s.features).find("dispersion"), std::string::npos);
  EXPECT_TRUE(s.unsupported_extensions.empty()) << AllWarnings(s);
  EXPECT_EQ(AllWarnings(s).find("dispersion"), std::string::npos) << AllWarnings(s);

  for (const char* material :
       {R"({"extensions":{"KHR_materials_transmission":{"transmissionFactor":1},"KHR_materials_dispersion":{"dispersion":1}}})",
        R"({"extensions":{"KHR_materials_volume":{"thicknessFactor":1},"KHR_materials_dispersion":{"dispersion":1}}})"}) {
    g.material = material;
    Scene off = LoadScene(Write(dir, "disp-off.gltf", g.Json()), LoadOptions{true, 0, 0, 0});
    EXPECT_FALSE(off.materials[0].flags & SL_MAT_DISPERSIVE) << material;
    EXPECT_EQ(off.materials[0].dispersion, 0.0f) << material;
    EXPECT_FALSE(off.features & kFeatureDispersion) << material;
    EXPECT_NE(AllWarnings(off).find("KHR_materials_dispersion but no transmission through a volume"), std::string::npos)
        << material << ": " << AllWarnings(off);
  }
}

TEST(SceneLoader, PunctualLightsAndEnvironment) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.material = R"({"name":"grey"})";
  g.top =
      R"("extensionsUsed":["KHR_lights_punctual"],"extensions":{"KHR_lights_punctual":{"lights":[)"
      R"({"type":"spot","intensity":2,"spot":{"innerConeAngle":0.2,"outerConeAngle":0.5}},)"
      R"({"type":"directional","color":[1,0,0],"intensity":3}]}},)";
  g.scene_nodes = "[0,1,2]";
  g.extra_nodes =
      R"(,{"translation":[0,0,5],"extensions":{"KHR_lights_punctual":{"light":0}}})"
      R"(,{"rotation":[0.7071068,0,0,0.7071068],"extensions":{"KHR_lights_punctual":{"light":1}}})";
  LoadOptions opt;
  opt.env_white = true;
  Scene s = LoadScene(Write(dir, "lights.gltf", g.Json()), opt);
  ASSERT_EQ(s.lights.size(), 3u);
  const Light& spot = s.lights[0];
  EXPECT_EQ(spot.type, SL_LIGHT_SPOT);
  EXPECT_FLOAT_EQ(spot.position.z, 5.f);
  EXPECT_NEAR(spot.direction.z, -1, 1e-6);
  EXPECT_NEAR(spot.cos_inner, std::cos(0.2), 1e-6);
  EXPECT_NEAR(spot.cos_outer, std::cos(0.5), 1e-6);
  EXPECT_NEAR(spot.power, 2 * M_PI * (1 - 0.5 * (std::cos(0.2) + std::cos(0.5))) * 2, 1e-4);
  const Light& dir_light = s.lights[1];
  EXPECT_EQ(dir_light.type, SL_LIGHT_DIRECTIONAL);
  // Rotated +90 deg about X: -Z goes to +Y.
  EXPECT_NEAR(dir_light.direction.y, 1, 1e-5);
  EXPECT_FLOAT_EQ(dir_light.radiance.x, 3.f);
  const double r = s.globals.scene_radius;
  EXPECT_NEAR(dir_light.power, M_PI * r * r * 0.2126 * 3, 1e-4);
  EXPECT_EQ(s.globals.env_light, 2);
  EXPECT_EQ(s.features & (kFeaturePunctualLights | kFeatureEnvironment),
            kFeaturePunctualLights | kFeatureEnvironment);
}

TEST(SceneLoader, CameraFromNode) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.top = R"("cameras":[{"type":"perspective","perspective":{"yfov":0.8,"aspectRatio":2,"znear":0.1}}],)";
  g.scene_nodes = "[0,1]";
  g.extra_nodes = R"(,{"camera":0,"translation":[0.5,0.5,3]})";
  Scene s = LoadScene(Write(dir, "cam.gltf", g.Json()), {});
  EXPECT_FALSE(s.default_camera);
  EXPECT_FLOAT_EQ(s.camera.position.z, 3.f);
  EXPECT_FLOAT_EQ(s.camera.forward.z, -1.f);
  EXPECT_FLOAT_EQ(s.camera.right.x, 1.f);
  EXPECT_EQ(s.camera.width, 512);
  EXPECT_EQ(s.camera.height, 256);
  EXPECT_NEAR(s.camera.tan_half_y, std::tan(0.4), 1e-6);
  EXPECT_NEAR(s.camera.tan_half_x, 2 * std::tan(0.4), 1e-6);
}

TEST(SceneLoader, VolumeAttenuationAndSpecular) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.material =
      R"({"emissiveFactor":[1,1,1],"pbrMetallicRoughness":{"metallicFactor":0},"extensions":{)"
      R"("KHR_materials_transmission":{"transmissionFactor":1},)"
      R"("KHR_materials_volume":{"thicknessFactor":1,"attenuationDistance":2,)"
      R"("attenuationColor":[0.5,1,0]},)"
      R"("KHR_materials_specular":{"specularColorFactor":[1,0.5,1]},)"
      R"("KHR_materials_emissive_strength":{"emissiveStrength":3}}})";
  Scene s = LoadScene(Write(dir, "volume.gltf", g.Json()), {});
  const Material& m = s.materials[0];
  EXPECT_NEAR(m.sigma_a.x, std::log(2.0) / 2, 1e-6);
  EXPECT_EQ(m.sigma_a.y, 0.f);
  EXPECT_NEAR(m.sigma_a.z, 1e4 / 2, 1e-2);
  EXPECT_TRUE(m.flags & SL_MAT_VOLUME);
  EXPECT_FALSE(m.flags & SL_MAT_THIN_WALLED);
  EXPECT_FLOAT_EQ(m.specular.y, 0.5f);
  EXPECT_FLOAT_EQ(m.specular.w, 1.f);
  EXPECT_FLOAT_EQ(m.emission.x, 3.f);
  EXPECT_FLOAT_EQ(m.ior, 1.5f);
  EXPECT_EQ(s.features, unsigned(kFeatureTransmission | kFeatureVolume | kFeatureSpecular));
  EXPECT_EQ(FeatureNames(s.features), "transmission volume specular");
}

TEST(SceneLoader, MirroredAndOrthographicCameras) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.top = R"("cameras":[{"type":"orthographic","orthographic":{"xmag":1,"ymag":1,"znear":0.1,"zfar":10}},)"
          R"({"type":"perspective","perspective":{"yfov":0.5,"znear":0.1}}],)";
  g.scene_nodes = "[0,1,2]";
  g.extra_nodes = R"(,{"camera":0},{"camera":1,"translation":[0,0,4],"scale":[-1,1,1]})";
  const std::string path = Write(dir, "cams.gltf", g.Json());
  Scene ortho = LoadScene(path, {});
  EXPECT_TRUE(ortho.default_camera);
  EXPECT_TRUE(HasWarning(ortho, "orthographic"));
  LoadOptions o;
  o.camera = 1;
  Scene mir = LoadScene(path, o);
  EXPECT_FALSE(mir.default_camera);
  EXPECT_FLOAT_EQ(mir.camera.forward.z, -1.f);
  EXPECT_FLOAT_EQ(mir.camera.right.x, -1.f);  // mirrored as the file says
  EXPECT_EQ(mir.camera.width, 512);
  EXPECT_EQ(mir.camera.height, 512);  // no aspectRatio: 1
}


}  // namespace
}  // namespace selmlt
