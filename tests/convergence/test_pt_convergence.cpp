// Path tracing converges to analytic answers (furnaces; the environment furnace for every
// method) and to the independent reference of the measured Cornell box. Tolerances come
// from the noise each render measures of itself, not from constants tuned until they pass.
#include <gtest/gtest.h>

#include <selmlt/image.h>
#include <selmlt/render.h>

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "../../kernels/sampling/spectrum.h"
#include "scene_builder.h"
#include "test_support.h"

using namespace selmlt;

namespace {

RenderSettings Quiet(long spp, int max_depth = 64, uint32_t seed = 1) {
  RenderSettings s;
  s.spp = spp;
  s.max_depth = max_depth;
  s.seed = seed;
  s.progress = false;
  return s;
}

struct MeanAndError {
  double mean = 0, standard_error = 0;
  size_t n = 0;
};

// Mean of the luminance of the pixels `use` selects, with the standard error of that
// mean from the spread of the pixels (independent samples of the same expectation).
template <class Pred>
MeanAndError PixelMean(const Image& img, Pred use) {
  double s = 0, s2 = 0;
  size_t n = 0;
  for (size_t p = 0; p < img.pixels(); ++p) {
    if (!use(p)) continue;
    double v = 0.2126 * img.data[p * 3] + 0.7152 * img.data[p * 3 + 1] + 0.0722 * img.data[p * 3 + 2];
    s += v;
    s2 += v * v;
    ++n;
  }
  MeanAndError m;
  m.n = n;
  m.mean = s / double(n);
  double var = std::max(0.0, s2 / double(n) - m.mean * m.mean);
  m.standard_error = std::sqrt(var / double(n));
  return m;
}

}  // namespace

class WhiteFurnace : public ::testing::TestWithParam<float> {};

// Inside a closed Lambertian enclosure of albedo a whose walls emit Le, radiance is
// Le (1 + a + ... + a^D) with D the maximum depth: every pixel, every direction.
TEST_P(WhiteFurnace, ClosedEmittingBoxReachesTheGeometricSeries) {
  const float a = GetParam();
  const float le = 0.5f;
  const int depth = 64;
  Scene scene = test::MakeFurnaceBox(a, le);
  RenderResult r = Render(scene, Quiet(64, depth));
  double expected = 0;
  for (int k = 0; k <= depth; ++k) expected += le * std::pow(double(a), k);
  MeanAndError m = PixelMean(r.Combined(), [](size_t) { return true; });
  // 4.5 standard errors, plus float accumulation (1e-4 relative).
  EXPECT_NEAR(m.mean, expected, 4.5 * m.standard_error + 1e-4 * expected)
      << "albedo " << a << " standard error " << m.standard_error;
  // Direct light of the furnace: the wall seen (Le) plus one bounce (a Le).
  MeanAndError d = PixelMean(r.direct, [](size_t) { return true; });
  EXPECT_NEAR(d.mean, le * (1 + a), 4.5 * d.standard_error + 1e-4);
}

INSTANTIATE_TEST_SUITE_P(Albedos, WhiteFurnace, ::testing::Values(0.0f, 0.5f, 0.8f, 0.95f));

// A convex Lambertian object under a uniform environment of radiance 1 reflects exactly
// its albedo (it cannot see itself); the background is the environment itself.
// Every method: light tracing starts its paths on a disk outside the scene (the
// environment as a light at infinity) and cannot see the background, which it leaves black.
TEST(EnvironmentFurnace, ConvexSphereReflectsItsAlbedo) {
  for (const char* method : {"pt", "lt", "ibpt"})
  for (float a : {0.5f, 1.0f}) {
    Scene scene = test::MakeEnvironmentSphere(a);
    RenderSettings st = Quiet(128);
    st.method = ParseMethod(method);
    RenderResult r = Render(scene, st);
    Image img = r.Combined();
    // Pixels on the silhouette mix sphere and background: only pixels whose whole 3x3
    // neighbourhood has the same first hit count.
    const int w = img.width, h = img.height;
    auto uniform_3x3 = [&](size_t p, int object) {
      int x = int(p % w), y = int(p / w);
      if (x == 0 || y == 0 || x == w - 1 || y == h - 1) return false;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if ((r.gbuffer[(y + dy) * w + x + dx].object >= 0) != (object >= 0)) return false;
      return true;
    };
    auto on_sphere = [&](size_t p) { return uniform_3x3(p, 0); };
    auto background = [&](size_t p) { return uniform_3x3(p, -1); };
    MeanAndError s = PixelMean(img, on_sphere), b = PixelMean(img, background);
    ASSERT_GT(s.n, 100u);
    ASSERT_GT(b.n, 100u);
    EXPECT_NEAR(s.mean, a, 4.5 * s.standard_error + 2e-3 * a) << method << " albedo " << a;
    EXPECT_NEAR(b.mean, std::string(method) == "lt" ? 0.0 : 1.0, 1e-4) << method;
  }
}

