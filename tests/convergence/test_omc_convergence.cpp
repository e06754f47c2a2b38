// Path tracing, light tracing and IBPT are independent estimators of the same image: they
// must agree with each other, layer by layer (direct, indirect), and with Tungsten's
// references. Each method renders kRenders times with different seeds, so that the
// variance of every pixel is measured (the renders' sample variance), not assumed; block
// means are then compared by their z-scores.
#include <gtest/gtest.h>

#include <selmlt/image.h>
#include <selmlt/render.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "checked_render.h"
#include "scene_builder.h"
#include "test_support.h"

using selmlt::test::SceneEdit;

using namespace selmlt;

namespace {

enum class Layer { kDirect, kIndirect, kAll };
const char* LayerName(Layer l) { return l == Layer::kDirect ? "direct" : l == Layer::kIndirect ? "indirect" : "all"; }

// The mean of kRenders independent renders and, per pixel value, the variance of that mean.
struct Estimate {
  Image direct, indirect, all;
  Image var_direct, var_indirect, var_all;
  std::vector<GBufferTexel> gbuffer;
  const Image& Mean(Layer l) const { return l == Layer::kDirect ? direct : l == Layer::kIndirect ? indirect : all; }
  const Image& Var(Layer l) const {
    return l == Layer::kDirect ? var_direct : l == Layer::kIndirect ? var_indirect : var_all;
  }
};

// Four renders, not two: a variance from two renders has one degree of freedom per pixel,
// and for heavy-tailed estimators (caustics, longer light sub-paths) a block whose renders
// all missed its rare bright samples then reads a variance far too small, which moved the
// median z^2 by more than the seeds' spread (bench/RESULTS.md, "Russian roulette's gain").
constexpr int kRenders = 4;

Estimate RenderRepeated(const std::string& path, const std::string& method, long spp, int size, uint32_t seed,
                        const SceneEdit& edit = nullptr, Sampler sampler = Sampler::kSobol) {
  std::vector<RenderResult> r(kRenders);
  for (int i = 0; i < kRenders; ++i) {
    RenderSettings st;
    st.method = ParseMethod(method);
    st.sampler = sampler;
    st.spp = spp;
    st.seed = seed + 7919u * uint32_t(i);
    st.progress = false;
    r[i] = test::CheckedRender(path, size, st, edit);
  }
  Estimate e;
  e.gbuffer = r[0].gbuffer;
  auto combine = [&](auto layer, Image* mean, Image* var) {
    std::vector<Image> x;
    for (const RenderResult& ri : r) x.push_back(layer(ri));
    *mean = x[0];
    *var = x[0];
    for (size_t i = 0; i < x[0].data.size(); ++i) {
      double m = 0, q = 0;
      for (const Image& xi : x) m += xi.data[i];
      m /= kRenders;
      for (const Image& xi : x) q += (xi.data[i] - m) * (xi.data[i] - m);
      mean->data[i] = float(m);
      var->data[i] = float(q / (kRenders - 1) / kRenders);  // of the mean
    }
  };
  combine([](const RenderResult& a) { return a.direct; }, &e.direct, &e.var_direct);
  combine([](const RenderResult& a) { return a.indirect; }, &e.indirect, &e.var_indirect);
  combine([](const RenderResult& a) { return a.Combined(); }, &e.all, &e.var_all);
  return e;
}

struct Agreement {
  double median_z2 = 0;    // median squared z-score of block means (0.455 for a normal z)
  double tail = 0;         // fraction of block values with |z| > 4
  double global_z = 0;     // z-score of the difference of the means over all used blocks
  double mean_ratio = 0;   // mean of A over mean of B on the used blocks
  size_t blocks = 0;
};

// Compares 4x4 block means of a and b over the blocks `use` accepts (block x, y). The
// variance of a block mean is the sum of its pixels' variances over 16^2 (pixels are
// independent); var_b may be a constant relative variance for a reference image.
Agreement Compare(const Image& a, const Image& var_a, const Image& b, std::function<double(int, int, int)> var_b,
                  std::function<bool(int, int)> use) {
  const int B = 4;
  Agreement g;
  std::vector<double> z2;
  double diff = 0, var_diff = 0, sa = 0, sb = 0;
  for (int by = 0; by < a.height / B; ++by)
    for (int bx = 0; bx < a.width / B; ++bx) {
      if (!use(bx, by)) continue;
      for (int c = 0; c < 3; ++c) {
        double ma = 0, mb = 0, va = 0, vb = 0;
        for (int y = by * B; y < by * B + B; ++y)
          for (int x = bx * B; x < bx * B + B; ++x) {
            ma += a.at(x, y, c);
            mb += b.at(x, y, c);
            va += var_a.at(x, y, c);
            vb += var_b(x, y, c);
          }
        ma /= B * B;
        mb /= B * B;
        va /= B * B * B * B;
        vb /= B * B * B * B;
        // Blocks that are black in both (outside the box, no light) say nothing.
        if (ma == 0 && mb == 0) continue;
        z2.push_back((ma - mb) * (ma - mb) / (va + vb + 1e-20));
        diff += ma - mb;
        var_diff += va + vb;
        sa += ma;
        sb += mb;
        ++g.blocks;
      }
    }
  if (z2.empty()) return g;
  std::sort(z2.begin(), z2.end());
  g.median_z2 = z2[z2.size() / 2];
  g.tail = double(z2.end() - std::upper_bound(z2.begin(), z2.end(), 16.0)) / double(z2.size());
  g.global_z = diff / std::sqrt(var_diff + 1e-30);
  g.mean_ratio = sa / sb;
  return g;
}

// Agreement of two estimates of the same scene. Caustics and glints of a small lamp in
// glass make some estimators heavy-tailed (a block's rare bright samples may be missing
// from every render, and then its measured variance is too small), so the statistics are
// robust ones: the median of z^2 over all block values (0.455 for a normal z, a little
// more for the t-distribution of 96 degrees of freedom that the measured variances give;
// a bias common to the blocks moves it, and 0.7 is 4 standard errors of the median of
// 500 values above 0.47), the fraction of |z| > 4 (6e-5 for a normal z), and the z of
// the difference of the whole-image means.
void ExpectAgree(const Estimate& a, const char* na, const Estimate& b, const char* nb, Layer layer,
                 std::function<bool(int, int)> use, const std::string& scene) {
  const Image& vb = b.Var(layer);
  Agreement g = Compare(a.Mean(layer), a.Var(layer), b.Mean(layer),
                        [&](int x, int y, int c) { return double(vb.at(x, y, c)); }, use);
  std::printf("%s %s: %s vs %s: %zu block values, median z^2 %.3f, |z| > 4: %.4f, global z %.2f, mean ratio %.5f\n",
              scene.c_str(), LayerName(layer), na, nb, g.blocks, g.median_z2, g.tail, g.global_z, g.mean_ratio);
  ASSERT_GT(g.blocks, 200u);
  EXPECT_LT(g.median_z2, 0.7) << scene << " " << LayerName(layer) << ": " << na << " vs " << nb;
  EXPECT_LT(g.tail, 0.02) << scene << " " << LayerName(layer) << ": " << na << " vs " << nb;
  EXPECT_LT(std::fabs(g.global_z), 4.5) << scene << " " << LayerName(layer) << ": " << na << " vs " << nb;
}

// Blocks that light tracing renders in full: no pixel in the block or next to it has its
// centre on a delta surface (the G-buffer flag). The ring matters: a pixel whose centre
// sees the floor beside a glass sphere still sees the sphere over part of its area, which
// light tracing leaves black (2 % of the indirect light of CornellBox-Sphere's floor).
std::function<bool(int, int)> ReachableByLightTracing(const Estimate& e, int width) {
  return [&e, width](int bx, int by) {
    const int height = int(e.gbuffer.size()) / width;
    for (int y = std::max(0, by * 4 - 1); y < std::min(height, by * 4 + 5); ++y)
      for (int x = std::max(0, bx * 4 - 1); x < std::min(width, bx * 4 + 5); ++x)
        if (e.gbuffer[size_t(y) * width + x].flags & SL_GB_DELTA_CAMERA_VERTEX) return false;
    return true;
  };
}

// Samples per pixel per render for each method. `pt_layers` says which layers path
// tracing is held to: where the light arrives through smooth glass from a small lamp
// (the glass torus), its caustic estimator is so heavy-tailed that no test budget
// converges it (median z^2 2.9 against IBPT at 4096 spp at 48x48), which is the reason
// the other two methods exist; there it is checked on the direct layer only, and away
// from the lamp's glints in the glass (camera -> glass -> lamp, for which PT and IBPT use
// the same camera-path estimator, equally heavy-tailed).
// `pt_sees_more`: on pixels that see a delta surface the path tracer reaches light that the
// other two cannot (a point light behind a thin wall, seen through glass: every edge of
// such a path meets a delta vertex but the one next-event rays cross), so there it is
// held to nothing.
void MethodsAgree(const std::string& path, const std::string& name, int size, long pt_spp, long lt_spp, long ibpt_spp,
                  std::vector<Layer> pt_layers = {Layer::kDirect, Layer::kIndirect, Layer::kAll},
                  const SceneEdit& edit = nullptr, bool pt_sees_more = false) {
  Estimate pt = RenderRepeated(path, "pt", pt_spp, size, 101, edit);
  Estimate lt = RenderRepeated(path, "lt", lt_spp, size, 202, edit);
  Estimate ibpt = RenderRepeated(path, "ibpt", ibpt_spp, size, 303, edit);
  std::function<bool(int, int)> all = [](int, int) { return true; };
  std::function<bool(int, int)> reachable = ReachableByLightTracing(lt, size);
  for (Layer layer : {Layer::kDirect, Layer::kIndirect, Layer::kAll}) {
    ExpectAgree(lt, "lt", ibpt, "ibpt", layer, reachable, name);
    if (std::find(pt_layers.begin(), pt_layers.end(), layer) == pt_layers.end()) continue;
    ExpectAgree(pt, "pt", ibpt, "ibpt", layer, pt_layers.size() == 3 && !pt_sees_more ? all : reachable, name);
    ExpectAgree(lt, "lt", pt, "pt", layer, reachable, name);
  }
}

}  // namespace

