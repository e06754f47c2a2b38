// glTF loader on malformed inputs: one-line errors that name the file, repairs with one
// warning per kind, the limits on sizes, loading from memory, and the fuzzer's regression
// inputs.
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
                    "--env FILE or --env-white");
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


// ---- bad input, continued: every item of the list in issue 6 ----------------------------

size_t CountWarnings(const Scene& s, const std::string& needle) {
  size_t n = 0;
  for (const auto& w : s.warnings) n += w.find(needle) != std::string::npos;
  return n;
}

TEST(SceneLoader, ErrorShortBuffer) {
  std::string dir = TempDir();
  // A data URI holding fewer bytes than the buffer's byteLength.
  MiniGltf g = Quad();
  g.buffer_length = 4096;
  ExpectError(Write(dir, "short-data.gltf", g.Json()), "");
  // An external .bin shorter than its byteLength.
  g = Quad();
  g.buffer_uri = "short.bin";
  std::vector<uint8_t> bin = g.Bin();
  std::ofstream(dir + "/short.bin", std::ios::binary)
      .write(reinterpret_cast<const char*>(bin.data()), long(bin.size() / 2));
  ExpectError(Write(dir, "short-file.gltf", g.Json()), "");
  // A .glb whose BIN chunk is shorter than the buffer it holds.
  g = Quad();
  g.no_uri = true;
  g.buffer_length = long(bin.size()) + 64;
  ExpectError(Write(dir, "short-bin.glb", Glb(g.Json(), bin)), "");
  // A buffer view past the end of its (whole) buffer.
  g = Quad();
  std::string json = g.Json();
  const std::string key = "\"byteOffset\":0,\"byteLength\":48";
  ASSERT_NE(json.find(key), std::string::npos) << json;
  json.replace(json.find(key), key.size(), "\"byteOffset\":40,\"byteLength\":48");
  ExpectError(Write(dir, "view.gltf", json), "buffer view 0 reads past the end of buffer 0");
}

TEST(SceneLoader, GlbLoadsAndTruncationsAreRefused) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.no_uri = true;
  const std::string glb = Glb(g.Json(), g.Bin());
  Scene s = LoadScene(Write(dir, "quad.glb", glb), {});
  EXPECT_EQ(s.triangles.size(), 2u);
  // Every truncation of the file is refused with a one-line error, none crashes.
  for (size_t n : {size_t(0), size_t(3), size_t(19), size_t(20), size_t(40), glb.size() / 2,
                   glb.size() - 9, glb.size() - 1})
    ExpectError(Write(dir, "cut" + std::to_string(n) + ".glb", glb.substr(0, n)), "");
  // A BIN chunk whose length runs past the file (by as little as its 8-byte header).
  std::string bad = glb;
  const size_t bin_at = 20 + (bad[12] & 0xff) + ((bad[13] & 0xff) << 8);
  uint32_t len = uint32_t(glb.size() - bin_at);  // 8 too many: the chunk's own header
  std::memcpy(&bad[bin_at], &len, 4);
  ExpectError(Write(dir, "overrun.glb", bad), "BIN chunk");
  // The header's total length larger than the file.
  bad = glb;
  uint32_t total = uint32_t(glb.size() + 100);
  std::memcpy(&bad[8], &total, 4);
  ExpectError(Write(dir, "length.glb", bad), "truncated glTF binary");
}

TEST(SceneLoader, ErrorMissingTextureAndNonImage) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.material = R"({"emissiveFactor":[1,1,1],"pbrMetallicRoughness":{"baseColorTexture":{"index":5}}})";
  ExpectError(Write(dir, "notex.gltf", g.Json()), "refers to texture 5 which does not exist");
  g.material = R"({"emissiveFactor":[1,1,1],"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}})";
  g.top = R"("textures":[{"source":3}],)";
  ExpectError(Write(dir, "noimg.gltf", g.Json()), "texture 0 refers to image 3 which does not exist");
  // A BMP (which stb would decode) is not a glTF image.
  std::string bmp = "BM";
  bmp.resize(64, '\0');
  Write(dir, "pic.bmp", bmp);
  g.top = R"("images":[{"uri":"pic.bmp"}],"textures":[{"source":0}],)";
  ExpectError(Write(dir, "bmp.gltf", g.Json()), "is not a PNG or JPEG");
  // An image that is a directory, not a file.
  std::filesystem::create_directory(dir + "/folder.png");
  g.top = R"("images":[{"uri":"folder.png"}],"textures":[{"source":0}],)";
  ExpectError(Write(dir, "dirimg.gltf", g.Json()), "folder.png");
}