// The measured Cornell box against Tungsten's converged BDPT render (../shared/refs), at
// 64x64 against its 128x128 image in 2x2 block means (exactly a 64x64 render with a
// one-pixel box filter). Two renders of 256 spp: the noise of every pixel is measured
// from their difference (a 4x4 block here covers four times the area of one at 128x128,
// where the spread of a block's pixels, gradients included, overstated it 2.3x and would
// now 5x), the reference's from refs/README.md (relMSE 2.9e-5 per 128x128 pixel, so
// 2.9e-5 / 64 for a 4x4 block mean here). Normalised squared block errors must average
// about 1 (a bias of a few percent makes them grow with the sample count), and block
// means agree within 2 % RMS beyond their noise (the noise alone makes 1.6 % RMS here, the
// dark corners' blocks most). A block holds as many samples (16 pixels x 512) as one did
// at 128x128.
TEST(CornellReference, PathTracingMatchesTungstenBlockByBlock) {
  const std::string dir = test::SharedDir();
  constexpr int kSize = 64;
  Image ref = BlockMean(ReadImage(dir + "/refs/cornell-box-tungsten-128.exr"), 2);
  ASSERT_EQ(ref.width, kSize);
  Image two[2];
  for (int i = 0; i < 2; ++i) {
    LoadOptions lo;
    lo.width = kSize;
    lo.height = kSize;
    Scene scene = LoadScene(dir + "/scenes/conv-cornell-box-measured/cornell-box.gltf", lo);
    two[i] = Render(scene, Quiet(256, 64, 11 + 7919u * uint32_t(i))).Combined();
  }
  Image t = two[0];
  for (size_t i = 0; i < t.data.size(); ++i) t.data[i] = 0.5f * (two[0].data[i] + two[1].data[i]);
  const int B = 4;
  double chi = 0, sum_rel2 = 0, noise_rel2 = 0;
  size_t n = 0;
  for (int by = 0; by < t.height / B; ++by)
    for (int bx = 0; bx < t.width / B; ++bx)
      for (int c = 0; c < 3; ++c) {
        double st = 0, var_t = 0, sr = 0, rmax = 0;
        for (int y = by * B; y < by * B + B; ++y)
          for (int x = bx * B; x < bx * B + B; ++x) {
            st += t.at(x, y, c);
            const double d = double(two[0].at(x, y, c)) - two[1].at(x, y, c);
            var_t += d * d / 4;  // of the two renders' mean at this pixel
            sr += ref.at(x, y, c);
            rmax = std::max(rmax, double(ref.at(x, y, c)));
          }
        const double m = st / (B * B), r = sr / (B * B);
        // The black outside of the box (relative error means nothing there) and blocks
        // on the emitter's outline, where a pixel mixes radiance 20 with 0.5 and depends
        // on the sub-pixel placement of the light's edge more than on light transport.
        if (r < 0.02 || (rmax > 2.0 && rmax > 1.1 * r)) continue;
        var_t /= B * B * B * B;
        const double var_r = 2.9e-5 / (B * B * 4) * (r * r + 0.01);
        chi += (m - r) * (m - r) / (var_t + var_r + 1e-12);
        sum_rel2 += (m - r) * (m - r) / (r * r);
        noise_rel2 += (var_t + var_r) / (r * r);
        ++n;
      }
  // The mean of z^2 for t with 16 degrees of freedom (a block's variance from 16 pixel
  // differences) is 1.14, its standard error over 600 values 0.075: 1.5 is 4.8 of them above.
  ASSERT_GT(n, 600u);
  EXPECT_LT(chi / double(n), 1.5) << "mean normalised squared error of 4x4 block means";
  // Measured 1.80 % RMS of which 1.58 % noise, so 0.86 % beyond it (its own noise about 0.5 %).
  const double excess = std::sqrt(std::max(0.0, sum_rel2 - noise_rel2) / double(n));
  EXPECT_LT(excess, 0.02) << "RMS relative error of 4x4 block means beyond their noise";
  ImageMetrics im = CompareImages(t, ref);
  EXPECT_NEAR(im.mean_ratio, 1.0, 0.005);
  std::printf("cornell-box 64, 2 x 256 spp: %zu block values, mean z^2 %.3f, RMS block error %.4f (noise %.4f, beyond "
              "it %.4f), mean ratio %.5f\n",
              n, chi / double(n), std::sqrt(sum_rel2 / double(n)), std::sqrt(noise_rel2 / double(n)), excess,
              im.mean_ratio);
}

