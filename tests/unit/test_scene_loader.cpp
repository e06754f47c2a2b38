// glTF loader: the shared third-party scenes load with the expected counts, materials,
// features, lights and cameras; malformed files give one-line errors naming the file, and
// repairable defects are repaired with a warning.
#include <selmlt/scene.h>

#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace selmlt {
namespace {

using test::SharedDir;
using test::TempDir;

std::string Scenes() { return SharedDir() + "/scenes/"; }

bool HasWarning(const Scene& s, const std::string& needle) {
  for (const auto& w : s.warnings)
    if (w.find(needle) != std::string::npos) return true;
  return false;
}

std::string AllWarnings(const Scene& s) {
  std::string out;
  for (const auto& w : s.warnings) out += w + "\n";
  return out;
}

int FindMaterial(const Scene& s, const std::string& name) {
  for (size_t i = 0; i < s.material_names.size(); ++i)
    if (s.material_names[i] == name) return int(i);
  return -1;
}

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
                   kSpec = kFeatureSpecular, kMetal = kFeatureMetal;

TEST(SceneLoader, SharedCornellBoxMeasured) {
  CheckShared({"conv-cornell-box-measured/cornell-box.gltf", false, 32, 4, kSpec,
               kTex | kTr | kMetal | kPunct, false});
}
// The glass sphere is a thick dielectric (KHR_materials_volume thicknessFactor 1) without
// attenuation: not thin-walled, but without absorption, so no SL_MAT_VOLUME and no
// "volume" feature (that feature means Beer-Lambert absorption, SL_MAT_VOLUME).
TEST(SceneLoader, SharedCornellBoxSphere) {
  CheckShared({"conv-CornellBox-Sphere/CornellBox-Sphere.gltf", false, 2188, 8,
               kTr | kMetal | kSpec, kTex | kVol, false});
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
  CheckShared({"TransmissionTest/TransmissionTest.glb", false, 128775, 14, kTr | kTex | kMask,
               kPunct, false});
}
TEST(SceneLoader, SharedLightsPunctualLamp) {
  CheckShared({"LightsPunctualLamp/LightsPunctualLamp.gltf", false, 6000, 3,
               kPunct | kTex | kNrm | kTr, 0, true});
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

// ---- hand-written glTF files -----------------------------------------------------------

std::string Base64(const std::vector<uint8_t>& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    uint32_t v = (uint32_t(in[i]) << 16) | (uint32_t(in[i + 1]) << 8) | in[i + 2];
    out += t[v >> 18], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += t[v & 63];
  }
  if (i + 1 == in.size()) {
    uint32_t v = uint32_t(in[i]) << 16;
    out += t[v >> 18], out += t[(v >> 12) & 63], out += "==";
  } else if (i + 2 == in.size()) {
    uint32_t v = (uint32_t(in[i]) << 16) | (uint32_t(in[i + 1]) << 8);
    out += t[v >> 18], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += '=';
  }
  return out;
}

std::string Num(double v) {
  std::ostringstream o;
  o.precision(9);
  o << v;
  return o.str();
}

// One mesh (one primitive) with an emissive material, a single node, an optional camera.
// Parts are plain JSON strings so that a test can break exactly one of them.
struct MiniGltf {
  std::vector<float> positions;  // xyz per vertex
  std::vector<uint32_t> indices;  // empty: non-indexed
  std::vector<float> normals;     // empty: none
  std::vector<float> uvs;         // empty: none (TEXCOORD_0)
  std::string material = R"({"name":"glow","emissiveFactor":[1,1,1]})";
  std::string node = R"({"name":"tri","mesh":0})";
  std::string extra_nodes;  // appended to "nodes" (",{...}")
  std::string scene_nodes = "[0]";
  std::string top;          // extra top-level members, each followed by ','
  std::string prim_extra;   // extra primitive members, each preceded by ','
  std::string buffer_uri;   // empty: data URI
  long position_count = -1;  // accessor count override