TEST(SceneLoader, ErrorCameraNegativeOrHugeYfov) {
  std::string dir = TempDir();
  for (const char* yfov : {"-0.5", "0", "3.2", "1e300"}) {
    MiniGltf g = Quad();
    g.top = std::string(R"("cameras":[{"type":"perspective","perspective":{"yfov":)") + yfov +
            R"(,"znear":0.1}}],)";
    g.scene_nodes = "[0,1]";
    g.extra_nodes = R"(,{"camera":0,"translation":[0,0,3]})";
    ExpectError(Write(dir, "yfov.gltf", g.Json()), "camera 0 has invalid yfov");
  }
}

TEST(SceneLoader, ErrorAbsurdAspectRatio) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.top = R"("cameras":[{"type":"perspective","perspective":{"yfov":0.8,"aspectRatio":1e-6,"znear":0.1}}],)";
  g.scene_nodes = "[0,1]";
  g.extra_nodes = R"(,{"camera":0,"translation":[0.5,0.5,3]})";
  const std::string path = Write(dir, "aspect.gltf", g.Json());
  ExpectError(path, "over the 16384 limit); pass --width and --height");
  LoadOptions o;
  o.width = 64;
  o.height = 32;
  Scene s = LoadScene(path, o);
  EXPECT_EQ(s.camera.width, 64);
  EXPECT_EQ(s.camera.height, 32);
}

TEST(SceneLoader, ErrorNoTrianglesAtAll) {
  std::string dir = TempDir();
  // No node reaches the mesh.
  MiniGltf g = Quad();
  g.scene_nodes = "[]";
  ExpectError(Write(dir, "empty.gltf", g.Json()), "no triangles");
  // Every triangle degenerate.
  g = Quad();
  g.indices = {0, 1, 1, 2, 2, 2};
  ExpectError(Write(dir, "flat.gltf", g.Json()), "no triangles");
  // Every triangle non-finite.
  g = Quad();
  const float inf = std::numeric_limits<float>::infinity();
  g.positions = {0, 0, inf, 1, 0, inf, 1, 1, inf, 0, 1, inf};
  ExpectError(Write(dir, "inf.gltf", g.Json()), "no triangles");
}

TEST(SceneLoader, ErrorSelfAndUnreachableNodeCycles) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.node = R"({"name":"a","mesh":0,"children":[0]})";
  ExpectError(Write(dir, "self.gltf", g.Json()), "node cycle through node 0");
  g = Quad();
  g.extra_nodes = R"(,{"children":[2]},{"children":[1]})";  // not in the scene
  ExpectError(Write(dir, "island.gltf", g.Json()), "node cycle through node 1");
  g = Quad();
  g.node = R"({"name":"a","mesh":0,"children":[7]})";
  ExpectError(Write(dir, "child.gltf", g.Json()), "node 0 has child 7 which does not exist");
}

TEST(SceneLoader, DeepNodeChainLoadsAndInstanceExplosionIsRefused) {
  std::string dir = TempDir();
  // 100000 nested nodes: walked without recursion (no stack overflow).
  MiniGltf g = Quad();
  const int depth = 100000;
  g.node = R"({"children":[1]})";
  std::string chain;
  for (int i = 1; i < depth; ++i)
    chain += ",{\"children\":[" + std::to_string(i + 1) + "]}";
  chain += R"(,{"name":"leaf","mesh":0})";
  g.extra_nodes = chain;
  Scene s = LoadScene(Write(dir, "deep.gltf", g.Json()), {});
  EXPECT_EQ(s.triangles.size(), 2u);
  EXPECT_EQ(s.objects[0].name, "leaf");
  // 40 levels of two children each: 2^40 instances of the mesh from a 2 kB file.
  g = Quad();
  g.node = R"({"children":[1,1]})";
  std::string levels;
  for (int i = 1; i < 40; ++i)
    levels += ",{\"children\":[" + std::to_string(i + 1) + "," + std::to_string(i + 1) + "]}";
  levels += R"(,{"mesh":0})";
  g.extra_nodes = levels;
  ExpectError(Write(dir, "bomb.gltf", g.Json()), "node instances (absurd size)");
}

