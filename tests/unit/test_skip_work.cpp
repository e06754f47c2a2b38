// "Skip what a scene doesn't need" (issue 7), for device memory: each method allocates
// the film layers it writes and nothing else, and the selective method allocates nothing
// of MMLT's when its mask finds no hard pixel. Counted at the one place every device
// buffer is made (AllocatedBytes), so an allocation added anywhere shows up here.
#include <gtest/gtest.h>

#include <selmlt/render.h>
#include <selmlt/scene.h>

#include <map>
#include <string>

#include "cl/device_calls.h"
#include "render/film.h"
#include "test_support.h"

using namespace selmlt;

namespace {

struct Allocation {
  size_t bytes = 0;  // counted by AllocateBuffer
  long chains = 0;
};

Allocation Measure(const std::string& method, void (*adjust)(RenderSettings&, const Scene&) = nullptr) {
  LoadOptions lo;
  lo.width = lo.height = 32;
  Scene scene = LoadScene(test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf", lo);
  RenderSettings st;
  st.method = method;
  st.progress = false;
  if (method == "mmlt" || method == "mis")
    st.mutations_per_pixel = 2;
  else
    st.spp = method == "selective" ? 20 : 2;
  if (adjust) adjust(st, scene);
  size_t before = AllocatedBytes();
  RenderResult r = Render(scene, st);
  EXPECT_EQ(AllocatedBytes() - before, r.stats.device_bytes) << method;
  return {AllocatedBytes() - before, r.stats.mmlt.chains};
}

}  // namespace

TEST(SkipWork, EachMethodAllocatesOnlyTheLayersItWrites) {
  const size_t layer = 32 * 32 * sizeof(sl_float4);
  std::map<std::string, Allocation> a;
  for (const char* m : {"pt", "lt", "ibpt", "mmlt"}) {
    a[m] = Measure(m);
  }
  // pt writes the camera film (2 layers), lt the splat film (2 layers): the same size; ibpt
  // both. Neither pt nor lt nor ibpt allocates anything of MMLT's.
  EXPECT_EQ(a["pt"].bytes, a["lt"].bytes);
  EXPECT_EQ(a["ibpt"].bytes, a["pt"].bytes + 2 * layer);
  EXPECT_EQ(a["pt"].chains, 0);
  // MMLT: the splat film plus its chains, bootstrap and normalisation; no camera film.
  EXPECT_GT(a["mmlt"].chains, 0);
  EXPECT_GT(a["mmlt"].bytes, a["lt"].bytes);
}

TEST(SkipWork, SelectiveWithNoHardPixelAllocatesNothingOfMmlt) {
  Allocation ibpt = Measure("ibpt");
  // Every material to OMC: the mask has no hard pixel.
  Allocation omc_only = Measure("selective", [](RenderSettings& st, const Scene& s) {
    for (const std::string& m : s.material_names) st.overrides.push_back({m, false});
  });
  EXPECT_EQ(omc_only.chains, 0);
  EXPECT_EQ(omc_only.bytes, ibpt.bytes) << "the selective method allocated more than its OMC method needs";
}
