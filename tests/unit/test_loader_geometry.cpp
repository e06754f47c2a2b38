// The loader keeps real geometry wherever it is (issue 21): a triangle is degenerate by
// float resolution at its own coordinates, not at the scale of the scene's bounds, so a
// few stray far vertices drop nothing else; and a file of another glTF major version, or
// one that needs a newer minor version than 2.0, is refused as the specification asks.
#include <gtest/gtest.h>

#include <selmlt/scene.h>

#include <filesystem>
#include <string>
#include <vector>

#include "mini_gltf.h"
#include "test_support.h"

using namespace selmlt;

namespace {

// A unit quad of two triangles at (x0, 0, 0), emissive.
void AddQuad(test::MiniGltf& g, float x0, float size) {
  const uint32_t base = uint32_t(g.positions.size() / 3);
  for (float v : {x0, 0.f, 0.f, x0 + size, 0.f, 0.f, x0 + size, size, 0.f, x0, size, 0.f}) g.positions.push_back(v);
  for (uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) g.indices.push_back(base + i);
}

std::string Warnings(const Scene& s) {
  std::string all;
  for (const std::string& w : s.warnings) all += w + "\n";
  return all;
}

std::string WithAsset(const std::string& json, const std::string& asset) {
  const std::string from = "\"asset\":{\"version\":\"2.0\"}";
  std::string j = json;
  const size_t p = j.find(from);
  EXPECT_NE(p, std::string::npos);
  return j.replace(p, from.size(), "\"asset\":" + asset);
}

std::string LoadError(const std::string& path) {
  try {
    LoadScene(path, {});
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(LoaderGeometry, StrayFarVerticesDropNoRealTriangle) {
  const std::string dir = test::TempDir();
  // 100 small quads of 1 mm (area 5e-7 per triangle) near the origin, and one quad of
  // 1 m 1e5 m away: relative to the bounds (half-diagonal 5e4, (1e-7 r)^2 = 2.5e-5) every
  // small triangle read as degenerate before; each is far above resolution where it is.
  test::MiniGltf g;
  for (int i = 0; i < 100; ++i) AddQuad(g, 0.01f * float(i), 1e-3f);
  AddQuad(g, 1e5f, 1.0f);
  Scene s = LoadScene(test::Write(dir, "stray.gltf", g.Json()), {});
  EXPECT_EQ(s.triangles.size(), 202u) << Warnings(s);
  for (const std::string& w : s.warnings) EXPECT_EQ(w.find("degenerate"), std::string::npos) << w;
}

TEST(LoaderGeometry, SliversBelowResolutionWhereTheyAreAreDroppedWithTheirShare) {
  const std::string dir = test::TempDir();
  // At 1e5 float spacing is 0.0078: a triangle 1e-4 high is below resolution there (an
  // intersection errs by more than its height), while the same shape at 2 is not.
  test::MiniGltf g;
  AddQuad(g, 0.f, 1.f);
  const uint32_t b = uint32_t(g.positions.size() / 3);
  for (float v : {1e5f, 0.f, 0.f, 1e5f + 1.f, 0.f, 0.f, 1e5f + 0.5f, 1e-4f, 1e-4f}) g.positions.push_back(v);
  for (uint32_t i : {0u, 1u, 2u}) g.indices.push_back(b + i);
  for (float v : {2.f, 0.f, 0.f, 3.f, 0.f, 0.f, 2.5f, 1e-4f, 0.f}) g.positions.push_back(v);
  for (uint32_t i : {3u, 4u, 5u}) g.indices.push_back(b + i);
  Scene s = LoadScene(test::Write(dir, "slivers.gltf", g.Json()), {});
  EXPECT_EQ(s.triangles.size(), 3u) << Warnings(s);
  // One of four: the warning names the share.
  EXPECT_NE(Warnings(s).find("dropped 1 degenerate (zero-area) triangle(s), 1 of them emissive (25 % of the triangles)"),
            std::string::npos)
      << Warnings(s);
}

TEST(LoaderGeometry, OtherMajorVersionsAndNewerMinVersionsAreRefused) {
  const std::string dir = test::TempDir();
  test::MiniGltf g;
  AddQuad(g, 0.f, 1.f);
  const std::string json = g.Json();
  struct Case {
    const char* asset;
    const char* error;  // "" = loads
  } cases[] = {
      {R"({"version":"2.0"})", ""},
      {R"({"version":"2.1"})", ""},  // a later minor version is read as 2.0 (the spec's forward compatibility)
      {R"({"version":"2.0","minVersion":"2.0"})", ""},
      {R"({"version":"3.0"})", "is glTF 3.0 (only glTF 2.x is read)"},
      {R"({"version":"1.0"})", "is glTF 1.0 (only glTF 2.x is read)"},
      {R"({"version":"2.1","minVersion":"2.1"})", "requires glTF 2.1 (asset.minVersion; this reader reads 2.0)"},
      {R"({"version":"two"})", "asset.version \"two\" is not MAJOR.MINOR"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const std::string path = test::Write(dir, "v" + std::to_string(i++) + ".gltf", WithAsset(json, c.asset));
    const std::string err = LoadError(path);
    if (*c.error == 0) {
      EXPECT_EQ(err, "") << c.asset;
    } else {
      EXPECT_NE(err.find(path + ": " + c.error), std::string::npos) << c.asset << ": " << err;
    }
  }
  // The CLI: exit 2, one line naming the file.
  const std::string v3 = test::Write(dir, "three.gltf", WithAsset(json, R"({"version":"3.0"})"));
  test::CliRun r = test::RunSelmlt("render " + v3 + " -o " + dir + "/out.exr --spp 1 --width 8 --height 8");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(r.err, "error: " + v3 + ": is glTF 3.0 (only glTF 2.x is read)\n");
  EXPECT_FALSE(std::filesystem::exists(dir + "/out.exr"));
}
