// Tracing the same rays with the kernels' traversal (kernels/tests/traverse_probe.cl on
// the OpenCL device) and with Embree over the same triangles, for
// tests/unit/test_traversal.cpp and bench/bench_rays.cpp. Header-only so that the
// benchmark can use it without the test support library.
#pragma once

#include <embree3/rtcore.h>
#include <selmlt/scene.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "accel/bvh.h"
#include "cl/program.h"
#include "render/device_scene.h"

namespace selmlt::probe {

struct V3 {
  float x = 0, y = 0, z = 0;
};
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(V3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
inline float Dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 Cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline float Length(V3 a) { return std::sqrt(Dot(a, a)); }
inline V3 Normalize(V3 a) { return a * (1.0f / Length(a)); }
inline V3 ToV3(const sl_float4& v) { return {v.x, v.y, v.z}; }

// Rays as the probe kernels take them: org.w is tmax.
struct Rays {
  std::vector<sl_float4> org, dir;
  size_t size() const { return org.size(); }
  void Add(V3 o, V3 d, float tmax) {
    org.push_back({o.x, o.y, o.z, tmax});
    dir.push_back({d.x, d.y, d.z, 0.f});
  }
  void Append(const Rays& r) {
    org.insert(org.end(), r.org.begin(), r.org.end());
    dir.insert(dir.end(), r.dir.begin(), r.dir.end());
  }
};

struct HitRecord {
  float t = 0;
  int tri = -1;  // BVH order; -1: miss
  float b1 = 0, b2 = 0;
  bool hit() const { return tri >= 0; }
  // Smallest barycentric: how close the hit is to an edge of its triangle.
  float EdgeDistance() const { return std::min({b1, b2, 1.0f - b1 - b2}); }
};

// A scene loaded the way the renderer loads it, in BVH order.
struct PreparedScene {
  Scene scene;
  Bvh bvh;
};

inline PreparedScene Prepare(const std::string& path) {
  LoadOptions opts;
  opts.env_white = true;  // scenes without emitters load too
  PreparedScene p;
  p.scene = LoadScene(path, opts);
  p.bvh = BuildBvh(p.scene.triangles);
  ApplyBvhOrder(p.scene, p.bvh);
  return p;
}

// ---- Embree over the same triangles (primID = triangle index in BVH order) ----

class EmbreeTracer {
 public:
  // `skip` (if not empty: one flag per triangle, BVH order): triangles whose hits do not
  // count, as an alpha-masked material below its cutoff, through Embree's filter functions.
  explicit EmbreeTracer(const std::vector<Triangle>& tris, std::vector<char> skip = {}) : skip_(std::move(skip)) {
    device_ = rtcNewDevice(nullptr);
    if (!device_) throw std::runtime_error("rtcNewDevice failed");
    scene_ = rtcNewScene(device_);
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);
    RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), 3 * tris.size()));
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               3 * sizeof(unsigned), tris.size()));
    for (size_t i = 0; i < tris.size(); ++i) {
      V3 p0 = ToV3(tris[i].v0), p1 = p0 + ToV3(tris[i].e1), p2 = p0 + ToV3(tris[i].e2);
      for (int k = 0; k < 3; ++k) {
        V3 p = k == 0 ? p0 : k == 1 ? p1 : p2;
        v[9 * i + 3 * k + 0] = p.x;
        v[9 * i + 3 * k + 1] = p.y;
        v[9 * i + 3 * k + 2] = p.z;
        idx[3 * i + k] = unsigned(3 * i + k);
      }
    }
    if (!skip_.empty()) {
      if (skip_.size() != tris.size()) throw std::invalid_argument("EmbreeTracer: one skip flag per triangle");
      rtcSetGeometryUserData(g, this);
      rtcSetGeometryIntersectFilterFunction(g, Filter);
      rtcSetGeometryOccludedFilterFunction(g, Filter);
    }
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene_, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene_);
  }
  ~EmbreeTracer() {
    rtcReleaseScene(scene_);
    rtcReleaseDevice(device_);
  }
  EmbreeTracer(const EmbreeTracer&) = delete;
  EmbreeTracer& operator=(const EmbreeTracer&) = delete;

  RTCScene scene() const { return scene_; }

  static void SetRay(RTCRay& r, const sl_float4& o, const sl_float4& d) {
    r.org_x = o.x;
    r.org_y = o.y;
    r.org_z = o.z;
    r.tnear = 0.f;
    r.dir_x = d.x;
    r.dir_y = d.y;
    r.dir_z = d.z;
    r.time = 0.f;
    r.tfar = o.w;
    r.mask = ~0u;
    r.id = 0;
    r.flags = 0;
  }

  HitRecord Closest(const sl_float4& o, const sl_float4& d) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh;
    SetRay(rh.ray, o, d);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &ctx, &rh);
    HitRecord h;
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
      h.t = rh.ray.tfar;
      h.tri = int(rh.hit.primID);
      h.b1 = rh.hit.u;
      h.b2 = rh.hit.v;
    } else {
      h.t = o.w;
    }
    return h;
  }

  bool Occluded(const sl_float4& o, const sl_float4& d) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay r;
    SetRay(r, o, d);
    rtcOccluded1(scene_, &ctx, &r);
    return r.tfar < 0.f;  // Embree sets tfar = -inf on a hit
  }

 private:
  static void Filter(const RTCFilterFunctionNArguments* args) {
    const auto* self = static_cast<const EmbreeTracer*>(args->geometryUserPtr);
    for (unsigned i = 0; i < args->N; ++i)
      if (args->valid[i] != 0 && self->skip_[RTCHitN_primID(args->hit, args->N, i)]) args->valid[i] = 0;
  }

  std::vector<char> skip_;
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