TEST(SceneLoader, AbsurdSizesAgainstTheLimits) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.node = R"({"children":[1,2,3]})";
  g.extra_nodes = R"(,{"mesh":0},{"mesh":0},{"mesh":0})";
  const std::string path = Write(dir, "three.gltf", g.Json());
  EXPECT_EQ(LoadScene(path, {}).triangles.size(), 6u);
  LoadLimits lim;
  lim.max_triangles = 5;
  try {
    LoadSceneWithLimits(path, {}, lim);
    ADD_FAILURE() << "loaded over the triangle limit";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("more than 5 triangles in total"), std::string::npos)
        << e.what();
  }
  lim = LoadLimits{};
  lim.max_vertices = 8;
  EXPECT_THROW(LoadSceneWithLimits(path, {}, lim), SceneError);
  lim = LoadLimits{};
  lim.max_node_instances = 3;
  EXPECT_THROW(LoadSceneWithLimits(path, {}, lim), SceneError);
  lim = LoadLimits{};
  lim.max_file_bytes = 100;
  EXPECT_THROW(LoadSceneWithLimits(path, {}, lim), SceneError);
  // A texture over the size limit is refused before it is decoded.
  g = Quad();
  g.material = R"({"emissiveFactor":[1,1,1],"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}})";
  g.top = R"("images":[{"uri":")" + PngUri(Png(4, 2, 0, std::vector<uint8_t>(8, 9))) +
          R"("}],"textures":[{"source":0}],)";
  const std::string tex = Write(dir, "tex.gltf", g.Json());
  EXPECT_EQ(LoadScene(tex, {}).textures.size(), 1u);
  lim = LoadLimits{};
  lim.max_texture_size = 3;
  try {
    LoadSceneWithLimits(tex, {}, lim);
    ADD_FAILURE() << "loaded over the texture size limit";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("is 4x2 (over the 3x3 limit)"), std::string::npos)
        << e.what();
  }
}

TEST(SceneLoader, RepairHugeCoordinatesDropped) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 1e30f, 0, 0};
  g.indices = {0, 1, 2, 0, 2, 3, 0, 4, 2};
  Scene s = LoadScene(Write(dir, "far.gltf", g.Json()), {});
  EXPECT_EQ(s.triangles.size(), 2u);
  EXPECT_EQ(CountWarnings(s, "dropped 1 triangle(s) with NaN or infinite vertices"), 1u)
      << AllWarnings(s);
  EXPECT_FLOAT_EQ(s.bounds_max[0], 1.f);
}

TEST(SceneLoader, RepairDegenerateEmittersOneWarning) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.indices = {0, 1, 2, 0, 2, 3, 0, 1, 1, 2, 2, 2, 3, 0, 3};
  Scene s = LoadScene(Write(dir, "degen.gltf", g.Json()), {});
  EXPECT_EQ(s.triangles.size(), 2u);
  EXPECT_EQ(s.lights.size(), 2u);
  EXPECT_EQ(CountWarnings(s, "degenerate"), 1u) << AllWarnings(s);
  EXPECT_EQ(CountWarnings(s, "dropped 3 degenerate (zero-area) triangle(s), 3 of them emissive"), 1u)
      << AllWarnings(s);
  // Sliver triangles far below float resolution at the scene's scale count as degenerate.
  g.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5f, 1e-15f, 0};
  g.indices = {0, 1, 2, 0, 2, 3, 0, 1, 4};
  s = LoadScene(Write(dir, "sliver.gltf", g.Json()), {});
  EXPECT_EQ(s.triangles.size(), 2u);
  EXPECT_EQ(CountWarnings(s, "dropped 1 degenerate"), 1u) << AllWarnings(s);
}