TEST(MethodsAgree, ProjectCornellBox) {
  MethodsAgree(test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf", "cornell-box", 64, 128, 128, 64);
}

// Punctual lights (emission sampled from a point and from a cone, no camera path can hit
// them) beside the box's area light: a point light under the ceiling and a spot aimed at
// the floor, which carries most of the power (a 5 % error in the spot's emission pdf
// moves light tracing by 1.8 %, global z -11: checked by breaking it on purpose).
TEST(MethodsAgree, PunctualLightsInTheCornellBox) {
  auto add_lights = [](Scene& scene) {
    float lo[3], hi[3];
    for (int k = 0; k < 3; ++k) lo[k] = scene.bounds_min[k], hi[k] = scene.bounds_max[k];
    const float cx = 0.5f * (lo[0] + hi[0]), cz = 0.5f * (lo[2] + hi[2]), h = hi[1] - lo[1];
    Light point{};
    point.type = SL_LIGHT_POINT;
    point.triangle = -1;
    point.position = {cx - 0.2f * h, lo[1] + 0.75f * h, cz, 1};
    point.radiance = {1.0f * h * h, 0.9f * h * h, 0.8f * h * h, 0};
    Light spot = point;
    spot.type = SL_LIGHT_SPOT;
    spot.position = {cx + 0.2f * h, lo[1] + 0.8f * h, cz, 1};
    spot.direction = {0.3f, -1.0f, 0.1f, 0};
    float len = std::sqrt(0.3f * 0.3f + 1.0f + 0.1f * 0.1f);
    spot.direction = {0.3f / len, -1.0f / len, 0.1f / len, 0};
    spot.radiance = {18.0f * h * h, 20.0f * h * h, 24.0f * h * h, 0};
    spot.cos_inner = std::cos(0.35f);
    spot.cos_outer = std::cos(0.6f);
    scene.lights.push_back(point);
    scene.lights.push_back(spot);
    scene.features |= kFeaturePunctualLights;
    FinalizeLights(scene);
  };
  MethodsAgree(test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf", "cornell-box+punctual", 64, 128, 128, 64,
               {Layer::kDirect, Layer::kIndirect, Layer::kAll}, add_lights);
}

// The two sample sources (--sampler) estimate the same image: the hashed numbers against
// the Sobol points (the default, which every other test here renders with), per method.
TEST(SamplersAgree, HashAndSobolInTheCornellBox) {
  const std::string path = test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf";
  std::function<bool(int, int)> all = [](int, int) { return true; };
  for (const char* method : {"pt", "lt", "ibpt"}) {
    Estimate sobol = RenderRepeated(path, method, 128, 64, 404);
    Estimate hash = RenderRepeated(path, method, 128, 64, 505, nullptr, Sampler::kHash);
    for (Layer layer : {Layer::kDirect, Layer::kIndirect, Layer::kAll})
      ExpectAgree(sobol, (std::string(method) + " sobol").c_str(), hash, (std::string(method) + " hash").c_str(), layer,
                  all, "cornell-box");
    // What the points are for: at equal samples, a lower variance of the direct light
    // (measured at 128 spp: PT 0.014, IBPT 0.67, LT 0.80 of the hash source's; IBPT's and
    // LT's splats land on other pixels than the one whose points made them).
    double vs = 0, vh = 0;
    for (size_t i = 0; i < sobol.var_direct.data.size(); ++i) vs += sobol.var_direct.data[i], vh += hash.var_direct.data[i];
    std::printf("cornell-box %s: direct light's variance, sobol / hash = %.3f\n", method, vs / vh);
    if (std::string(method) == "pt") EXPECT_LT(vs / vh, 0.2);
    if (std::string(method) == "ibpt") EXPECT_LT(vs / vh, 0.85);
  }
}

// Lanterns of thin smooth glass hanging in the Cornell box. The path tracer's next-event
// rays cross thin walls (integrators/shadow_query.h), so a point light in a lantern lights
// the room in PT, which no BSDF-sampled path can reach; light tracing and IBPT sample the
// glass. `x` is the lantern's place across the box (-1..1); `ior` 1 makes walls without
// Fresnel reflection: a point light's light reflected inside the glass on its way out is
// light the path tracer cannot reach at all (its paths would end on the point through a
// mirror), so the point light's lantern has none, and the area light's has ior 1.5, where
// PT's BSDF-sampled paths reach it through the reflections and the glass (weighed against
// the crossing next-event rays). Seen through the glass, the point light's light on the
// room is PT's alone (MethodsAgree's pt_sees_more; measured: IBPT 1.4 % darker overall).
SceneEdit AddLantern(float x, float ior, float intensity, float emission) {
  return [=](Scene& scene) {
    const float h = scene.bounds_max[1] - scene.bounds_min[1];
    const float c[3] = {0.5f * (scene.bounds_min[0] + scene.bounds_max[0]) + 0.25f * x * h,
                        scene.bounds_min[1] + 0.7f * h, 0.5f * (scene.bounds_min[2] + scene.bounds_max[2]) + 0.1f * h};
    const float tint[3] = {0.95f, 0.85f, 0.7f};
    test::AddThinGlassLantern(scene, c, 0.08f * h, tint, ior, intensity * h * h, emission);
  };
}

TEST(MethodsAgree, ThinGlassLanternsInTheCornellBox) {
  const SceneEdit point = AddLantern(-1, 1.0f, 0.15f, 0), area = AddLantern(0.6f, 1.5f, 0, 60);
  MethodsAgree(test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf", "cornell-box+lanterns", 64, 128, 128, 64,
               {Layer::kDirect, Layer::kIndirect, Layer::kAll}, [&](Scene& scene) {
                 point(scene);
                 area(scene);
               },
               true);
}

// The path tracer with and without its shadow rays crossing thin walls, where both
// converge (a lantern's area light: BSDF sampling through the glass reaches it): the same
// image, the crossing one with less variance in the light the lantern casts.
TEST(ThinShades, PathTracingCrossesThemWithoutBias) {
  const std::string path = test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf";
  const SceneEdit lantern = AddLantern(0.6f, 1.5f, 0, 60);
  const SceneEdit blocked = [&](Scene& scene) {
    lantern(scene);
    scene.features &= ~kFeatureThinShades;
  };
  Estimate crossing = RenderRepeated(path, "pt", 128, 64, 606, lantern);
  Estimate stopping = RenderRepeated(path, "pt", 512, 64, 707, blocked);
  std::function<bool(int, int)> all = [](int, int) { return true; };
  for (Layer layer : {Layer::kDirect, Layer::kIndirect, Layer::kAll})
    ExpectAgree(crossing, "pt crossing", stopping, "pt stopping", layer, all, "cornell-box+lantern");
  double vc = 0, vs = 0;
  for (size_t i = 0; i < crossing.var_indirect.data.size(); ++i)
    vc += crossing.var_indirect.data[i], vs += stopping.var_indirect.data[i];
  std::printf("cornell-box+lantern pt: indirect variance, crossing at 128 spp / stopping at 512 = %.3f\n", vc / vs);
}

// KHR_materials_anisotropy and KHR_materials_sheen, rendered by estimators that use their
// BSDF in different ways (PT: radiance, samples and next-event evaluation; LT: importance
// and connections to the camera; IBPT: both and their reverse pdfs): the tall block becomes
// brushed gold (strength 0.8, turned 30 degrees, its tangent from uvs on four faces and an
// arbitrary frame on the top and bottom, which have none), the short block grey velvet.
TEST(MethodsAgree, AnisotropyAndSheenInTheCornellBox) {
  const SceneEdit brushed_and_velvet = [](Scene& scene) {
    Material brushed = scene.materials[0], velvet = scene.materials[0];
    brushed.base_color = {0.95f, 0.8f, 0.5f, 1};
    brushed.metallic = 1;
    brushed.roughness = 0.25f;
    brushed.anisotropy = {0.8f, std::cos(0.5236f), std::sin(0.5236f), 0};
    velvet.base_color = {0.5f, 0.5f, 0.55f, 1};
    velvet.sheen = {0.9f, 0.5f, 0.7f, 0.4f};
    const int b = int(scene.materials.size());
    scene.materials.push_back(brushed);
    scene.materials.push_back(velvet);
    scene.material_names.push_back("brushed");
    scene.material_names.push_back("velvet");
    for (TriangleInfo& t : scene.triangle_info) {
      const std::string& object = scene.objects[size_t(t.object)].name;
      if (object.find("tall-block") != std::string::npos) {
        t.material = b;
        t.flags |= SL_TRI_HAS_UV0;
        for (int k = 0; k < 3; ++k) {
          Vertex& v = scene.vertices[size_t(t.v[k])];
          const Triangle& tri = scene.triangles[size_t(&t - scene.triangle_info.data())];
          const float p[3] = {tri.v0.x + (k == 1 ? tri.e1.x : k == 2 ? tri.e2.x : 0.0f),
                              tri.v0.y + (k == 1 ? tri.e1.y : k == 2 ? tri.e2.y : 0.0f),
                              tri.v0.z + (k == 1 ? tri.e1.z : k == 2 ? tri.e2.z : 0.0f)};
          v.uv = {p[0] + p[2], p[1], 0, 0};
        }
      } else if (object.find("short-block") != std::string::npos) {
        t.material = b + 1;
      }
    }
    scene.features |= kFeatureAnisotropy | kFeatureSheen | kFeatureMetal;
  };
  MethodsAgree(test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf", "cornell-box+brushed+velvet", 64, 128, 128,
               64, {Layer::kDirect, Layer::kIndirect, Layer::kAll}, brushed_and_velvet);
}

// Caustics through smooth glass on a floor, the glass dispersive (KHR_materials_dispersion,
// Abbe number 6.7): rainbow caustics, whose wavelength the light sub-paths of LT and IBPT
// carry to the floor and IBPT's camera sub-paths bring back through the glass; each colour's
// caustic must be where the other methods put it. (The torus without dispersion takes the
// same steps but the wavelength's; CornellBox-Sphere below has plain glass.)
TEST(MethodsAgree, DispersiveGlassTorus) {
  const SceneEdit dispersive = [](Scene& s) { test::MakeGlassDispersive(s, 3.0f); };
  MethodsAgree(test::SourceDir() + "/scenes/glass-torus/glass-torus.gltf", "glass-torus+dispersion", 64, 256, 256, 128,
               {Layer::kDirect}, dispersive);
}

// The caustic under a smooth glass sphere, a mirror sphere: light tracing leaves the
// spheres' pixels black, IBPT renders them.
TEST(MethodsAgree, SharedCornellBoxSphere) {
  MethodsAgree(test::SharedDir() + "/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf", "CornellBox-Sphere", 64,
               1024, 128, 64);
}

// LT and IBPT against Tungsten's converged BDPT renders (../shared/refs), whose own noise
// is given in refs/README.md as a relMSE per 128x128 pixel (var = relMSE (R^2 + 0.01)).
// At 64x64: the 128x128 reference in 2x2 block means is exactly a 64x64 render with a
// one-pixel box filter, its noise a quarter of that per pixel; a 4x4 block here holds
// as many samples as one at 128x128 did (so the same noise), over four times the area.
class TungstenReference : public ::testing::TestWithParam<const char*> {};

TEST_P(TungstenReference, LightTracingAndIbptMatch) {
  const std::string method = GetParam();
  constexpr int kSize = 64;
  struct Case {
    const char* scene;
    const char* ref;
    double ref_relmse;  // per pixel at 128x128
  } cases[] = {{"/scenes/conv-cornell-box-measured/cornell-box.gltf", "/refs/cornell-box-tungsten-128.exr", 2.9e-5},
               {"/scenes/conv-CornellBox-Sphere/CornellBox-Sphere.gltf", "/refs/CornellBox-Sphere-tungsten-128.exr",
                5.1e-5}};
  for (const Case& c : cases) {
    const std::string dir = test::SharedDir();
    Image ref = BlockMean(ReadImage(dir + c.ref), 2);
    ASSERT_EQ(ref.width, kSize);
    Estimate e = RenderRepeated(dir + c.scene, method, method == "lt" ? 128 : 64, kSize, 11);
    // Only blocks light tracing can reach, for both methods: what the camera sees in the
    // mirror and glass spheres is 0.7-1.0 % darker here than in Tungsten's render (ours
    // measured with IBPT at 2x128 spp; PT and IBPT agree on those pixels, MethodsAgree),
    // a difference of the specular models (Tungsten's conductor fitted to glTF's Schlick
    // F0 = 0.95) that per-block z-scores of 1e-3 noise resolve. And not the blocks on the
    // emitter's outline, where a pixel mixes radiance 10-20 with the ceiling's ~0.5 and
    // depends on the sub-pixel placement of the light's edge (each renderer's own triangle
    // set-up) more than on light transport.
    auto reachable = ReachableByLightTracing(e, kSize);
    auto use = [&](int bx, int by) {
      if (!reachable(bx, by)) return false;
      double lo = 1e30, hi = 0;
      for (int y = by * 4; y < by * 4 + 4; ++y)
        for (int x = bx * 4; x < bx * 4 + 4; ++x) {
          double v = ref.at(x, y, 1);
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
      return !(hi > 2.0 && hi > 1.5 * lo);
    };
    Agreement g = Compare(e.all, e.var_all, ref,
                          [&](int x, int y, int ch) {
                            double r = ref.at(x, y, ch);
                            return c.ref_relmse / 4 * (r * r + 0.01);
                          },
                          use);
    std::printf("%s %s vs tungsten: %zu block values, median z^2 %.3f, |z| > 4: %.4f, global z %.2f, mean ratio %.5f\n",
                c.scene, method.c_str(), g.blocks, g.median_z2, g.tail, g.global_z, g.mean_ratio);
    // Measured 744 (cornell-box) and 507 (CornellBox-Sphere) of 768: over 400 values the
    // median of z^2 has a standard error of 0.053, so 0.7 stays 4.6 of them above 0.455.
    // Measured medians 0.44-0.49, and 0.60 for light tracing on CornellBox-Sphere (0.34 at
    // 128x128: its mean sits 0.37 % below Tungsten's, global z -5, which the 4x larger
    // blocks show more); tails at most 0.2 %; mean ratios 0.9963-1.0021.
    ASSERT_GT(g.blocks, 400u);
    EXPECT_LT(g.median_z2, 0.7) << c.scene << " " << method;
    EXPECT_LT(g.tail, 0.02) << c.scene << " " << method;
    // Across renderers the whole-image mean is held to 0.5 %, as for path tracing against
    // the measured Cornell box: at this precision it resolves modelling differences (the
    // mirror's Schlick match, tessellated spheres, ray offsets), not light transport. On
    // CornellBox-Sphere all three of our methods sit 0.2-0.4 % below Tungsten.
    EXPECT_NEAR(g.mean_ratio, 1.0, 0.005) << c.scene << " " << method;
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, TungstenReference, ::testing::Values("lt", "ibpt"));
