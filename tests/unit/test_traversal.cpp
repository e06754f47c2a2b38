// BVH traversal (kernels/scene/traverse.h over src/accel/bvh.cpp) against Embree: the
// same random and camera rays, traced by kernels/tests/traverse_probe.cl on the OpenCL
// device and by rtcIntersect1 / rtcOccluded1 over the same triangles, must give the same
// hits, distances, triangles and occlusion, up to ties on triangle edges.
#include <gtest/gtest.h>

#include <selmlt/scene.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "ray_probe.h"
#include "test_support.h"

namespace selmlt {
namespace {

using namespace probe;

// A disagreement counts as an edge tie when the hit one side reports lies this close to
// an edge of its triangle (barycentric, i.e. relative to the triangle's size).
constexpr float kEdge = 1e-5f;
// Edge ties allowed per ray (at least kMinTies per scene).
constexpr double kTieFraction = 1e-4;
constexpr int kMinTies = 2;
constexpr float kTRel = 1e-4f;     // t where both hit the same triangle
constexpr float kTieTRel = 1e-5f;  // t of two different triangles hit (coplanar / shared edge)
constexpr size_t kRandomRays = 10000, kCameraRays = 10000;

DeviceContext& Device() {
  static std::unique_ptr<DeviceContext> dc(new DeviceContext(ChooseDevice("")));
  return *dc;
}

std::vector<std::string> ScenePaths() { return probe::AllTestScenes(test::SharedDir(), test::SourceDir(), true); }

std::string Describe(size_t i, const Rays& r, const HitRecord& k, const HitRecord& e) {
  std::ostringstream s;
  s.precision(9);
  s << "ray " << i << " o=(" << r.org[i].x << "," << r.org[i].y << "," << r.org[i].z << ") d=(" << r.dir[i].x << ","
    << r.dir[i].y << "," << r.dir[i].z << ") tmax=" << r.org[i].w << "; ours tri " << k.tri << " t " << k.t << " b ("
    << k.b1 << "," << k.b2 << "); embree tri " << e.tri << " t " << e.t << " b (" << e.b1 << "," << e.b2 << ")";
  return s.str();
}

// t of two hits agree: relative to t, plus an absolute floor for hits next to the
// origin, where t carries the rounding of the coordinates (1e-6 of the scene's size).
struct TCompare {
  float floor;
  bool operator()(float a, float b, float rel) const {
    return std::fabs(a - b) <= rel * std::max(std::fabs(a), std::fabs(b)) + floor;
  }
};

struct Stats {
  int hits = 0, ties = 0, occ_ties = 0, failures = 0;
};

// Traces `rays` both ways and reports every disagreement that is not an edge tie.
// `features` and `skip` as ClTracer and EmbreeTracer take them (the alpha mask).
Stats CompareWithEmbree(const PreparedScene& p, const Rays& rays, const std::string& what, unsigned features = 0,
                        const std::vector<char>& skip = {}) {
  ClTracer cl(Device(), p, features);
  cl.SetRays(rays);
  cl.RunClosest();
  cl.RunOccluded();
  std::vector<HitRecord> ours = cl.ReadClosest();
  std::vector<int> ours_occ = cl.ReadOccluded();

  EmbreeTracer embree(p.scene.triangles, skip);
  V3 lo, hi;
  SceneBox(p.scene, &lo, &hi, 0.f);
  TCompare tclose{1e-6f * Length(hi - lo)};
  Stats st;
  auto near_edge = [](const HitRecord& h) { return h.hit() && h.EdgeDistance() < kEdge; };
  for (size_t i = 0; i < rays.size(); ++i) {
    const HitRecord& k = ours[i];
    HitRecord e = embree.Closest(rays.org[i], rays.dir[i]);
    bool ok = true;
    if (k.hit() != e.hit()) {
      if (near_edge(k) || near_edge(e)) ++st.ties;
      else ok = false;
    } else if (k.hit()) {
      ++st.hits;
      if (k.tri < 0 || k.tri >= int(p.scene.triangles.size())) {
        ok = false;
      } else if (k.tri == e.tri) {
        if (!tclose(k.t, e.t, kTRel)) ok = false;
      } else if (!tclose(k.t, e.t, kTieTRel)) {
        // Different triangles at different distances: only when the nearer one was
        // grazed at an edge by one side and missed by the other.
        if (near_edge(k) || near_edge(e)) ++st.ties;
        else ok = false;
      }
    }
    if (!ok && ++st.failures <= 10) ADD_FAILURE() << what << ": closest hit differs: " << Describe(i, rays, k, e);
    bool eo = embree.Occluded(rays.org[i], rays.dir[i]);
    if (ours_occ[i] != 0 && ours_occ[i] != 1) {
      if (++st.failures <= 10) ADD_FAILURE() << what << ": occluded wrote " << ours_occ[i];
    } else if (bool(ours_occ[i]) != eo) {
      float tmax = rays.org[i].w;
      bool tmax_tie = (k.hit() && tclose(k.t, tmax, kTieTRel)) || (e.hit() && tclose(e.t, tmax, kTieTRel));
      if (near_edge(k) || near_edge(e) || tmax_tie) {
        ++st.occ_ties;
      } else if (++st.failures <= 10) {
        ADD_FAILURE() << what << ": occluded: ours " << ours_occ[i] << " embree " << eo << "; "
                      << Describe(i, rays, k, e);
      }
    }
  }
  int allowed = std::max(kMinTies, int(kTieFraction * rays.size()));
  EXPECT_EQ(st.failures, 0) << what;
  EXPECT_LE(st.ties, allowed) << what << ": closest-hit edge ties";
  EXPECT_LE(st.occ_ties, allowed) << what << ": occlusion edge ties";
  std::printf("[          ] %s: %zu tris, %zu rays, %d hits, %d/%d edge ties\n", what.c_str(),
              p.scene.triangles.size(), rays.size(), st.hits, st.ties, st.occ_ties);
  return st;
}

class Traversal : public ::testing::TestWithParam<std::string> {};

// Random rays in and around the scene's box, camera rays through random pixels, and the
// bounce and shadow rays of the camera rays' hits (origins on surfaces, finite tmax).
TEST_P(Traversal, AgreesWithEmbree) {
  const std::string path = GetParam();
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  PreparedScene p = Prepare(path);
  ASSERT_FALSE(p.scene.triangles.empty());

  Rays rays = RandomRays(p.scene, kRandomRays, 1234u);
  Rays camera = RandomCameraRays(p.scene, kCameraRays, 5678u);
  rays.Append(camera);
  {
    EmbreeTracer embree(p.scene.triangles);
    std::vector<HitRecord> hits(camera.size());
    for (size_t i = 0; i < camera.size(); ++i) hits[i] = embree.Closest(camera.org[i], camera.dir[i]);
    Rays bounce, shadow;
    SecondaryRays(p.scene, camera, hits, 91011u, &bounce, &shadow);
    rays.Append(bounce);
    rays.Append(shadow);
  }
  Stats st = CompareWithEmbree(p, rays, std::filesystem::path(path).filename().string());
  // The camera rays must see something, or the comparison says little.
  EXPECT_GT(st.hits, int(kCameraRays / 20)) << path;
}

std::string Name(const ::testing::TestParamInfo<std::string>& info) {
  std::string s = std::filesystem::path(info.param).stem().string();
  std::string parent = std::filesystem::path(info.param).parent_path().filename().string();
  std::string out;
  for (char c : parent + "_" + s) out += std::isalnum((unsigned char)c) ? c : '_';
  return out;
}

INSTANTIATE_TEST_SUITE_P(Scenes, Traversal, ::testing::ValuesIn(ScenePaths()), Name);

// ClTracer builds one probe program, without feature defines, for every scene: that is the
// traversal each scene's variant runs only while the code it reaches reads no feature but
// the alpha mask (left out for plain Embree; textures only inside it).
TEST(TraversalProbe, ReadsNoFeatureButTheAlphaMask) {
  std::set<std::string> found;
  for (const char* f : {"scene/traverse.h", "scene/scene.h", "common/math.h", "tests/traverse_probe.cl"}) {
    std::ifstream in(test::SourceDir() + "/kernels/" + f);
    ASSERT_TRUE(in) << f;
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    for (size_t at = text.find("SL_FEATURE_"); at != std::string::npos; at = text.find("SL_FEATURE_", at + 1)) {
      size_t end = at;
      while (end < text.size() && (std::isalnum((unsigned char)text[end]) || text[end] == '_')) ++end;
      found.insert(text.substr(at, end - at));
    }
  }
  EXPECT_EQ(found, (std::set<std::string>{"SL_FEATURE_ALPHA_MASK", "SL_FEATURE_TEXTURES"}));
}

// Axis-parallel rays (zero direction components: the slab test's 1/0 case) in a box
// made of axis-aligned walls (flat node boxes).
TEST(TraversalEdgeCases, AxisAlignedRaysInCornellBox) {
  PreparedScene p = Prepare(test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf");
  Rays rays;
  V3 lo, hi;
  SceneBox(p.scene, &lo, &hi, 0.0f);
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const V3 axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (int i = 0; i < 6000; ++i) {
    V3 o{lo.x + u(rng) * (hi.x - lo.x), lo.y + u(rng) * (hi.y - lo.y), lo.z + u(rng) * (hi.z - lo.z)};
    rays.Add(o, axes[i % 6], (i / 6) % 2 ? std::numeric_limits<float>::infinity() : 0.5f * Length(hi - lo) * u(rng));
  }
  CompareWithEmbree(p, rays, "cornell-box axis-aligned");
}

// A scene of bare triangles (no materials or lights are read by the traversal).
PreparedScene Soup(std::vector<Triangle> tris) {
  PreparedScene p;
  p.scene.triangles = std::move(tris);
  p.scene.triangle_info.resize(p.scene.triangles.size());
  for (int k = 0; k < 3; ++k) {
    p.scene.bounds_min[k] = 1e30f;
    p.scene.bounds_max[k] = -1e30f;
  }
  for (const Triangle& t : p.scene.triangles) {
    V3 v[3] = {ToV3(t.v0), ToV3(t.v0) + ToV3(t.e1), ToV3(t.v0) + ToV3(t.e2)};
    for (const V3& q : v) {
      const float c[3] = {q.x, q.y, q.z};
      for (int k = 0; k < 3; ++k) {
        p.scene.bounds_min[k] = std::min(p.scene.bounds_min[k], c[k]);
        p.scene.bounds_max[k] = std::max(p.scene.bounds_max[k], c[k]);
      }
    }
  }
  p.scene.globals.num_triangles = int(p.scene.triangles.size());
  p.bvh = BuildBvh(p.scene.triangles);
  ApplyBvhOrder(p.scene, p.bvh);
  return p;
}

Triangle MakeTriangle(V3 a, V3 b, V3 c) {
  Triangle t{};
  t.v0 = {a.x, a.y, a.z, 0};
  V3 e1 = b - a, e2 = c - a;
  t.e1 = {e1.x, e1.y, e1.z, 0};
  t.e2 = {e2.x, e2.y, e2.z, 0};
  return t;
}

// A root that is a single leaf (one triangle, then four), and a soup of random
// overlapping triangles of many sizes (deep tree, overlapping boxes).
TEST(TraversalEdgeCases, SingleLeafAndRandomSoup) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  auto point = [&](float s) { return V3{s * (u(rng) - 0.5f), s * (u(rng) - 0.5f), s * (u(rng) - 0.5f)}; };
  {
    PreparedScene p = Soup({MakeTriangle({-1, -1, 0}, {1, -1, 0}, {0, 1, 0})});
    ASSERT_EQ(p.bvh.inner_nodes, 1);
    CompareWithEmbree(p, RandomRays(p.scene, 5000, 1u, 0.5f), "one triangle");
  }
  {
    std::vector<Triangle> four;
    for (int i = 0; i < 4; ++i) four.push_back(MakeTriangle(point(2), point(2), point(2)));
    PreparedScene p = Soup(four);
    CompareWithEmbree(p, RandomRays(p.scene, 5000, 2u, 0.5f), "four triangles");
  }
  {
    std::vector<Triangle> soup;
    for (int i = 0; i < 20000; ++i) {
      V3 c = point(10);
      float size = std::pow(10.f, -2.f + 2.5f * u(rng));
      soup.push_back(MakeTriangle(c + point(size), c + point(size), c + point(size)));
    }
    PreparedScene p = Soup(soup);
    // The kernels' stack (SL_STACK_SIZE in kernels/scene/traverse.h) must hold every
    // sibling a ray can leave pending on the deepest path.
    EXPECT_LE(p.bvh.stack_need, kBvhStackSize);
    CompareWithEmbree(p, RandomRays(p.scene, 20000, 3u, 0.1f), "random soup");
  }
}


// Closest hit by testing every triangle (Moller-Trumbore in double precision): the
// reference for the box-rounding test below, which must not depend on any BVH.
HitRecord BruteForce(const Scene& s, const sl_float4& org, const sl_float4& dir) {
  HitRecord best;
  double tbest = org.w;
  const double o[3] = {org.x, org.y, org.z}, d[3] = {dir.x, dir.y, dir.z};
  auto cross = [](const double* a, const double* b, double* c) {
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
  };
  auto dot = [](const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
  for (size_t i = 0; i < s.triangles.size(); ++i) {
    const Triangle& t = s.triangles[i];
    const double v0[3] = {t.v0.x, t.v0.y, t.v0.z}, e1[3] = {t.e1.x, t.e1.y, t.e1.z}, e2[3] = {t.e2.x, t.e2.y, t.e2.z};
    double p[3], q[3], sv[3] = {o[0] - v0[0], o[1] - v0[1], o[2] - v0[2]};
    cross(d, e2, p);
    double det = dot(e1, p);
    if (det == 0) continue;
    double u = dot(sv, p) / det;
    if (u < 0 || u > 1) continue;
    cross(sv, e1, q);
    double v = dot(d, q) / det;
    if (v < 0 || u + v > 1) continue;
    double tt = dot(e2, q) / det;
    if (tt > 0 && tt < tbest) {
      tbest = tt;
      best.t = float(tt);
      best.tri = int(i);
      best.b1 = float(u);
      best.b2 = float(v);
    }
  }
  return best;
}

// Child boxes must contain their triangles after whatever the layout does to them
// (rounding, quantisation): a box rounded inward by even one step loses the hits near its
// faces. Triangles of many sizes and orientations, some in axis planes (flat boxes, whose
// faces the triangles lie on), and rays aimed at points just inside a corner of a
// triangle (barycentric 1e-3 from two edges: closer to the box face than any box step of
// 1/255 of a node's extent, so a box that is too small cuts it off, yet clear of edge
// ties). Every ray must hit at or
// before its target, at the distance a brute-force test of every triangle gives, and be
// occluded just past the target.
// Alpha-masked materials (SL_FEATURE_ALPHA_MASK): a soup whose triangles are opaque, masked
// above their cutoff (alpha 0.7 of 0.5: hits count) or masked below it (alpha 0.3: hits do
// not), against Embree with filter functions that drop the last kind. Closest hits must
// then come from behind the skipped triangles, and occlusion must look through them.
TEST(TraversalEdgeCases, AlphaMaskedTrianglesAreSkippedAsByEmbree) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  auto point = [&](float s) { return V3{s * (u(rng) - 0.5f), s * (u(rng) - 0.5f), s * (u(rng) - 0.5f)}; };
  std::vector<Triangle> soup;
  std::vector<int> material;
  for (int i = 0; i < 20000; ++i) {
    V3 c = point(10);
    float size = std::pow(10.f, -1.5f + 2.0f * u(rng));
    soup.push_back(MakeTriangle(c + point(size), c + point(size), c + point(size)));
    material.push_back(int(u(rng) * 3.f) % 3);
  }
  PreparedScene p = Soup(soup);
  for (size_t i = 0; i < p.scene.triangles.size(); ++i)
    p.scene.triangle_info[i].material = material[size_t(p.bvh.order[i])];
  for (float alpha : {1.0f, 0.7f, 0.3f}) {
    Material m{};
    m.base_color = {1, 1, 1, alpha};
    m.alpha_cutoff = 0.5f;
    m.flags = alpha < 1.0f ? SL_MAT_ALPHA_MASK : 0;
    p.scene.materials.push_back(m);
  }
  p.scene.globals.num_materials = int(p.scene.materials.size());
  std::vector<char> skip(p.scene.triangles.size());
  for (size_t i = 0; i < skip.size(); ++i) skip[i] = p.scene.triangle_info[i].material == 2;
  const Rays rays = RandomRays(p.scene, 20000, 5u, 0.1f);
  // The skipping matters: plain Embree's closest hit is a skipped triangle for many rays.
  EmbreeTracer plain(p.scene.triangles);
  int would_hit_skipped = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    const HitRecord h = plain.Closest(rays.org[i], rays.dir[i]);
    would_hit_skipped += h.hit() && skip[size_t(h.tri)];
  }
  EXPECT_GT(would_hit_skipped, 1000);
  CompareWithEmbree(p, rays, "alpha-masked soup", kFeatureAlphaMask, skip);
}

TEST(TraversalEdgeCases, BoxesContainTheirTrianglesBruteForce) {
  std::mt19937 rng(2024);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  auto point = [&](float s) { return V3{s * (u(rng) - 0.5f), s * (u(rng) - 0.5f), s * (u(rng) - 0.5f)}; };
  std::vector<Triangle> soup;
  for (int i = 0; i < 3000; ++i) {
    V3 c = point(20) + V3{3.1f, -1.3f, 0.7f};  // off the origin: coordinates on no coarse grid
    float size = std::pow(10.f, -1.f + 1.5f * u(rng));
    V3 a = c + point(size), b = c + point(size), e = c + point(size);
    if (i % 3 == 0) {  // in the plane x = c.x, y = c.y or z = c.z
      int axis = (i / 3) % 3;
      float* pa[3] = {&a.x, &a.y, &a.z}, *pb[3] = {&b.x, &b.y, &b.z}, *pe[3] = {&e.x, &e.y, &e.z};
      *pb[axis] = *pe[axis] = *pa[axis];
    }
    soup.push_back(MakeTriangle(a, b, e));
  }
  PreparedScene p = Soup(soup);
  Rays rays;
  std::vector<float> target_t;
  const float w = 1e-3f;
  for (int i = 0; i < 20000; ++i) {
    const Triangle& t = p.scene.triangles[size_t(u(rng) * p.scene.triangles.size()) % p.scene.triangles.size()];
    int corner = i % 3;
    float b1 = corner == 1 ? 1 - 2 * w : w, b2 = corner == 2 ? 1 - 2 * w : w;
    if (corner == 0) b1 = b2 = w;
    V3 q = ToV3(t.v0) + ToV3(t.e1) * b1 + ToV3(t.e2) * b2;
    // From a distance in proportion to the triangle, so that the aim is true to far better
    // than the margin w (float rounding of the direction and the coordinates).
    float size = std::sqrt(Length(Cross(ToV3(t.e1), ToV3(t.e2))));
    V3 o = q + UniformSphere(rng) * (size * (0.2f + 5.f * u(rng)));
    V3 dir = Normalize(q - o);
    float dist = Length(q - o);
    rays.Add(o, dir, std::numeric_limits<float>::infinity());
    target_t.push_back(dist);
  }
  ClTracer cl(Device(), p);
  cl.SetRays(rays);
  cl.RunClosest();
  std::vector<HitRecord> ours = cl.ReadClosest();
  Rays shadow = rays;
  for (size_t i = 0; i < shadow.size(); ++i) shadow.org[i].w = target_t[i] * 1.001f;
  cl.SetRays(shadow);
  cl.RunOccluded();
  std::vector<int> occ = cl.ReadOccluded();
  // The same triangle at the same distance as brute force (up to float against double
  // rounding); a different answer only on an edge tie, or between triangles within 1e-5
  // of each other in t. Occlusion as brute force says, except on such ties or where the
  // hit is within 1e-5 of tmax.
  int failures = 0, ties = 0, aimed_hits = 0;
  auto near_edge = [](const HitRecord& h) { return h.hit() && h.EdgeDistance() < kEdge; };
  V3 lo, hi;
  SceneBox(p.scene, &lo, &hi, 0.f);
  TCompare tclose{1e-6f * Length(hi - lo)};  // t next to the origin carries the coordinates' rounding
  for (size_t i = 0; i < rays.size(); ++i) {
    HitRecord ref = BruteForce(p.scene, rays.org[i], rays.dir[i]);
    const HitRecord& k = ours[i];
    bool tie = near_edge(k) || near_edge(ref);
    bool ok = k.hit() == ref.hit();
    if (ok && k.hit()) {
      ok = tclose(k.t, ref.t, k.tri == ref.tri ? kTRel : kTieTRel);
    }
    bool ref_occ = ref.hit() && ref.t < shadow.org[i].w;
    if (ok && bool(occ[i]) != ref_occ) ok = false, tie = tie || tclose(ref.t, shadow.org[i].w, kTieTRel);
    if (!ok && tie) {
      ++ties;
      continue;
    }
    aimed_hits += k.hit() && std::fabs(k.t - target_t[i]) <= 1e-3f * target_t[i];
    if (!ok && ++failures <= 10)
      ADD_FAILURE() << "ray " << i << " aimed at t " << target_t[i] << ": ours tri " << k.tri << " t " << k.t
                    << ", brute force tri " << ref.tri << " t " << ref.t << "; occluded " << occ[i]
                    << ", brute force " << ref_occ;
  }
  EXPECT_LE(ties, std::max(kMinTies, int(kTieFraction * rays.size())));
  // Most rays reach the corner they were aimed at (or the test would say little).
  EXPECT_GT(aimed_hits, int(rays.size() / 2));
  std::printf("[          ] box rounding: %zu tris, %zu rays, %d at their target, %d ties\n",
              p.scene.triangles.size(), rays.size(), aimed_hits, ties);
  EXPECT_EQ(failures, 0);
}

}  // namespace
}  // namespace selmlt