// ---- the kernels' traversal on the OpenCL device ----

class ClTracer {
 public:
  // Built without feature defines unless `features` says (kFeatureAlphaMask: the
  // comparison is then with Embree skipping the masked triangles).
  ClTracer(DeviceContext& dc, const PreparedScene& p, unsigned features = 0) : dc_(dc) {
    // traverse.h reads no feature but the alpha mask: one program for every scene, not a cold compile per feature set.
    program_ = BuildProgram(dc, "tests/traverse_probe.cl", FeatureDefines(features));
    closest_ = cl::Kernel(program_, "probe_closest");
    occluded_ = cl::Kernel(program_, "probe_occluded");
    dscene_ = UploadScene(dc, p.scene, p.bvh);
    first_ray_arg_ = dscene_.SetArgs(closest_, 0);
    dscene_.SetArgs(occluded_, 0);
  }

  // Uploads the rays (not timed by the Run* calls).
  void SetRays(const Rays& r) {
    n_ = r.size();
    size_t bytes = std::max<size_t>(n_, 1) * sizeof(sl_float4);
    org_ = cl::Buffer(dc_.context, CL_MEM_READ_ONLY, bytes);
    dir_ = cl::Buffer(dc_.context, CL_MEM_READ_ONLY, bytes);
    hit_ = cl::Buffer(dc_.context, CL_MEM_WRITE_ONLY, bytes);
    occ_ = cl::Buffer(dc_.context, CL_MEM_WRITE_ONLY, std::max<size_t>(n_, 1) * sizeof(int));
    if (n_) {
      dc_.queue.enqueueWriteBuffer(org_, CL_TRUE, 0, n_ * sizeof(sl_float4), r.org.data());
      dc_.queue.enqueueWriteBuffer(dir_, CL_TRUE, 0, n_ * sizeof(sl_float4), r.dir.data());
    }
    int a = first_ray_arg_;
    for (cl::Kernel* k : {&closest_, &occluded_}) {
      k->setArg(a + 0, org_);
      k->setArg(a + 1, dir_);
      k->setArg(a + 2, k == &closest_ ? hit_ : occ_);
      k->setArg(a + 3, int(n_));
    }
  }

  // Runs one kernel over all rays; returns the seconds from enqueue to finish.
  double RunClosest() { return Run(closest_); }
  double RunOccluded() { return Run(occluded_); }

  std::vector<HitRecord> ReadClosest() {
    std::vector<sl_float4> raw(n_);
    if (n_) dc_.queue.enqueueReadBuffer(hit_, CL_TRUE, 0, n_ * sizeof(sl_float4), raw.data());
    std::vector<HitRecord> out(n_);
    for (size_t i = 0; i < n_; ++i) {
      out[i].t = raw[i].x;
      std::memcpy(&out[i].tri, &raw[i].y, sizeof(int));
      out[i].b1 = raw[i].z;
      out[i].b2 = raw[i].w;
    }
    return out;
  }
  std::vector<int> ReadOccluded() {
    std::vector<int> out(n_);
    if (n_) dc_.queue.enqueueReadBuffer(occ_, CL_TRUE, 0, n_ * sizeof(int), out.data());
    return out;
  }