  std::string Json() const {
    std::vector<uint8_t> bytes;
    auto put = [&](const void* p, size_t n) {
      const uint8_t* b = static_cast<const uint8_t*>(p);
      bytes.insert(bytes.end(), b, b + n);
    };
    put(positions.data(), positions.size() * 4);
    const size_t pos_len = bytes.size();
    put(indices.data(), indices.size() * 4);
    const size_t idx_len = bytes.size() - pos_len;
    put(normals.data(), normals.size() * 4);
    const size_t nrm_len = bytes.size() - pos_len - idx_len;
    put(uvs.data(), uvs.size() * 4);
    const size_t uv_len = bytes.size() - pos_len - idx_len - nrm_len;
    const size_t nv = positions.size() / 3;
    std::ostringstream j;
    j << "{\"asset\":{\"version\":\"2.0\"}," << top << "\"scene\":0,\"scenes\":[{\"nodes\":"
      << scene_nodes << "}],\"nodes\":[" << node << extra_nodes << "],";
    j << "\"meshes\":[{\"name\":\"m\",\"primitives\":[{\"attributes\":{\"POSITION\":0";
    if (!normals.empty()) j << ",\"NORMAL\":2";
    if (!uvs.empty()) j << ",\"TEXCOORD_0\":3";
    j << "}";
    if (!indices.empty()) j << ",\"indices\":1";
    j << ",\"material\":0" << prim_extra << "}]}],";
    j << "\"materials\":[" << material << "],";
    j << "\"buffers\":[{\"byteLength\":" << bytes.size() << ",\"uri\":\""
      << (buffer_uri.empty() ? "data:application/octet-stream;base64," + Base64(bytes)
                             : buffer_uri)
      << "\"}],";
    j << "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":" << pos_len << "}";
    j << ",{\"buffer\":0,\"byteOffset\":" << pos_len << ",\"byteLength\":" << idx_len << "}";
    j << ",{\"buffer\":0,\"byteOffset\":" << pos_len + idx_len << ",\"byteLength\":" << nrm_len
      << "}";
    j << ",{\"buffer\":0,\"byteOffset\":" << pos_len + idx_len + nrm_len
      << ",\"byteLength\":" << uv_len << "}],";
    j << "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":"
      << (position_count >= 0 ? size_t(position_count) : nv) << ",\"type\":\"VEC3\"}";
    j << ",{\"bufferView\":1,\"componentType\":5125,\"count\":" << indices.size()
      << ",\"type\":\"SCALAR\"}";
    j << ",{\"bufferView\":2,\"componentType\":5126,\"count\":" << normals.size() / 3
      << ",\"type\":\"VEC3\"}";
    j << ",{\"bufferView\":3,\"componentType\":5126,\"count\":" << uvs.size() / 2
      << ",\"type\":\"VEC2\"}]}";
    return j.str();
  }
};

// A minimal PNG (8-bit, no filtering, stored deflate blocks). color_type: 0 grey,
// 2 RGB, 6 RGBA.
std::vector<uint8_t> Png(uint32_t w, uint32_t h, int color_type, const std::vector<uint8_t>& px) {
  const int channels = color_type == 0 ? 1 : color_type == 2 ? 3 : 4;
  std::vector<uint8_t> raw;
  for (uint32_t y = 0; y < h; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), px.begin() + long(y * w * channels),
               px.begin() + long((y + 1) * w * channels));
  }
  std::vector<uint8_t> z = {0x78, 0x01};
  for (size_t off = 0; off < raw.size() || off == 0;) {
    size_t n = std::min<size_t>(65535, raw.size() - off);
    bool last = off + n >= raw.size();
    z.push_back(last ? 1 : 0);
    z.push_back(uint8_t(n)), z.push_back(uint8_t(n >> 8));
    z.push_back(uint8_t(~n)), z.push_back(uint8_t(~n >> 8));
    z.insert(z.end(), raw.begin() + long(off), raw.begin() + long(off + n));
    off += n;
    if (last) break;
  }
  uint32_t a = 1, b = 0;
  for (uint8_t c : raw) a = (a + c) % 65521, b = (b + a) % 65521;
  uint32_t adler = (b << 16) | a;
  for (int k = 3; k >= 0; --k) z.push_back(uint8_t(adler >> (8 * k)));

  std::vector<uint8_t> out = {0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a};
  auto be32 = [](std::vector<uint8_t>& v, uint32_t x) {
    for (int k = 3; k >= 0; --k) v.push_back(uint8_t(x >> (8 * k)));
  };
  auto chunk = [&](const char* type, const std::vector<uint8_t>& data) {
    be32(out, uint32_t(data.size()));
    std::vector<uint8_t> body(type, type + 4);
    body.insert(body.end(), data.begin(), data.end());
    uint32_t crc = 0xffffffffu;
    for (uint8_t c : body) {
      crc ^= c;
      for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    out.insert(out.end(), body.begin(), body.end());
    be32(out, crc ^ 0xffffffffu);
  };
  std::vector<uint8_t> ihdr;
  be32(ihdr, w);
  be32(ihdr, h);
  ihdr.insert(ihdr.end(), {8, uint8_t(color_type), 0, 0, 0});
  chunk("IHDR", ihdr);
  chunk("IDAT", z);
  chunk("IEND", {});
  return out;
}