// ---- environment maps (--env) ------------------------------------------------------------

namespace {

// An equirectangular map: a sky brighter towards +Y and to one side, and one texel of sun.
EnvImage SkyAndSun(int W, int H, int sun_col, int sun_row, float sun, bool sky = true) {
  EnvImage m{W, H, std::vector<float>(size_t(W) * H * 3, 0.f)};
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      float* t = &m.rgb[(size_t(y) * W + x) * 3];
      const float v = (y + 0.5f) / H, u = (x + 0.5f) / W;
      const float b = sky ? (0.2f + 0.8f * (1 - v)) * (1 + 0.5f * std::sin(6.2831853f * u)) : 0.f;
      t[0] = 0.6f * b, t[1] = 0.8f * b, t[2] = 1.0f * b;
      if (x == sun_col && y == sun_row) t[0] = sun, t[1] = 0.9f * sun, t[2] = 0.7f * sun;
    }
  return m;
}

// Luminance of the irradiance that map m (turned by rotate_deg about +Y) sends onto a
// surface of normal n, integrated texel by texel (midpoint rule, q x q per texel) with
// the conventions of kernels/lights/environment.h: row 0 at +Y, u = 0.5 towards -Z.
double MapIrradiance(const EnvImage& m, float rotate_deg, const double n[3], int q = 24) {
  const double pi = 3.14159265358979323846, a = rotate_deg * pi / 180;
  double e = 0;
  for (int y = 0; y < m.height; ++y)
    for (int x = 0; x < m.width; ++x) {
      const float* t = &m.rgb[(size_t(y) * m.width + x) * 3];
      const double lum = 0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2];
      if (lum == 0) continue;
      double sum = 0;
      for (int i = 0; i < q; ++i)
        for (int j = 0; j < q; ++j) {
          const double th = pi * (y + (i + 0.5) / q) / m.height, ph = 2 * pi * (x + (j + 0.5) / q) / m.width - pi;
          const double mx = std::sin(th) * std::sin(ph), my = std::cos(th), mz = -std::sin(th) * std::cos(ph);
          const double wx = mx * std::cos(a) + mz * std::sin(a), wz = -mx * std::sin(a) + mz * std::cos(a);
          sum += std::max(0.0, n[0] * wx + n[1] * my + n[2] * wz) * std::sin(th);
        }
      e += lum * sum * (pi / m.height) * (2 * pi / m.width) / (q * q);
    }
  return e;
}

Scene PlaneUnder(const EnvImage& map, float rotate_deg, bool facing_x, float albedo) {
  Scene scene = test::MakeOpenPlane(albedo, facing_x);
  AddEnvironmentMap(scene, map, 1.0f, rotate_deg, "<test map>");
  FinalizeLights(scene);
  return scene;
}

}  // namespace

