// "Skip what a scene doesn't need" (issue 7), for device memory: each method allocates
// the film layers it writes and nothing else, and the selective method allocates nothing
// of MMLT's when its mask finds no hard pixel. Counted at the one place every device
// buffer is made (AllocatedBytes), so an allocation added anywhere shows up here.
#include <gtest/gtest.h>

#include <selmlt/render.h>
#include <selmlt/scene.h>

#include <algorithm>
#include <map>
#include <string>

#include "accel/bvh.h"
#include "cl/device_calls.h"
#include "render/device_scene.h"
#include "render/film.h"
#include "test_support.h"

using namespace selmlt;

namespace {

constexpr int kSize = 32;

struct Allocation {
  size_t bytes = 0;  // counted by AllocateBuffer
  long chains = 0;
  size_t chain_bytes = 0;  // MMLT's chains and their coordinates, from their counts
  size_t scene = 0;        // what the scene and the G-buffer take, from their sizes on the host
};

// The device bytes of the scene's arrays as device_scene.cpp uploads them (each at least
// 16 bytes) and of the G-buffer every method writes: from the host's sizes, not from the
// counter, so that the counter is checked against an independent figure.
size_t SceneAndGBufferBytes(const Scene& s) {
  auto b = [](size_t bytes) { return std::max<size_t>(bytes, 16); };
  const Bvh bvh = BuildBvh(s.triangles);
  return b(bvh.nodes.size() * sizeof(BvhNode)) + b(s.triangles.size() * sizeof(Triangle)) +
         b(s.triangle_info.size() * sizeof(TriangleInfo)) + b(s.vertices.size() * sizeof(Vertex)) +
         b(s.materials.size() * sizeof(Material)) + b(s.textures.size() * sizeof(TextureInfo)) +
         b(s.texels.size() * sizeof(sl_uint)) + b(s.lights.size() * sizeof(Light)) + b(LightCdf(s).size() * sizeof(float)) +
         b(s.env_map.size() * sizeof(float)) +
         b(sizeof(SceneGlobals)) + b(sizeof(Camera)) + size_t(kSize) * kSize * sizeof(GBufferTexel);
}

Allocation Measure(const std::string& method, void (*adjust)(RenderSettings&, const Scene&) = nullptr) {
  LoadOptions lo;
  lo.width = lo.height = kSize;
  Scene scene = LoadScene(test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf", lo);
  RenderSettings st;
  st.method = ParseMethod(method);
  st.progress = false;
  if (method == "mmlt" || method == "mis")
    st.mutations_per_pixel = 2;
  else
    st.spp = method == "selective" ? 20 : 2;
  if (adjust) adjust(st, scene);
  const size_t scene_bytes = SceneAndGBufferBytes(scene);
  size_t before = AllocatedBytes();
  RenderResult r = Render(scene, st);
  const size_t bytes = AllocatedBytes() - before;
  EXPECT_EQ(bytes, r.stats.device_bytes) << method << ": the render's own figure";
  return {bytes, r.stats.mmlt.chains, r.stats.mmlt.device_bytes, scene_bytes};
}

}  // namespace

TEST(SkipWork, EachMethodAllocatesOnlyTheLayersItWrites) {
  const size_t layer = size_t(kSize) * kSize * sizeof(sl_float4);
  std::map<std::string, Allocation> a;
  for (const char* m : {"pt", "lt", "ibpt", "mmlt"}) {
    a[m] = Measure(m);
  }
  // pt writes the camera film (2 layers), lt the splat film (2 layers), ibpt both: each
  // the scene, the G-buffer and its layers, to the byte. Planted: a third camera layer
  // allocated (film.cpp) made pt and ibpt 16 KiB over.
  EXPECT_EQ(a["pt"].bytes, a["pt"].scene + 2 * layer);
  EXPECT_EQ(a["lt"].bytes, a["lt"].scene + 2 * layer);
  EXPECT_EQ(a["ibpt"].bytes, a["ibpt"].scene + 4 * layer);
  EXPECT_EQ(a["pt"].chains, 0);
  // MMLT: the splat film, its chains (counted from their number and sizes) and more (the
  // bootstrap, the normalisation), but no camera film.
  EXPECT_GT(a["mmlt"].chains, 0);
  EXPECT_GT(a["mmlt"].chain_bytes, 0u);
  EXPECT_GT(a["mmlt"].bytes, a["mmlt"].scene + 2 * layer + a["mmlt"].chain_bytes);
}

TEST(SkipWork, SelectiveWithNoHardPixelAllocatesNothingOfMmlt) {
  // Every material to OMC: the mask has no hard pixel. Its OMC method (ibpt) then needs
  // what ibpt alone does: the scene, the G-buffer and four layers.
  const size_t layer = size_t(kSize) * kSize * sizeof(sl_float4);
  Allocation omc_only = Measure("selective", [](RenderSettings& st, const Scene& s) {
    for (const std::string& m : s.material_names) st.overrides.push_back({m, false});
  });
  EXPECT_EQ(omc_only.chains, 0);
  EXPECT_EQ(omc_only.bytes, omc_only.scene + 4 * layer) << "the selective method allocated more than its OMC method needs";
}