std::string PngUri(const std::vector<uint8_t>& png) {
  return "data:image/png;base64," + Base64(png);
}

// A unit quad in the z = 0 plane facing +Z, as two counter-clockwise triangles.
MiniGltf Quad() {
  MiniGltf g;
  g.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  g.indices = {0, 1, 2, 0, 2, 3};
  return g;
}

std::string Write(const std::string& dir, const std::string& name, const std::string& text) {
  std::string path = dir + "/" + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// Loading `path` must fail with a one-line message that starts with the path and
// contains `needle`.
void ExpectError(const std::string& path, const std::string& needle, LoadOptions opt = {}) {
  try {
    Scene s = LoadScene(path, opt);
    ADD_FAILURE() << path << ": loaded, expected an error containing '" << needle << "'";
  } catch (const SceneError& e) {
    std::string m = e.what();
    EXPECT_EQ(m.rfind(path + ": ", 0), 0u) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    EXPECT_NE(m.find(needle), std::string::npos) << "message: " << m;
  }
}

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

// ---- malformed inputs ------------------------------------------------------------------

TEST(SceneLoader, ErrorCannotOpen) {
  ExpectError(TempDir() + "/does-not-exist.gltf", "cannot open");
}

TEST(SceneLoader, ErrorInvalidJson) {
  std::string dir = TempDir();
  ExpectError(Write(dir, "bad.gltf", "{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [ oops"), "");
}

TEST(SceneLoader, ErrorTruncatedGlb) {
  std::ifstream in(Scenes() + "cornell_box_hwrt/cornell_box.glb", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 100u);
  std::string dir = TempDir();
  ExpectError(Write(dir, "truncated.glb", bytes.substr(0, bytes.size() / 2)), "");
  ExpectError(Write(dir, "header.glb", bytes.substr(0, 10)), "");
}

TEST(SceneLoader, ErrorMissingExternalBuffer) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.buffer_uri = "missing.bin";
  ExpectError(Write(dir, "extbuf.gltf", g.Json()), "missing.bin");
}

TEST(SceneLoader, ErrorAccessorOutOfRange) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.position_count = 40;
  ExpectError(Write(dir, "accessor.gltf", g.Json()),
              "accessor 0 reads past the end of buffer view 0");
}

TEST(SceneLoader, ErrorIndexPastVertexCount) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.indices = {0, 1, 57, 0, 2, 3};
  ExpectError(Write(dir, "index.gltf", g.Json()), "index 57 past vertex count 4 in mesh 'm'");
}

TEST(SceneLoader, RepairNaNVertex) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5f, std::numeric_limits<float>::quiet_NaN(), 0};
  g.indices = {0, 1, 2, 0, 2, 3, 0, 1, 4};
  Scene s = LoadScene(Write(dir, "nan.gltf", g.Json()), {});
  EXPECT_EQ(s.triangles.size(), 2u);
  EXPECT_TRUE(HasWarning(s, "dropped 1 triangle(s) with NaN")) << AllWarnings(s);
  EXPECT_FLOAT_EQ(s.bounds_max[1], 1.f);
}

TEST(SceneLoader, RepairDegenerateTriangle) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.indices = {0, 1, 2, 0, 2, 3, 0, 1, 1, 0, 2, 0};
  Scene s = LoadScene(Write(dir, "degen.gltf", g.Json()), {});
  EXPECT_EQ(s.triangles.size(), 2u);
  EXPECT_TRUE(HasWarning(s, "dropped 2 degenerate")) << AllWarnings(s);
  // Lights refer to kept triangles only.
  for (const Light& l : s.lights) EXPECT_LT(l.triangle, 2);
}

TEST(SceneLoader, RepairZeroNormals) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.normals = {0, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0};
  Scene s = LoadScene(Write(dir, "normals.gltf", g.Json()), {});
  EXPECT_TRUE(HasWarning(s, "replaced 2 zero or NaN vertex normal")) << AllWarnings(s);
  for (const Vertex& v : s.vertices) EXPECT_NEAR(v.normal.z, 1.0, 1e-6);
}