// A Lambertian plane under a sky and a one-texel sun: every point of it reflects
// albedo / pi x the map's irradiance on it, which every method must reach. PT samples the
// map by its luminance for next-event estimation (weighed against BSDF rays that escape),
// light tracing and IBPT start light sub-paths in its directions from a disk outside the
// scene, MMLT's chains draw their light and directions by the same calls. With the sun (most of the light), next-event estimation carries it; with the sky
// alone, BSDF rays that escape carry much of it, weighed by the map's density (planted:
// env_sample's density without its sin(theta) put PT 21 % off with the sun; env_pdf's,
// which only MIS weights use, 10 % off on the sky alone and 0.1 % with the sun).
TEST(EnvironmentMap, SkyAndSunLightAPlaneAsIntegrated) {
  const double n[3] = {0, 1, 0};
  for (bool sun : {true, false}) {
    const EnvImage map = SkyAndSun(64, 32, 40, 9, sun ? 3000.0f : 0.0f);
    const double want = 0.7 / M_PI * MapIrradiance(map, 0, n);
    for (const char* method : {"pt", "lt", "ibpt", "mmlt"}) {
      Scene scene = PlaneUnder(map, 0, false, 0.7f);
      RenderSettings st = Quiet(64);
      st.method = ParseMethod(method);
      if (st.method == Method::kMmlt) st.spp = 0, st.mutations_per_pixel = 64, st.pass_size = 8;
      MeanAndError m = PixelMean(Render(scene, st).Combined(), [](size_t) { return true; });
      std::printf("%s, %s: plane %.5f, integrated %.5f (+- %.5f)\n", sun ? "sky and sun" : "sky", method, m.mean, want,
                  m.standard_error);
      // MMLT's mean is its normalisation b's, whose bootstrap error the pixels' spread does
      // not show (measured 0.3 % and 1.3 % off here): 5 %, at a fixed pass size.
      const double bound = st.method == Method::kMmlt ? 0.05 * want : 0.005 * want + 4 * m.standard_error;
      EXPECT_NEAR(m.mean, want, bound) << method << (sun ? " sky and sun" : " sky");
    }
  }
}

// The map's conventions and --env-rotate: a sun at u = 0.78 (towards +X, 45 degrees up)
// lights a plane facing +X as integrated; turned 180 degrees about +Y it is behind it.
TEST(EnvironmentMap, TurnedAboutUp) {
  const EnvImage map = SkyAndSun(32, 16, 25, 4, 1000.0f, false);
  const double n[3] = {1, 0, 0};
  const double want = 0.5 / M_PI * MapIrradiance(map, 0, n);
  ASSERT_GT(want, 0.5);
  RenderSettings st = Quiet(16);
  Scene lit = PlaneUnder(map, 0, true, 0.5f);
  MeanAndError m = PixelMean(Render(lit, st).Combined(), [](size_t) { return true; });
  std::printf("facing the sun: %.5f, integrated %.5f (+- %.5f)\n", m.mean, want, m.standard_error);
  EXPECT_NEAR(m.mean, want, 0.005 * want + 4 * m.standard_error);
  Scene turned = PlaneUnder(map, 180, true, 0.5f);
  EXPECT_EQ(MapIrradiance(map, 180, n), 0.0);
  MeanAndError dark = PixelMean(Render(turned, st).Combined(), [](size_t) { return true; });
  EXPECT_EQ(dark.mean, 0.0) << "the sun turned behind the plane still lights it";
}

// A constant map is --env-white times its value: the plane reflects albedo x value.
TEST(EnvironmentMap, ConstantMapIsEnvWhiteTimesItsValue) {
  EnvImage map{16, 8, std::vector<float>(16 * 8 * 3, 0.4f)};
  Scene white = test::MakeOpenPlane(0.7f, false);
  Light env{};
  env.type = SL_LIGHT_ENVIRONMENT;
  env.triangle = -1;
  env.radiance = {1, 1, 1, 0};
  white.lights.push_back(env);
  white.features |= kFeatureEnvironment;
  FinalizeLights(white);
  Scene mapped = PlaneUnder(map, 30, false, 0.7f);
  MeanAndError a = PixelMean(Render(white, Quiet(64)).Combined(), [](size_t) { return true; });
  MeanAndError b = PixelMean(Render(mapped, Quiet(64, 64, 2)).Combined(), [](size_t) { return true; });
  std::printf("env-white %.5f, constant map 0.4: %.5f (ratio %.5f)\n", a.mean, b.mean, b.mean / a.mean);
  EXPECT_NEAR(a.mean, 0.7, 0.003 + 4 * a.standard_error);
  EXPECT_NEAR(b.mean, 0.4 * a.mean, 4 * std::hypot(b.standard_error, 0.4 * a.standard_error) + 1e-3);
}

