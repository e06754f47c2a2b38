// Ray throughput: the kernels' BVH traversal (kernels/scene/traverse.h through
// kernels/tests/traverse_probe.cl) on the OpenCL device against Embree on the same rays
// and the same number of CPU threads as the device has compute units.
//
// Per scene: camera rays through every pixel of a W x H image (4x4 tiles), one cosine
// bounce ray per camera hit (closest-hit set = camera + bounce rays), and one shadow ray
// per camera hit towards a random point of a random emissive triangle (a random
// direction when the scene has none). Rates are M rays/s, the median of --reps runs,
// excluding uploads and read-backs.
//
//   bench_rays [--csv FILE] [--reps N] [--size W] [--threads N] [--device SPEC] [scene ...]
#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "ray_probe.h"

using namespace selmlt;
using namespace selmlt::probe;

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Seconds(const std::function<void()>& f) {
  auto t0 = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Runs body(begin, end) over [0, n) in blocks handed out to `threads` threads.
void Parallel(size_t n, int threads, size_t block, const std::function<void(size_t, size_t)>& body) {
  std::atomic<size_t> next{0};
  auto work = [&] {
    for (;;) {
      size_t b = next.fetch_add(block);
      if (b >= n) return;
      body(b, std::min(n, b + block));
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
}

// Embree single rays and packets of W over the rays, `threads` threads. Each call returns
// the number of hits (so nothing is optimised away).
class EmbreeRunner {
 public:
  EmbreeRunner(const EmbreeTracer& e, const Rays& r, int threads) : e_(e), r_(r), threads_(threads) {}

  size_t Closest1() {
    std::atomic<size_t> hits{0};
    Parallel(r_.size(), threads_, 1024, [&](size_t b, size_t end) {
      size_t h = 0;
      for (size_t i = b; i < end; ++i) h += e_.Closest(r_.org[i], r_.dir[i]).hit();
      hits += h;
    });
    return hits;
  }
  size_t Occluded1() {
    std::atomic<size_t> hits{0};
    Parallel(r_.size(), threads_, 1024, [&](size_t b, size_t end) {
      size_t h = 0;
      for (size_t i = b; i < end; ++i) h += e_.Occluded(r_.org[i], r_.dir[i]);
      hits += h;
    });
    return hits;
  }

  template <int W, class RayHitW, class RayW>
  size_t Packets(bool occlusion) {
    std::atomic<size_t> hits{0};
    Parallel(r_.size(), threads_, 1024, [&](size_t b, size_t end) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      alignas(64) int valid[W];
      alignas(64) RayHitW rh;
      size_t h = 0;
      for (size_t p = b; p < end; p += W) {
        RayW& ray = rh.ray;
        for (int k = 0; k < W; ++k) {
          size_t i = p + k;
          valid[k] = i < end ? -1 : 0;
          const sl_float4& o = r_.org[i < end ? i : p];
          const sl_float4& d = r_.dir[i < end ? i : p];
          ray.org_x[k] = o.x;
          ray.org_y[k] = o.y;
          ray.org_z[k] = o.z;
          ray.tnear[k] = 0.f;
          ray.dir_x[k] = d.x;
          ray.dir_y[k] = d.y;
          ray.dir_z[k] = d.z;
          ray.time[k] = 0.f;
          ray.tfar[k] = o.w;
          ray.mask[k] = ~0u;
          ray.id[k] = unsigned(k);
          ray.flags[k] = 0;
          rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
          rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
        }
        if (occlusion) {
          Occluded(valid, &rh.ray, &ctx);
          for (int k = 0; k < W; ++k) h += valid[k] && rh.ray.tfar[k] < 0.f;
        } else {
          Intersect(valid, &rh, &ctx);
          for (int k = 0; k < W; ++k) h += valid[k] && rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
        }
      }
      hits += h;
    });
    return hits;
  }

 private:
  void Intersect(const int* valid, RTCRayHit8* rh, RTCIntersectContext* c) { rtcIntersect8(valid, e_.scene(), c, rh); }
  void Intersect(const int* valid, RTCRayHit16* rh, RTCIntersectContext* c) {
    rtcIntersect16(valid, e_.scene(), c, rh);
  }
  void Occluded(const int* valid, RTCRay8* r, RTCIntersectContext* c) { rtcOccluded8(valid, e_.scene(), c, r); }
  void Occluded(const int* valid, RTCRay16* r, RTCIntersectContext* c) { rtcOccluded16(valid, e_.scene(), c, r); }

  const EmbreeTracer& e_;
  const Rays& r_;
  int threads_;
};

struct Row {
  std::string scene;
  size_t tris = 0, n_closest = 0, n_shadow = 0;
  double ours_c = 0, e1_c = 0, e8_c = 0, e16_c = 0;
  double ours_s = 0, e1_s = 0, e8_s = 0, e16_s = 0;
  double ratio_c = 0, ratio_s = 0;  // median over rounds of ours / emb1
};

// Times the runs interleaved (one of each per round, after one untimed warm-up round:
// PoCL compiles the work-group function on the first launch), so that load from other
// processes falls on all of them alike. rates[i]: M rays/s of the median time of run i;
// *ratio: the median over rounds of time(run 1) / time(run 0), i.e. rate 0 / rate 1.
std::vector<double> Rates(size_t rays, int reps, const std::vector<std::function<void()>>& runs, double* ratio) {
  for (auto& f : runs) f();
  std::vector<std::vector<double>> t(runs.size());
  std::vector<double> ratios;
  for (int r = 0; r < reps; ++r) {
    for (size_t i = 0; i < runs.size(); ++i) t[i].push_back(Seconds(runs[i]));
    if (runs.size() > 1 && t[0].back() > 0) ratios.push_back(t[1].back() / t[0].back());
  }
  std::vector<double> out;
  for (auto& ti : t) {
    double m = Median(ti);
    out.push_back(m > 0 ? rays / m * 1e-6 : 0);
  }
  *ratio = ratios.empty() ? 0 : Median(ratios);
  return out;
}

std::vector<std::string> DefaultScenes() {
  return probe::AllTestScenes(SELMLT_SHARED_DIR, SELMLT_SOURCE_DIR, false);
}

void Usage() {
  std::fprintf(stderr,
               "usage: bench_rays [--csv FILE] [--reps N] [--size W] [--threads N] [--device SPEC] [scene.gltf ...]\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::string csv, device_spec;
  int reps = 5, size = 512, threads = 0;
  std::vector<std::string> scenes;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        Usage();
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--csv") csv = value();
    else if (a == "--reps") reps = std::max(1, std::atoi(value().c_str()));
    else if (a == "--size") size = std::max(4, std::atoi(value().c_str()));
    else if (a == "--threads") threads = std::atoi(value().c_str());
    else if (a == "--device") device_spec = value();
    else if (a == "-h" || a == "--help") {
      Usage();
      return 0;
    } else if (!a.empty() && a[0] == '-') {
      Usage();
      return 2;
    } else scenes.push_back(a);
  }
  if (scenes.empty()) scenes = DefaultScenes();

  DeviceContext dc(ChooseDevice(device_spec));
  if (threads <= 0) threads = std::max(1, dc.info.compute_units);
  std::printf("device: %s\nEmbree threads: %d, image %dx%d, median of %d runs, M rays/s\n",
              dc.info.Describe().c_str(), threads, size, size, reps);

  std::vector<Row> rows;
  std::printf("%-46s %7s %7s %7s | %7s %7s %7s %7s %6s | %7s %7s %7s %7s %6s\n", "scene", "tris", "closest", "shadow",
              "ours", "emb1", "emb8", "emb16", "ratio", "ours", "emb1", "emb8", "emb16", "ratio");
  for (const std::string& path : scenes) {
    Row row;
    std::filesystem::path fp(path);
    row.scene = (fp.parent_path().filename() / fp.filename()).string();  // two cornell-box.gltf
    try {
      PreparedScene p = Prepare(path);
      row.tris = p.scene.triangles.size();
      EmbreeTracer embree(p.scene.triangles);
      Rays primary = TiledCameraRays(p.scene, size, size);
      std::vector<HitRecord> hits(primary.size());
      Parallel(primary.size(), threads, 1024, [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) hits[i] = embree.Closest(primary.org[i], primary.dir[i]);
      });
      Rays bounce, shadow;
      SecondaryRays(p.scene, primary, hits, 2024u, &bounce, &shadow);
      Rays closest = primary;
      closest.Append(bounce);
      row.n_closest = closest.size();
      row.n_shadow = shadow.size();

      ClTracer cl(dc, p);
      cl.SetRays(closest);
      EmbreeRunner ec(embree, closest, threads);
      std::vector<double> rc = Rates(closest.size(), reps,
                                     {[&] { cl.RunClosest(); }, [&] { ec.Closest1(); },
                                      [&] { ec.Packets<8, RTCRayHit8, RTCRay8>(false); },
                                      [&] { ec.Packets<16, RTCRayHit16, RTCRay16>(false); }},
                                     &row.ratio_c);
      row.ours_c = rc[0], row.e1_c = rc[1], row.e8_c = rc[2], row.e16_c = rc[3];
      if (shadow.size()) {
        cl.SetRays(shadow);
        EmbreeRunner es(embree, shadow, threads);
        std::vector<double> rs = Rates(shadow.size(), reps,
                                       {[&] { cl.RunOccluded(); }, [&] { es.Occluded1(); },
                                        [&] { es.Packets<8, RTCRayHit8, RTCRay8>(true); },
                                        [&] { es.Packets<16, RTCRayHit16, RTCRay16>(true); }},
                                       &row.ratio_s);
        row.ours_s = rs[0], row.e1_s = rs[1], row.e8_s = rs[2], row.e16_s = rs[3];
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", path.c_str(), e.what());
      continue;
    }
    std::printf("%-46s %7zu %7zu %7zu | %7.2f %7.2f %7.2f %7.2f %6.3f | %7.2f %7.2f %7.2f %7.2f %6.3f\n",
                row.scene.c_str(), row.tris, row.n_closest, row.n_shadow, row.ours_c, row.e1_c, row.e8_c, row.e16_c,
                row.ratio_c, row.ours_s, row.e1_s, row.e8_s, row.e16_s, row.ratio_s);
    std::fflush(stdout);
    rows.push_back(row);
  }
  std::printf("ratio = ours / Embree rtcIntersect1 (closest), ours / rtcOccluded1 (shadow): median over rounds\n");

  if (!csv.empty()) {
    std::ofstream f(csv);
    if (!f) {
      std::fprintf(stderr, "cannot write %s\n", csv.c_str());
      return 1;
    }
    f << "scene,triangles,closest_rays,shadow_rays,ours_closest_mrays,embree1_closest_mrays,embree8_closest_mrays,"
         "embree16_closest_mrays,ratio_closest,ours_shadow_mrays,embree1_shadow_mrays,embree8_shadow_mrays,"
         "embree16_shadow_mrays,ratio_shadow,threads,device\n";
    for (const Row& r : rows)
      f << r.scene << "," << r.tris << "," << r.n_closest << "," << r.n_shadow << "," << r.ours_c << "," << r.e1_c
        << "," << r.e8_c << "," << r.e16_c << "," << r.ratio_c << "," << r.ours_s << ","
        << r.e1_s << "," << r.e8_s << "," << r.e16_s << "," << r.ratio_s << "," << threads
        << ",\"" << dc.info.name << "\"\n";
    std::printf("wrote %s\n", csv.c_str());
  }
  return 0;
}