TEST(SceneLoader, ErrorUnknownRequiredExtension) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.top = R"("extensionsUsed":["EXT_meshopt_compression"],"extensionsRequired":["EXT_meshopt_compression"],)";
  ExpectError(Write(dir, "required.gltf", g.Json()),
              "requires unsupported extension EXT_meshopt_compression");
}

TEST(SceneLoader, UnknownUsedExtensionWarns) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.top = R"("extensionsUsed":["EXT_foo","KHR_xmp_json_ld","KHR_materials_emissive_strength"],)";
  Scene s = LoadScene(Write(dir, "used.gltf", g.Json()), {});
  ASSERT_EQ(s.unsupported_extensions.size(), 1u);
  EXPECT_EQ(s.unsupported_extensions[0], "EXT_foo");
  EXPECT_TRUE(HasWarning(s, "EXT_foo"));
  EXPECT_FALSE(HasWarning(s, "KHR_xmp"));
}

TEST(SceneLoader, ErrorNoEmitter) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.material = R"({"name":"grey"})";
  std::string path = Write(dir, "dark.gltf", g.Json());
  ExpectError(path, "no emitter (no emissive material and no KHR_lights_punctual light); pass "
                    "--env-white");
  LoadOptions opt;
  opt.env_white = true;
  Scene s = LoadScene(path, opt);
  EXPECT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.globals.env_light, 0);
}

TEST(SceneLoader, ErrorNodeCycle) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.node = R"({"name":"a","mesh":0,"children":[1]})";
  g.extra_nodes = R"(,{"name":"b","children":[0]})";
  ExpectError(Write(dir, "cycle.gltf", g.Json()), "node cycle through node 0");
}

TEST(SceneLoader, ErrorCameraYfov) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.top = R"("cameras":[{"type":"perspective","perspective":{"yfov":0,"znear":0.1}}],)";
  g.scene_nodes = "[0,1]";
  g.extra_nodes = R"(,{"camera":0,"translation":[0,0,3]})";
  ExpectError(Write(dir, "yfov.gltf", g.Json()), "camera 0 has invalid yfov");
}

TEST(SceneLoader, ErrorMissingAndUndecodableImage) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.material = R"({"emissiveFactor":[1,1,1],"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}})";
  g.top = R"("images":[{"uri":"nope.png"}],"textures":[{"source":0}],)";
  ExpectError(Write(dir, "noimage.gltf", g.Json()), "nope.png");
  Write(dir, "garbage.png", "this is not a png");
  g.top = R"("images":[{"uri":"garbage.png"}],"textures":[{"source":0}],)";
  ExpectError(Write(dir, "badimage.gltf", g.Json()), "garbage.png");
}