namespace {

// A brushed metal square (KHR_materials_anisotropy strength 0.5 at `rotation_deg`) seen
// along its normal, a point light beside the camera. The direction comes from a TANGENT
// of +X with bitangent sign w (1 or -1), or (w = 0) from uvs that increase along +X (u)
// and +Z (v).
Scene BrushedPlane(float rotation_deg, int w) {
  Scene s = test::MakeOpenPlane(0.5f, false, 64, 64);
  Material& m = s.materials[0];
  m.base_color = {1, 1, 1, 1};
  m.metallic = 1;
  m.roughness = 0.15f;
  const float r = rotation_deg * float(M_PI) / 180;
  m.anisotropy = {0.5f, std::cos(r), std::sin(r), 0};
  for (size_t i = 0; i < s.triangle_info.size(); ++i) {
    TriangleInfo& t = s.triangle_info[i];
    const Triangle& tri = s.triangles[i];
    t.flags |= w != 0 ? SL_TRI_HAS_TANGENTS : SL_TRI_HAS_UV0;
    for (int k = 0; k < 3; ++k) {
      Vertex& v = s.vertices[size_t(t.v[k])];
      const float x = tri.v0.x + (k == 1 ? tri.e1.x : k == 2 ? tri.e2.x : 0.0f);
      const float z = tri.v0.z + (k == 1 ? tri.e1.z : k == 2 ? tri.e2.z : 0.0f);
      v.tangent = {1, 0, 0, float(w)};
      v.uv = {x, z, 0, 0};
    }
  }
  Light point{};
  point.type = SL_LIGHT_POINT;
  point.triangle = -1;
  point.position = {0.05f, 2.9f, 0, 1};
  point.radiance = {10, 10, 10, 0};
  s.lights.clear();
  s.lights.push_back(point);
  s.features |= kFeatureAnisotropy | kFeatureMetal | kFeaturePunctualLights;
  FinalizeLights(s);
  return s;
}

// The highlight's long axis in the image (degrees, from its second moments) and how much
// longer than wide it is (the ratio of the moments' eigenvalues).
std::pair<double, double> HighlightAxis(const Image& img) {
  double sw = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const double v = img.at(x, y, 0) + img.at(x, y, 1) + img.at(x, y, 2);
      sw += v, sx += v * x, sy += v * y, sxx += v * x * x, syy += v * y * y, sxy += v * x * y;
    }
  const double mx = sx / sw, my = sy / sw;
  const double cxx = sxx / sw - mx * mx, cyy = syy / sw - my * my, cxy = sxy / sw - mx * my;
  const double angle = 0.5 * std::atan2(2 * cxy, cxx - cyy) * 180 / M_PI;
  const double mid = 0.5 * (cxx + cyy), d = std::sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy);
  return {angle, (mid + d) / (mid - d)};
}

// Two axes' difference in degrees, in (-90, 90].
double AxisTurn(double from, double to) {
  double d = std::fmod(to - from, 180.0);
  if (d > 90) d -= 180;
  if (d <= -90) d += 180;
  return d;
}

}  // namespace

// KHR_materials_anisotropy's frame (kernels/scene/surface.h, anisotropy_frame): the
// highlight stretches along the anisotropy direction, which anisotropyRotation turns from
// TANGENT towards the bitangent cross(normal, tangent) w: by 90 degrees it turns the axis
// 90 degrees, with w = -1 the same rotation turns it the other way, and uvs give the
// tangent of increasing u and the bitangent of increasing v (here w = -1's).
TEST(Anisotropy, TangentRotationAndHandedness) {
  auto axis = [](float rotation, int w) {
    Scene scene = BrushedPlane(rotation, w);
    auto a = HighlightAxis(Render(scene, Quiet(64)).Combined());
    std::printf("rotation %.0f, w %d: axis %.1f deg, elongation %.1f\n", rotation, w, a.first, a.second);
    return a;
  };
  const std::pair<double, double> base = axis(0, 1), quarter = axis(90, 1), plus = axis(30, 1), minus = axis(30, -1);
  const std::pair<double, double> uv0 = axis(0, 0), uv30 = axis(30, 0);
  EXPECT_GT(base.second, 3.0);
  EXPECT_NEAR(std::fabs(AxisTurn(base.first, quarter.first)), 90, 4);
  EXPECT_NEAR(std::fabs(AxisTurn(base.first, plus.first)), 30, 4);
  EXPECT_NEAR(AxisTurn(base.first, plus.first), -AxisTurn(base.first, minus.first), 4);
  EXPECT_NEAR(AxisTurn(base.first, uv0.first), 0, 4);
  EXPECT_NEAR(AxisTurn(minus.first, uv30.first), 0, 4);
  // The camera looks down -Y with up +Z, so the image's x runs along world -X and its rows
  // down along -Z: the direction (cos 30, 0, -sin 30) of T = +X turned towards B = -Z is
  // the image axis at -30 degrees.
  EXPECT_NEAR(AxisTurn(-30, plus.first), 0, 4);
}