TEST(SceneLoader, RepairNonUnitNormalsOneWarning) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.normals = {0, 0, 2, 0, 0, 0.5f, 0, 0, 1, 0, 0, 1.0001f};  // 2 off by more than 1e-3
  Scene s = LoadScene(Write(dir, "long.gltf", g.Json()), {});
  EXPECT_EQ(CountWarnings(s, "normalised 2 vertex normal(s) that were not of unit length"), 1u)
      << AllWarnings(s);
  for (const Vertex& v : s.vertices) EXPECT_NEAR(v.normal.z, 1.0, 1e-6);
  // NaN normals are replaced by the geometric normal, with their own one warning.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  g.normals = {nan, 0, 1, 0, 0, 1, 0, nan, 0, 0, 0, 1};
  s = LoadScene(Write(dir, "nan-normals.gltf", g.Json()), {});
  EXPECT_EQ(CountWarnings(s, "replaced 2 zero or NaN vertex normal(s)"), 1u) << AllWarnings(s);
  EXPECT_EQ(CountWarnings(s, "normalised"), 0u) << AllWarnings(s);
  for (const Vertex& v : s.vertices) EXPECT_NEAR(v.normal.z, 1.0, 1e-6);
}

TEST(SceneLoader, RepairNonFiniteUvs) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  const float inf = std::numeric_limits<float>::infinity();
  g.uvs = {0, 0, inf, 0, 1, std::numeric_limits<float>::quiet_NaN(), 0, 1};
  Scene s = LoadScene(Write(dir, "uv.gltf", g.Json()), {});
  EXPECT_EQ(CountWarnings(s, "replaced 2 NaN or infinite texture coordinate(s) by 0"), 1u)
      << AllWarnings(s);
  for (const Vertex& v : s.vertices) {
    EXPECT_TRUE(std::isfinite(v.uv.x) && std::isfinite(v.uv.y)) << v.uv.x << " " << v.uv.y;
  }
}

TEST(SceneLoader, RepairHugeEmissionAndLightValuesClampedFinite) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  g.material = R"({"emissiveFactor":[1e300,1,-3],"extensions":{)"
               R"("KHR_materials_emissive_strength":{"emissiveStrength":1e30},)"
               R"("KHR_materials_volume":{"thicknessFactor":1,"attenuationDistance":1e-300,)"
               R"("attenuationColor":[0.5,0.5,0.5]}},)"
               R"("normalTexture":{"index":0,"scale":1e300}})";
  g.top =
      R"("images":[{"uri":")" + PngUri(Png(1, 1, 2, {128, 128, 255})) +
      R"("}],"textures":[{"source":0}],)"
      R"("extensionsUsed":["KHR_lights_punctual"],"extensions":{"KHR_lights_punctual":{"lights":[)"
      R"({"type":"spot","intensity":1e300,"color":[1,-1,0.5],)"
      R"("spot":{"innerConeAngle":2,"outerConeAngle":-1}},{"type":"point","intensity":-4}]}},)";
  g.scene_nodes = "[0,1,2]";
  g.extra_nodes = R"(,{"translation":[0,0,5],"extensions":{"KHR_lights_punctual":{"light":0}}})"
                  R"(,{"extensions":{"KHR_lights_punctual":{"light":1}}})";
  Scene s = LoadScene(Write(dir, "huge.gltf", g.Json()), {});
  const Material& m = s.materials[0];
  for (float v : {m.emission.x, m.emission.y, m.emission.z, m.sigma_a.x, m.sigma_a.y,
                  m.sigma_a.z, m.tex[SL_TEX_NORMAL].scale}) {
    EXPECT_TRUE(std::isfinite(v)) << v;
    EXPECT_GE(v, 0.f);
  }
  EXPECT_FLOAT_EQ(m.emission.z, 0.f);
  EXPECT_FLOAT_EQ(m.tex[SL_TEX_NORMAL].scale, 1.f);
  EXPECT_EQ(CountWarnings(s, "out-of-range material values"), 1u) << AllWarnings(s);
  // The spot light: finite radiance, a valid cone; the negative point light is no light.
  int spots = 0, points = 0;
  for (const Light& l : s.lights) {
    EXPECT_TRUE(std::isfinite(l.power) && l.power >= 0) << l.power;
    EXPECT_TRUE(std::isfinite(l.radiance.x) && std::isfinite(l.radiance.y)) << l.radiance.x;
    if (l.type == SL_LIGHT_SPOT) {
      ++spots;
      EXPECT_EQ(l.radiance.y, 0.f);  // colour -1 clamped to 0
      EXPECT_GT(l.radiance.x, 0.f);
      EXPECT_TRUE(std::isfinite(l.cos_inner) && std::isfinite(l.cos_outer));
      EXPECT_GE(l.cos_inner, l.cos_outer);  // inner 2 clamped to outer (1e-6)
    }
    if (l.type == SL_LIGHT_POINT) ++points;
  }
  EXPECT_EQ(spots, 1);
  EXPECT_EQ(points, 0);
  EXPECT_EQ(CountWarnings(s, "out-of-range light value(s)"), 1u) << AllWarnings(s);
}