 private:
  double Run(cl::Kernel& k) {
    if (!n_) return 0;
    size_t local = 64;
    size_t global = (n_ + local - 1) / local * local;
    auto t0 = std::chrono::steady_clock::now();
    dc_.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(global), cl::NDRange(local));
    dc_.queue.finish();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  DeviceContext& dc_;
  cl::Program program_;
  cl::Kernel closest_, occluded_;
  DeviceScene dscene_;
  int first_ray_arg_ = 0;
  size_t n_ = 0;
  cl::Buffer org_, dir_, hit_, occ_;
};

// ---- ray generation ----

inline V3 UniformSphere(std::mt19937& rng) {
  std::uniform_real_distribution<float> u(0.f, 1.f);
  float z = 1.f - 2.f * u(rng), phi = 6.2831853f * u(rng);
  float r = std::sqrt(std::max(0.f, 1.f - z * z));
  return {r * std::cos(phi), r * std::sin(phi), z};
}

// Camera ray through image position (fx, fy), as kernels/camera/camera.h computes it.
inline V3 CameraDirection(const Camera& c, float fx, float fy) {
  float sx = (2.f * fx / float(c.width) - 1.f) * c.tan_half_x;
  float sy = (1.f - 2.f * fy / float(c.height)) * c.tan_half_y;
  return Normalize(ToV3(c.forward) + ToV3(c.right) * sx + ToV3(c.up) * sy);
}

inline void SceneBox(const Scene& s, V3* lo, V3* hi, float enlarge) {
  V3 a{s.bounds_min[0], s.bounds_min[1], s.bounds_min[2]}, b{s.bounds_max[0], s.bounds_max[1], s.bounds_max[2]};
  V3 m = (b - a) * enlarge;
  float pad = 1e-3f * std::max(Length(b - a), 1e-3f);
  *lo = a - m - V3{pad, pad, pad};
  *hi = b + m + V3{pad, pad, pad};
}

// Origins uniform in the scene's box enlarged by `enlarge` on each side, directions
// uniform; tmax infinite for half of them, else a random fraction of the box diagonal.
inline Rays RandomRays(const Scene& s, size_t n, unsigned seed, float enlarge = 0.05f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  V3 lo, hi;
  SceneBox(s, &lo, &hi, enlarge);
  float diag = Length(hi - lo);
  Rays r;
  for (size_t i = 0; i < n; ++i) {
    V3 o{lo.x + u(rng) * (hi.x - lo.x), lo.y + u(rng) * (hi.y - lo.y), lo.z + u(rng) * (hi.z - lo.z)};
    float tmax = (i & 1) ? std::numeric_limits<float>::infinity() : diag * (0.05f + u(rng));
    r.Add(o, UniformSphere(rng), tmax);
  }
  return r;
}

// Camera rays through random positions of the image.
inline Rays RandomCameraRays(const Scene& s, size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  Rays r;
  V3 o = ToV3(s.camera.position);
  for (size_t i = 0; i < n; ++i)
    r.Add(o, CameraDirection(s.camera, u(rng) * s.camera.width, u(rng) * s.camera.height),
          std::numeric_limits<float>::infinity());
  return r;
}

// Camera rays through every pixel centre of a width x height image, in 4x4 tiles so that
// consecutive rays (and Embree's 8- and 16-ray packets) are coherent.
inline Rays TiledCameraRays(const Scene& s, int width, int height) {
  Camera c = s.camera;
  c.width = width;
  c.height = height;
  Rays r;
  V3 o = ToV3(c.position);
  for (int ty = 0; ty < height; ty += 4)
    for (int tx = 0; tx < width; tx += 4)
      for (int y = ty; y < std::min(ty + 4, height); ++y)
        for (int x = tx; x < std::min(tx + 4, width); ++x)
          r.Add(o, CameraDirection(c, x + 0.5f, y + 0.5f), std::numeric_limits<float>::infinity());
  return r;
}

// Geometric normal of a triangle (unit, unoriented).
inline V3 GeometricNormal(const Triangle& t) { return Normalize(Cross(ToV3(t.e1), ToV3(t.e2))); }