// ---- KHR_materials_dispersion (kernels/integrators/dispersion.h) ----------------------

namespace {

// Per channel, the mean of the pixels and its standard error from their spread.
void ChannelMeans(const Image& img, double mean[3], double se[3]) {
  for (int c = 0; c < 3; ++c) {
    double s = 0, s2 = 0;
    for (size_t p = 0; p < img.pixels(); ++p) {
      const double v = img.data[p * 3 + c];
      s += v;
      s2 += v * v;
    }
    const double n = double(img.pixels());
    mean[c] = s / n;
    se[c] = std::sqrt(std::max(0.0, s2 / n - mean[c] * mean[c]) / n);
  }
}

Scene GlassSphereInAWhiteSky(float dispersion) {
  Scene s = test::MakeEnvironmentSphere(1.0f, 48, 48);
  Material& m = s.materials[0];
  m.transmission = 1;
  m.roughness = 0;
  m.specular = {1, 1, 1, 1};
  m.flags = dispersion > 0 ? SL_MAT_DISPERSIVE : 0;  // a volume: not thin-walled
  m.dispersion = dispersion;
  s.features |= kFeatureTransmission | (dispersion > 0 ? kFeatureDispersion : 0u);
  return s;
}

}  // namespace

// Smooth glass without absorption in a uniform white sky is invisible: every pixel is 1
// in every channel, dispersion or not, only if the wavelength's colour weight averages to
// white and a path takes it once (applied at every dispersive vertex, a ray through the
// sphere would be E[W^2] = 1.3-2.4 per channel). PT (IBPT's light sub-paths cannot
// connect through smooth glass: its image here is PT's): each channel of the
// dispersive sphere (Abbe number 6.7, more than any real glass) against the same sphere
// without dispersion, both near 1 (the faceted sphere keeps 0.3 % of the light past
// max_depth). MMLT, whose normalisation is the image's luminance, by its channels' ratios,
// from two seeds (its correlated noise is not the pixels' spread).
TEST(EnvironmentFurnace, DispersiveGlassSphereStaysWhite) {
  for (const char* method : {"pt"}) {
    double mean[2][3], se[2][3];
    for (int d = 0; d < 2; ++d) {
      RenderSettings st = Quiet(256);
      st.method = ParseMethod(method);
      Scene scene = GlassSphereInAWhiteSky(d ? 3.0f : 0.0f);
      ChannelMeans(Render(scene, st).Combined(), mean[d], se[d]);
    }
    for (int c = 0; c < 3; ++c) {
      // Near 1 first: a weight applied wrongly makes a heavy tail whose spread, the
      // tolerance below, would hide it.
      for (int d = 0; d < 2; ++d) EXPECT_NEAR(mean[d][c], 1.0, 0.01) << method << " dispersion " << d << ", channel " << c;
      EXPECT_NEAR(mean[1][c], mean[0][c], 4.5 * std::hypot(se[0][c], se[1][c]) + 5e-4) << method << " channel " << c;
    }
    std::printf("%s: channel means %.4f %.4f %.4f (+- %.4f %.4f %.4f), without dispersion %.4f %.4f %.4f\n", method,
                mean[1][0], mean[1][1], mean[1][2], se[1][0], se[1][1], se[1][2], mean[0][0], mean[0][1], mean[0][2]);
  }
  double ratio[2][2];
  for (int run = 0; run < 2; ++run) {
    RenderSettings st = Quiet(0, 64, 5 + 7u * uint32_t(run));
    st.method = Method::kMmlt;
    st.mutations_per_pixel = 256;
    Scene scene = GlassSphereInAWhiteSky(3.0f);
    double mean[3], se[3];
    ChannelMeans(Render(scene, st).Combined(), mean, se);
    ratio[run][0] = mean[0] / mean[1];
    ratio[run][1] = mean[2] / mean[1];
  }
  for (int k = 0; k < 2; ++k) {
    const double noise = std::fabs(ratio[0][k] - ratio[1][k]) / std::sqrt(2.0);
    // At most a 10 % cast whatever the chains measure of their noise (a wrong weight makes
    // it infinite); within it, the two runs' spread.
    for (int run = 0; run < 2; ++run)
      EXPECT_NEAR(ratio[run][k], 1.0, std::min(0.1, 4.5 * noise + 0.01))
          << "mmlt " << (k ? "blue" : "red") << " / green, run " << run;
  }
  std::printf("mmlt: red/green %.4f %.4f, blue/green %.4f %.4f\n", ratio[0][0], ratio[1][0], ratio[0][1], ratio[1][1]);
}