TEST(SceneLoader, FromMemoryMatchesFileAndReadsNoFiles) {
  std::string dir = TempDir();
  MiniGltf g = Quad();
  const std::string json = g.Json();
  Scene a = LoadScene(Write(dir, "quad.gltf", json), {});
  Scene b = LoadSceneFromMemory("mem", reinterpret_cast<const unsigned char*>(json.data()),
                                json.size(), {});
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (size_t t = 0; t < a.triangles.size(); ++t)
    EXPECT_EQ(std::memcmp(&a.triangles[t], &b.triangles[t], sizeof(Triangle)), 0);
  EXPECT_EQ(b.path, "mem");
  // An external buffer: read relative to base_dir, refused without one.
  g.buffer_uri = "quad.bin";
  std::vector<uint8_t> bin = g.Bin();
  std::ofstream(dir + "/quad.bin", std::ios::binary)
      .write(reinterpret_cast<const char*>(bin.data()), long(bin.size()));
  const std::string ext = g.Json();
  const auto* p = reinterpret_cast<const unsigned char*>(ext.data());
  EXPECT_EQ(LoadSceneFromMemory("mem", p, ext.size(), {}, dir).triangles.size(), 2u);
  try {
    LoadSceneFromMemory("mem", p, ext.size(), {});
    ADD_FAILURE() << "read an external file from memory";
  } catch (const SceneError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("mem: ", 0), 0u) << e.what();
  }
  EXPECT_THROW(LoadSceneFromMemory("mem", nullptr, 0, {}), SceneError);
}

TEST(SceneLoader, FuzzRegressionInputsAreHandled) {
  // Inputs the fuzz target found (tests/fuzz/regressions), each with what must happen:
  // refused with a one-line error naming it and saying the problem, or loaded with a
  // given number of triangles. A new input needs its line here.
  struct Outcome {
    const char* file;
    const char* error;  // part of the message; nullptr: it loads
    size_t triangles;
  };
  const Outcome outcomes[] = {
      {"glb-bin-chunk-overrun.glb", "truncated glTF binary (the BIN chunk of 52 bytes does not fit in 420)", 0},
      {"node-instance-bomb.gltf", "node instances (absurd size)", 0},
  };
  const std::string folder = test::SourceDir() + "/tests/fuzz/regressions";
  size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator(folder)) {
    if (!e.is_regular_file() || e.path().filename() == "README.md") continue;
    const std::string name = e.path().filename().string();
    const Outcome* want = nullptr;
    for (const Outcome& o : outcomes)
      if (name == o.file) want = &o;
    if (!want) {
      ADD_FAILURE() << name << ": a regression input with no stated outcome";
      continue;
    }
    std::ifstream in(e.path(), std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    LoadOptions o;
    o.env_white = true;
    try {
      Scene s = LoadSceneFromMemory(name, reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), o);
      EXPECT_EQ(want->error, nullptr) << name << " loaded; it must be refused with '" << want->error << "'";
      if (!want->error) EXPECT_EQ(s.triangles.size(), want->triangles) << name;
    } catch (const SceneError& err) {
      const std::string m = err.what();
      ASSERT_NE(want->error, nullptr) << name << " must load, refused: " << m;
      EXPECT_EQ(m.rfind(name + ": ", 0), 0u) << m;
      EXPECT_NE(m.find(want->error), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
    ++n;
  }
  EXPECT_EQ(n, std::size(outcomes)) << "inputs missing from " << folder;
}


}  // namespace
}  // namespace selmlt