// Path-tracing-like secondary rays from the hits of `primary`: one cosine-distributed
// bounce about the geometric normal on the side the ray came from, and one shadow ray to
// a uniform point on a random emissive triangle (random direction with a finite tmax
// when the scene has none). Origins are offset by the scene's ray epsilon.
inline void SecondaryRays(const Scene& s, const Rays& primary, const std::vector<HitRecord>& hits, unsigned seed,
                          Rays* bounce, Rays* shadow) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<int> emitters;
  for (const Light& l : s.lights)
    if (l.type == SL_LIGHT_TRIANGLE) emitters.push_back(l.triangle);
  float eps = std::max(s.globals.ray_epsilon, 1e-6f);
  float radius = std::max(s.globals.scene_radius, 1e-3f);
  for (size_t i = 0; i < hits.size(); ++i) {
    const HitRecord& h = hits[i];
    if (!h.hit()) continue;
    const Triangle& tri = s.triangles[h.tri];
    V3 o = ToV3(primary.org[i]), d = ToV3(primary.dir[i]);
    V3 p = o + d * h.t;
    V3 n = GeometricNormal(tri);
    if (Dot(n, d) > 0) n = n * -1.f;
    p = p + n * eps;
    // Cosine-weighted bounce.
    V3 t = std::fabs(n.x) > 0.5f ? V3{0, 1, 0} : V3{1, 0, 0};
    V3 bx = Normalize(Cross(t, n)), by = Cross(n, bx);
    float r = std::sqrt(u(rng)), phi = 6.2831853f * u(rng);
    float lx = r * std::cos(phi), ly = r * std::sin(phi), lz = std::sqrt(std::max(0.f, 1.f - lx * lx - ly * ly));
    bounce->Add(p, Normalize(bx * lx + by * ly + n * lz), std::numeric_limits<float>::infinity());
    // Shadow ray.
    if (!emitters.empty()) {
      const Triangle& e = s.triangles[emitters[size_t(u(rng) * emitters.size()) % emitters.size()]];
      float a = u(rng), b = u(rng);
      if (a + b > 1.f) a = 1.f - a, b = 1.f - b;
      V3 q = ToV3(e.v0) + ToV3(e.e1) * a + ToV3(e.e2) * b;
      V3 w = q - p;
      float dist = Length(w);
      if (dist < 4 * eps) continue;
      shadow->Add(p, w * (1.f / dist), dist * (1.f - 1e-4f) - eps);
    } else {
      V3 w = UniformSphere(rng);
      if (Dot(w, n) < 0) w = w * -1.f;
      shadow->Add(p, w, 2.f * radius);
    }
  }
}

// Every shared scene (under shared_dir/scenes) and the project's own scenes/*/*.gltf:
// the scene set of the traversal test and the ray benchmark. Shared scenes that are
// missing are listed anyway when `keep_missing` (the test then fails loudly on them).
inline std::vector<std::string> AllTestScenes(const std::string& shared_dir, const std::string& source_dir,
                                              bool keep_missing) {
  std::vector<std::string> out;
  std::string shared = shared_dir + "/scenes/";
  for (const char* f : {"conv-cornell-box-measured/cornell-box.gltf", "conv-CornellBox-Sphere/CornellBox-Sphere.gltf",
                        "conv-veach-mis/veach-mis.gltf", "cornell_box_hwrt/cornell_box.glb",
                        "EmissiveStrengthTest/EmissiveStrengthTest.glb",
                        "TransmissionRoughnessTest/TransmissionRoughnessTest.glb", "AttenuationTest/AttenuationTest.glb",
                        "TransmissionTest/TransmissionTest.glb", "LightsPunctualLamp/LightsPunctualLamp.gltf",
                        "GlassVaseFlowers/GlassVaseFlowers.glb"})
    if (keep_missing || std::filesystem::exists(shared + f)) out.push_back(shared + f);
  std::vector<std::string> own;
  std::error_code ec;
  for (auto& dir : std::filesystem::directory_iterator(source_dir + "/scenes", ec)) {
    if (!dir.is_directory()) continue;
    for (auto& f : std::filesystem::directory_iterator(dir.path()))
      if (f.path().extension() == ".gltf") own.push_back(f.path().string());
  }
  std::sort(own.begin(), own.end());
  out.insert(out.end(), own.begin(), own.end());
  return out;
}

}  // namespace selmlt::probe