namespace {

struct Vec {
  double x, y, z;
};
Vec operator+(Vec a, Vec b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
Vec operator-(Vec a, Vec b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
Vec operator*(double s, Vec a) { return {s * a.x, s * a.y, s * a.z}; }
double Dot(Vec a, Vec b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// Snell's law for unit d against a normal n facing it (dot(d, n) < 0), eta = n_from / n_to,
// and the unpolarised Fresnel transmittance of the interface in *transmit.
Vec Refract(Vec d, Vec n, double eta, double* transmit) {
  const double ci = -Dot(d, n), k = 1 - eta * eta * (1 - ci * ci);
  const double ct = std::sqrt(k);
  const double rs = (eta * ci - ct) / (eta * ci + ct), rp = (ci - eta * ct) / (ci + eta * ct);
  *transmit = 1 - 0.5 * (rs * rs + rp * rp);
  return eta * d + (eta * ci - ct) * n;
}

// The expected image row of MakeDispersionSlab, column by column: for K film positions
// across each column and J wavelengths in each bin of sampling/spectrum.h (each channel
// weighted by the bin's colour, P_b W_b), Snell's law at both faces, the Fresnel
// transmittance of both, lit where the ray lands on the emitter. Independent of the
// renderer's ray tracing and sampling; it shares only the index of refraction's formula
// (checked against the Abbe number in tests/unit/test_dispersion.cpp) and the bins.
std::vector<std::array<double, 3>> SlabRowByOptics(const test::DispersionSlab& g, float dispersion, int width) {
  const int K = 32, J = 4;
  const Vec n{std::sin(g.theta), 0, std::cos(g.theta)};
  const Vec front{0, 0, g.front_z}, back = front - double(g.thickness) * n;
  const double bin_nm = (SL_SPECTRUM_MAX_NM - SL_SPECTRUM_MIN_NM) / SL_SPECTRUM_BINS;
  std::vector<std::array<double, 3>> row(size_t(width), {0, 0, 0});
  for (int i = 0; i < width; ++i)
    for (int k = 0; k < K; ++k) {
      const double sx = (2 * (i + (k + 0.5) / K) / width - 1) * g.tan_half_x;
      const double len = std::sqrt(1 + sx * sx);
      const Vec d{sx / len, 0, -1 / len};
      for (int b = 0; b < SL_SPECTRUM_BINS; ++b)
        for (int j = 0; j < J; ++j) {
          const double nm = SL_SPECTRUM_MIN_NM + (b + (j + 0.5) / J) * bin_nm;
          const double ior = sl_dispersion_ior(g.ior, dispersion, float(nm));
          double t1, t2;
          const Vec h1 = (Dot(front, n) / Dot(d, n)) * d;
          const Vec d1 = Refract(d, n, 1 / ior, &t1);
          const Vec h2 = h1 + (Dot(back - h1, n) / Dot(d1, n)) * d1;
          const Vec d2 = Refract(d1, n, ior, &t2);
          const Vec e = h2 + ((g.emitter_z - h2.z) / d2.z) * d2;
          if (!(e.x < g.edge_x && e.x > -6)) continue;
          const double p = sl_spectrum_cdf[b + 1] - sl_spectrum_cdf[b];
          for (int c = 0; c < 3; ++c) row[size_t(i)][c] += p * sl_spectrum_weight[3 * b + c] * t1 * t2 / (K * J);
        }
    }
  return row;
}

// Where an image row's edge between light (left) and dark (right) is, in columns from the
// left: its sum over the columns after the plateau's level (columns [10, 60)) and the dark
// side's (columns [w - 60, w - 10): the slab's internal reflections, there and everywhere)
// are taken as 1 and 0.
double EdgeColumn(const std::vector<std::array<double, 3>>& row, int c) {
  const int w = int(row.size());
  double lit = 0, dark = 0;
  for (int i = 10; i < 60; ++i) lit += row[size_t(i)][c] / 50;
  for (int i = w - 60; i < w - 10; ++i) dark += row[size_t(i)][c] / 50;
  double s = 0;
  for (int i = 0; i < w; ++i) s += (row[size_t(i)][c] - dark) / (lit - dark);
  return s;
}

std::vector<std::array<double, 3>> RowMeans(const Image& img) {
  std::vector<std::array<double, 3>> row(size_t(img.width), {0, 0, 0});
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int c = 0; c < 3; ++c) row[size_t(x)][c] += img.at(x, y, c) / img.height;
  return row;
}

}  // namespace

// A ray through a tilted slab comes out parallel, shifted sideways by an amount that grows
// with the index of refraction: blue more than red. Through a dispersive slab the edge of
// an emitter is one edge per wavelength, and each channel's edge lies at its colours'
// weighted shift: PT's image against Snell's law traced here (SlabRowByOptics). Each
// channel's edge is compared by its distance from the edge without dispersion, rendered
// and traced alike, which takes out what moves every edge: rays leave a surface
// ray_epsilon off it along the normal (scene_common.cpp), 0.8 columns here, which the
// edge without dispersion is allowed beside Snell's. Dispersion 2 puts red and blue 17
// columns apart. Tolerances: the renders' own noise, from two seeds each, and a tenth of
// a column for the internal reflections, whose level the dark side measures only where
// they are uniform.
TEST(Dispersion, SlabShiftsEachColourAsSnellSays) {
  constexpr int kW = 200, kH = 8;
  double measured[2][3], noise[2][3], expected[2][3];
  for (int d = 0; d < 2; ++d) {
    const float dispersion = d ? 2.0f : 0.0f;
    test::DispersionSlab g;
    Scene scene = test::MakeDispersionSlab(dispersion, kW, kH, &g);
    const auto optics = SlabRowByOptics(g, dispersion, kW);
    double edge[2][3];
    for (int run = 0; run < 2; ++run) {
      RenderSettings st = Quiet(256, 16, 3 + 11u * uint32_t(run));
      st.method = Method::kPt;
      const auto row = RowMeans(Render(scene, st).Combined());
      for (int c = 0; c < 3; ++c) edge[run][c] = EdgeColumn(row, c);
    }
    for (int c = 0; c < 3; ++c) {
      measured[d][c] = 0.5 * (edge[0][c] + edge[1][c]);
      noise[d][c] = std::fabs(edge[0][c] - edge[1][c]) / 2;
      expected[d][c] = EdgeColumn(optics, c);
      std::printf("dispersion %.1f, channel %d: edge at column %.3f (+- %.3f), Snell's law %.3f\n", dispersion, c,
                  measured[d][c], noise[d][c], expected[d][c]);
    }
  }
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(measured[0][c], expected[0][c], 1.5) << "no dispersion, channel " << c;
    EXPECT_NEAR(measured[0][c], measured[0][0], 4.5 * (noise[0][c] + noise[0][0]) + 1e-3) << "no dispersion: one edge";
    EXPECT_NEAR(measured[1][c] - measured[0][c], expected[1][c] - expected[0][c],
                4.5 * std::hypot(noise[0][c], noise[1][c]) + 0.1)
        << "dispersion 2, channel " << c << ": the edge's shift from the one without dispersion";
  }
  EXPECT_GT(expected[1][2] - expected[1][0], 15.0) << "the slab's geometry no longer separates the colours";
}