TEST(SceneLoader, TexturesDecodeShareAndTransform) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  g.uvs = {0, 1, 1, 1, 1, 0, 0, 0};  // u along +X, v down (glTF convention)
  const std::string grey = PngUri(Png(2, 2, 0, {0, 128, 255, 64}));
  const std::string rgb = PngUri(Png(1, 1, 2, {10, 20, 30}));
  g.material =
      R"({"emissiveFactor":[1,1,1],"emissiveTexture":{"index":0},)"
      R"("pbrMetallicRoughness":{"baseColorTexture":{"index":0,"extensions":{"KHR_texture_transform":)"
      R"({"offset":[0.25,0.5],"rotation":0.3,"scale":[2,3],"texCoord":1}}},)"
      R"("metallicRoughnessTexture":{"index":0}},"normalTexture":{"index":1,"scale":0.5}})";
  g.top = R"("extensionsUsed":["KHR_texture_transform"],"images":[{"uri":")" + grey +
          R"("},{"uri":")" + rgb +
          R"("}],"samplers":[{"magFilter":9728,"wrapS":33648,"wrapT":33071}],)"
          R"("textures":[{"source":0},{"source":1,"sampler":0}],)";
  Scene s = LoadScene(Write(dir, "tex.gltf", g.Json()), {});
  const Material& m = s.materials[0];
  const TextureRef& base = m.tex[SL_TEX_BASE_COLOR];
  const TextureRef& mr = m.tex[SL_TEX_METALLIC_ROUGHNESS];
  const TextureRef& nrm = m.tex[SL_TEX_NORMAL];
  ASSERT_GE(base.texture, 0);
  ASSERT_GE(mr.texture, 0);
  ASSERT_GE(nrm.texture, 0);
  // One image, two colour spaces: two TextureInfo sharing texels; emissive shares sRGB.
  EXPECT_NE(base.texture, mr.texture);
  EXPECT_EQ(m.tex[SL_TEX_EMISSIVE].texture, base.texture);
  const TextureInfo& tb = s.textures[size_t(base.texture)];
  const TextureInfo& tm = s.textures[size_t(mr.texture)];
  const TextureInfo& tn = s.textures[size_t(nrm.texture)];
  EXPECT_EQ(tb.offset, tm.offset);
  EXPECT_TRUE(tb.flags & SL_TEXF_SRGB);
  EXPECT_FALSE(tm.flags & SL_TEXF_SRGB);
  EXPECT_EQ(tb.width, 2);
  EXPECT_EQ(tb.height, 2);
  EXPECT_EQ(s.texels.size(), 5u);
  // Grey expanded to RGB with opaque alpha, R in the low byte.
  EXPECT_EQ(s.texels[size_t(tb.offset) + 1], 0xff808080u);
  EXPECT_EQ(s.texels[size_t(tn.offset)], 0xff1e140au);
  EXPECT_EQ(tn.flags, SL_TEXF_MIRROR_U | SL_TEXF_CLAMP_V | SL_TEXF_NEAREST);
  // KHR_texture_transform.
  EXPECT_FLOAT_EQ(base.offset[0], 0.25f);
  EXPECT_FLOAT_EQ(base.offset[1], 0.5f);
  EXPECT_FLOAT_EQ(base.rotation, 0.3f);
  EXPECT_FLOAT_EQ(base.uv_scale[0], 2.f);
  EXPECT_FLOAT_EQ(base.uv_scale[1], 3.f);
  EXPECT_EQ(base.texcoord, 1);
  EXPECT_FLOAT_EQ(nrm.scale, 0.5f);
  EXPECT_FLOAT_EQ(mr.uv_scale[0], 1.f);
  // Tangents generated from the UVs: along +u = +X, bitangent (+v) = -Y.
  ASSERT_TRUE(s.triangle_info[0].flags & SL_TRI_HAS_TANGENTS);
  ASSERT_TRUE(s.triangle_info[0].flags & SL_TRI_HAS_UV0);
  for (const Vertex& v : s.vertices) {
    EXPECT_NEAR(v.tangent.x, 1, 1e-6);
    EXPECT_NEAR(v.tangent.w, -1, 1e-6);
  }
  EXPECT_TRUE(HasWarning(s, "generated tangents"));
  EXPECT_EQ(s.features & (kFeatureTextures | kFeatureNormalMaps | kFeatureMetal),
            kFeatureTextures | kFeatureNormalMaps | kFeatureMetal);
  // Emitter power scaled by the emissive texture's mean (linear) luminance.
  double mean = 0;
  for (int v : {0, 128, 255, 64}) {
    double c = v / 255.0;
    mean += (c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4)) / 4;
  }
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_NEAR(s.lights[0].power, 0.5 * M_PI * mean, 1e-5);
}

TEST(SceneLoader, ErrorOversizedTexture) {
  std::string dir = TempDir();
  std::vector<uint8_t> png = Png(1, 1, 0, {7});
  png[16] = 0, png[17] = 0, png[18] = 0x4e, png[19] = 0x20;  // width 20000 in IHDR
  std::ofstream(dir + "/huge.png", std::ios::binary)
      .write(reinterpret_cast<const char*>(png.data()), long(png.size()));
  MiniGltf g = Quad();
  g.material = R"({"emissiveFactor":[1,1,1],"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}})";
  g.top = R"("images":[{"uri":"huge.png"}],"textures":[{"source":0}],)";
  ExpectError(Write(dir, "hugetex.gltf", g.Json()), "huge.png' is 20000x1");
}

TEST(SceneLoader, ErrorSparseAccessor) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  std::string json = g.Json();
  const std::string key = "\"count\":4,\"type\":\"VEC3\"";
  json.replace(json.find(key), key.size(),
               key + R"(,"sparse":{"count":1,"indices":{"bufferView":1,"componentType":5125},)"
                     R"("values":{"bufferView":0}})");
  ExpectError(Write(dir, "sparse.gltf", json), "sparse");
}

TEST(SceneLoader, ErrorAbsurdAccessorCount) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.position_count = (1l << 28) + 1;
  ExpectError(Write(dir, "huge.gltf", g.Json()), "2^28");
}

}  // namespace
}  // namespace selmlt
