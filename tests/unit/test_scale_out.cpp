// Scale-out (issue 8): the job's collectives (src/scale/team.h), how a pass is shared out
// (balance.h), disjoint random streams (streams.h), and whole renders on two devices in
// one process (PoCL exposes the CPU twice with POCL_DEVICES="pthread pthread") and on two
// MPI ranks (mpirun -np 2, when selmlt was built with MPI), against one device: images
// within their noise, the merged MMLT normalisation within its standard error, a failed
// device reported with the others' work kept.
#include <gtest/gtest.h>

#include <selmlt/image.h>
#include <selmlt/render.h>
#include <selmlt/scene.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <signal.h>

#include "accel/bvh.h"
#include "cl/device.h"
#include "render/session.h"
#include "scale/balance.h"
#include "scale/streams.h"
#include "scale/team.h"
#include "test_support.h"

using namespace selmlt;

// ---- streams ----------------------------------------------------------------------------

TEST(ScaleStreams, AJobOfOneUsesEveryIndexFromZero) {
  StreamRange r = MemberStreams(0, 1);
  EXPECT_EQ(r.base, 0u);
  EXPECT_EQ(r.size, uint64_t(1) << 32);
}

TEST(ScaleStreams, MembersGetDisjointRangesForAnyCount) {
  std::vector<int> counts;
  for (int n = 1; n <= 70; ++n) counts.push_back(n);
  for (int n : {97, 128, 255, 256, 1000, 1023, 4096, 65535}) counts.push_back(n);
  for (int n : counts) {
    uint64_t end = 0;
    for (int m = 0; m < n; ++m) {
      StreamRange r = MemberStreams(m, n);
      // In order and non-overlapping: each range starts where the last one ended or later.
      ASSERT_GE(uint64_t(r.base), end) << m << " of " << n;
      end = uint64_t(r.base) + r.size;
      ASSERT_LE(end, uint64_t(1) << 32) << m << " of " << n;
      ASSERT_GE(r.size, (uint64_t(1) << 32) / uint64_t(n)) << m << " of " << n;
      // An index is in its own member's range and in no neighbour's.
      ASSERT_TRUE(r.Contains(r.base));
      ASSERT_TRUE(r.Contains(end - 1));
      if (m + 1 < n) ASSERT_FALSE(MemberStreams(m + 1, n).Contains(end - 1));
      if (m > 0) ASSERT_FALSE(MemberStreams(m - 1, n).Contains(r.base));
    }
  }
}

// ---- sharing out a pass ------------------------------------------------------------------

TEST(ScaleBalance, WithoutATargetEachDoesWhatItCan) {
  auto c = ShareOutPass({300.0, 100.0, 0.0}, {100.0, 100.0, 100.0}, 0.0);
  EXPECT_EQ(c, (std::vector<long>{3, 1, 0}));
}

TEST(ScaleBalance, NearTheTargetTheRestGoesByRateAndSumsExactly) {
  // Samples per pixel of 1000 pixels: rates 3:1, 3 left of the 4 they could do.
  auto c = ShareOutPass({3000.0, 1000.0}, {1000.0, 1000.0}, 3000.0);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0] + c[1], 3);
  EXPECT_GT(c[0], c[1]);
  for (double left : {1.0, 2.0, 5.0, 7.0, 8.0}) {
    auto d = ShareOutPass({5000.0, 3000.0, 1000.0}, {1000.0, 1000.0, 1000.0}, left * 1000.0);
    EXPECT_EQ(d[0] + d[1] + d[2], long(left)) << left;
    EXPECT_GE(d[0], d[1]) << left;
    EXPECT_GE(d[1], d[2]) << left;
  }
  // More left than a pass does: each does what it can.
  EXPECT_EQ(ShareOutPass({3000.0, 1000.0}, {1000.0, 1000.0}, 7000.0), (std::vector<long>{3, 1}));
}

TEST(ScaleBalance, AMemberWithNothingToDoGetsNothing) {
  auto c = ShareOutPass({5000.0, 0.0}, {1000.0, 0.0}, 3000.0);
  EXPECT_EQ(c, (std::vector<long>{3, 0}));
  EXPECT_EQ(ShareOutPass({0.0, 0.0}, {0.0, 0.0}, 10.0), (std::vector<long>{0, 0}));
}

TEST(ScaleBalance, UnequalCountsOvershootByLessThanOneCount) {
  // MMLT: a count is a mutation of every chain, 1500 and 2500 effective chains.
  auto c = ShareOutPass({15000.0, 25000.0}, {1500.0, 2500.0}, 10000.0);
  const double work = double(c[0]) * 1500 + double(c[1]) * 2500;
  EXPECT_GE(work, 10000.0);
  EXPECT_LT(work, 10000.0 + 2500.0);
}

// ---- the team's collectives, members in threads -----------------------------------------

TEST(ScaleTeam, SumGatherAndBroadcastAcrossThreads) {
  const int n = 3;
  auto hub = MakeTeamHub(n);
  std::vector<std::vector<double>> sums(n), gathers(n);
  std::vector<std::vector<float>> casts(n);
  std::vector<std::thread> threads;
  for (int i = 0; i < n; ++i)
    threads.emplace_back([&, i] {
      Team t(hub, i);
      EXPECT_EQ(t.Size(), n);
      EXPECT_EQ(t.Index(), i);
      for (int round = 0; round < 50; ++round) {  // many rounds: a race would show
        std::vector<double> v = {double(i), 1.0, double(round)};
        t.SumAll(v);
        sums[i] = v;
      }
      gathers[i] = t.Gather({double(10 * i), double(10 * i + 1)});
      casts[i] = t.Leader() ? std::vector<float>{4.f, 5.f, 6.f} : std::vector<float>{};
      t.Broadcast(casts[i]);
    });
  for (auto& t : threads) t.join();
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(sums[i], (std::vector<double>{3.0, 3.0, 147.0})) << i;
    EXPECT_EQ(gathers[i], (std::vector<double>{0, 1, 10, 11, 20, 21})) << i;
    EXPECT_EQ(casts[i], (std::vector<float>{4.f, 5.f, 6.f})) << i;
  }
}

TEST(ScaleTeam, AMemberThatLeavesDoesNotHoldTheOthersUp) {
  // Member 0 fails before its first collective: before the others reach it (made
  // certain: they start once it has left), or while they wait in it (they announce
  // themselves just before; the order inside the hub is the scheduler's, and every order
  // must give the same result). Many rounds, so each order happens.
  for (int round = 0; round < 200; ++round) {
    const bool leave_first = round % 2 == 0;
    auto hub = MakeTeamHub(3);
    std::vector<std::vector<double>> got(3);
    std::vector<int> leader(3, -1);
    std::atomic<bool> left{false};
    std::atomic<int> entering{0};
    std::vector<std::thread> threads;
    for (int i = 0; i < 3; ++i)
      threads.emplace_back([&, i] {
        Team t(hub, i);
        if (i == 0) {
          while (!leave_first && entering.load() < 2) std::this_thread::yield();
          t.Leave();
          left = true;
          return;
        }
        while (leave_first && !left.load()) std::this_thread::yield();
        ++entering;
        got[i] = t.Gather({double(i)});
        leader[i] = t.LeaderIndex();
        std::vector<double> v = {1.0};
        t.SumAll(v);
        got[i].push_back(v[0]);
      });
    for (auto& t : threads) t.join();
    for (int i = 1; i < 3; ++i) {
      // Member 0's slot reads as zero, the sum counts the two left, the leader is member 1.
      ASSERT_EQ(got[i], (std::vector<double>{0.0, 1.0, 2.0, 2.0})) << i << ", round " << round;
      ASSERT_EQ(leader[i], 1) << i << ", round " << round;
    }
  }
}

// ---- whole renders on two devices -----------------------------------------------------------

namespace {

const char* kTwoDevices = "POCL_DEVICES=\"pthread pthread\"";

std::string Cornell() { return test::SourceDir() + "/scenes/cornell-box/cornell-box.gltf"; }

double Mean(const std::vector<double>& a) {
  double s = 0;
  for (double v : a) s += v;
  return s / double(a.size());
}

// "mmlt: b = X +- Y" of the summary line.
std::pair<double, double> MmltB(const std::string& err) {
  size_t p = err.find("mmlt: b = ");
  if (p == std::string::npos) return {-1, -1};
  double b = 0, e = 0;
  std::sscanf(err.c_str() + p, "mmlt: b = %lf +- %lf", &b, &e);
  return {b, e};
}

struct Rendered {
  test::CliRun run;
  std::string exr;
};

Rendered RenderWith(const std::string& dir, const std::string& name, const std::string& args, const std::string& env,
                    const std::string& launcher = "") {
  Rendered r;
  r.exr = dir + "/" + name + ".exr";
  std::string cmd = "render " + Cornell() + " -o " + r.exr + " --width 64 --height 64 " + args;
  r.run = test::RunSelmlt(cmd, env, launcher);
  return r;
}

// Per-pixel luminance of the combined image.
std::vector<double> Luminance(const std::string& path) {
  Image im = ReadImage(path);
  std::vector<double> l;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x)
      l.push_back(0.2126 * im.at(x, y, 0) + 0.7152 * im.at(x, y, 1) + 0.0722 * im.at(x, y, 2));
  return l;
}

// The median over pixels of |a - b|: the typical difference of two images, which the few
// bright outliers of a render do not move (their mean squared difference over 4x4 blocks,
// the statistic before, ranged 0.25 to 5.5 times its mean over pairs of pt renders).
double MedianAbsDifference(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> d(a.size());
  for (size_t i = 0; i < a.size(); ++i) d[i] = std::abs(a[i] - b[i]);
  std::nth_element(d.begin(), d.begin() + long(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// A method and budget whose two-device (or two-rank) image is compared with one device's,
// and the bounds of the comparison from its statistics measured over seeds 0..11 (24
// triples of distinct seeds: two devices, one, one; and 360 of one device only, seeds 0..9).
struct AgreementCase {
  const char* method;
  const char* budget;
  double lo, hi;     // of the noise ratio: 1 for independent renders of the same noise
  double max_noise;  // of one device's relative noise, median |s1 - s2| / mean
  double mean_sd;    // one render's image mean: its relative standard deviation over seeds
};

// Fixed passes: each member's share and MMLT's normalisation updates, so each seed's
// image, are the same on every run; MMLT's chains as on two cores, on any machine.
// Ratio bounds: 4 (selective 4.7) or more measured standard deviations from 1.
const AgreementCase kAgreement[] = {
    // ratio 0.87..1.15 (sd 0.062); half the samples: 1.28..1.60. Noise 0.061..0.066.
    {"pt", "--spp 32 --pass-size 8", 0.75, 1.25, 0.08, 0.0063},
    // ratio 0.84..1.05 (sd 0.052; one device only 0.88..1.19, sd 0.050). Noise 0.060..0.065.
    {"lt", "--spp 32 --pass-size 8", 0.75, 1.25, 0.08, 0.0015},
    // ratio 0.92..1.13 (sd 0.050; one device only 0.85..1.14, sd 0.059). Noise 0.056..0.060.
    {"ibpt", "--spp 16 --pass-size 8", 0.75, 1.25, 0.075, 0.0013},
    // ratio 0.90..1.15 (sd 0.051; one device only 0.87..1.22, sd 0.059). Noise 0.148..0.160.
    {"mmlt", "--mutations-per-pixel 64 --chains 2048 --pass-size 8", 0.70, 1.30, 0.2, 0.0076},
    // ratio 0.89..1.07 (sd 0.051; one device only 0.83..1.26, sd 0.075). Noise 0.083..0.089.
    {"selective", "--spp 32 --mutations-per-pixel 32 --chains 2048 --pass-size 8", 0.65, 1.35, 0.11, 0.0066},
};

// The two-device image `d` against one-device renders `s1` and `s2` of other seeds (of
// the same budget): d differs from s2 as s1 does (the noise ratio, squared medians of
// the pixels' differences, near 1; half the samples give 1.5), the one-device noise is
// what it was measured (so that noisy renders do not pass anything), and the means agree
// within their errors.
void ExpectWithinNoise(const std::string& d, const std::string& s1, const std::string& s2, const AgreementCase& c,
                       const std::string& what) {
  // Merged films hold only finite, non-negative values (every layer, not just the image).
  for (const char* layer : {"", "direct", "indirect"}) {
    const Image im = ReadImage(d, layer);
    ASSERT_FALSE(im.data.empty()) << what << " " << layer;
    for (float v : im.data) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f) << what << " layer '" << layer << "': " << v;
  }
  const std::vector<double> ld = Luminance(d), l1 = Luminance(s1), l2 = Luminance(s2);
  ASSERT_EQ(ld.size(), l1.size());
  const double noise = MedianAbsDifference(l1, l2), dist = MedianAbsDifference(ld, l2);
  ASSERT_GT(noise, 0) << what;
  const double ratio = (dist / noise) * (dist / noise), rel_noise = noise / Mean(l2);
  std::printf("%s: noise ratio %.3f (bounds %.2f..%.2f); one device's relative noise %.4f (at most %.4f)\n",
              what.c_str(), ratio, c.lo, c.hi, rel_noise, c.max_noise);
  EXPECT_GT(ratio, c.lo) << what << ": two devices against one differ by " << dist << ", two seeds by " << noise;
  EXPECT_LT(ratio, c.hi) << what << ": two devices against one differ by " << dist << ", two seeds by " << noise;
  EXPECT_LT(rel_noise, c.max_noise) << what;
  // The image means: within 5 of their difference's standard deviations (from one
  // render's, measured; the 4x4 blocks' spread, the estimate before, misses the selective
  // method's correlated error: 5.5 of it between one-device renders).
  const double mean_tol = 5 * std::sqrt(2.0) * c.mean_sd * Mean(l2);
  std::printf("%s: means %.5f and %.5f (within %.5f)\n", what.c_str(), Mean(ld), Mean(l2), mean_tol);
  EXPECT_NEAR(Mean(ld), Mean(l2), mean_tol) << what;
}

}  // namespace

TEST(ScaleOut, TwoDevicesAgreeWithOneForEveryMethod) {
  const std::string dir = test::TempDir();
  for (const AgreementCase& c : kAgreement) {
    const std::string m = std::string("--method ") + c.method + " " + c.budget + " --no-progress";
    Rendered d = RenderWith(dir, std::string(c.method) + "-d", m + " --devices all --seed 1", kTwoDevices);
    Rendered s1 = RenderWith(dir, std::string(c.method) + "-s1", m + " --seed 2", kTwoDevices);
    Rendered s2 = RenderWith(dir, std::string(c.method) + "-s2", m + " --seed 3", kTwoDevices);
    ASSERT_EQ(d.run.code, 0) << d.run.err;
    ASSERT_EQ(s1.run.code, 0) << s1.run.err;
    ASSERT_EQ(s2.run.code, 0) << s2.run.err;
    EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:devices"), "2") << c.method;
    EXPECT_NE(d.run.err.find("device: 2 devices:"), std::string::npos) << d.run.err;
    ExpectWithinNoise(d.exr, s1.exr, s2.exr, c, c.method);
    if (std::string(c.method) == "pt") {
      // The job's sample count is the one asked for, over both devices, in equal shares.
      EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:spp"), "32");
      EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:work_shares"), "0.500000 0.500000");
    }
  }
}

TEST(ScaleOut, TheSecondDeviceRendersNewSamples) {
  // Device 0 of two uses the sample indices of a one-device render (0, 1, ...), device 1
  // others: were its streams the same, 32 spp on two devices would be 16 spp on one.
  // Fixed passes: the devices do 16 each, so device 0's are the 16-spp image's.
  const std::string dir = test::TempDir();
  Rendered d = RenderWith(dir, "d", "--method pt --spp 32 --pass-size 8 --no-progress --devices all", kTwoDevices);
  Rendered half = RenderWith(dir, "half", "--method pt --spp 16 --pass-size 8 --no-progress", kTwoDevices);
  Rendered full = RenderWith(dir, "full", "--method pt --spp 32 --pass-size 8 --no-progress", kTwoDevices);
  ASSERT_EQ(d.run.code, 0) << d.run.err;
  ASSERT_EQ(half.run.code, 0) << half.run.err;
  ASSERT_EQ(full.run.code, 0) << full.run.err;
  EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:work_shares"), "0.500000 0.500000");
  const std::vector<double> ld = Luminance(d.exr), lh = Luminance(half.exr), lf = Luminance(full.exr);
  // Disjoint streams: d differs from the 16-spp image by half the difference of 16 new
  // samples from it, as the 32-spp one-device image does (ratio 1), and is not it (0).
  const double to_half = MedianAbsDifference(ld, lh), full_to_half = MedianAbsDifference(lf, lh);
  ASSERT_GT(full_to_half, 0);
  const double ratio = (to_half / full_to_half) * (to_half / full_to_half);
  std::printf("two devices to 16 spp / 32 spp to 16 spp: %.3f\n", ratio);
  // Measured 0.93..1.09 (sd 0.049) over seeds 0..11 (5 sd); the same streams on both devices give 0.
  EXPECT_GT(ratio, 0.75);
  EXPECT_LT(ratio, 1.25);
}

TEST(ScaleOut, MergedNormalisationEqualsOneDevicesWithinItsError) {
  const std::string dir = test::TempDir();
  const std::string m = "--method mmlt --mutations-per-pixel 16 --chains 2048 --pass-size 8 --no-progress --seed 5";
  Rendered d = RenderWith(dir, "d", m + " --devices all", kTwoDevices);
  Rendered s = RenderWith(dir, "s", m, kTwoDevices);
  ASSERT_EQ(d.run.code, 0) << d.run.err;
  ASSERT_EQ(s.run.code, 0) << s.run.err;
  auto [bd, ed] = MmltB(d.run.err);
  auto [bs, es] = MmltB(s.run.err);
  ASSERT_GT(bd, 0) << d.run.err;
  ASSERT_GT(bs, 0) << s.run.err;
  const double z = (bd - bs) / std::sqrt(ed * ed + es * es);
  std::printf("b: two devices %.6g +- %.2g, one %.6g +- %.2g: %.2f of their errors apart; errors' ratio %.3f\n", bd,
              ed, bs, es, z, ed / es);
  // Measured over seeds 0..11: -0.58..1.38 (sd 0.61: device 0 shares the one device's
  // bootstrap paths), so 3 is 4.9 sd.
  EXPECT_LT(std::abs(z), 3.0);
  // Pooled over both devices' bootstraps, the merged estimate is the tighter one: measured
  // 0.857..0.926 (sd 0.021).
  EXPECT_LT(ed, es);
}

TEST(ScaleOut, AFasterDeviceTakesTheLargerShare) {
  // The job's pass loop with two members whose passes sleep 4 and 1 ms per count: stand-ins
  // for devices of two rates. Each sizes its passes to pass_seconds by its own measured
  // rate and the rest near the target goes by rate, so each member's share of the job is
  // its share of the two rates. The rates are the ones the passes really had, measured
  // here around each pass (a loaded machine oversleeps, more so for the shorter sleeps),
  // so the check holds at any speed and load.
  LoadOptions lo;
  lo.width = lo.height = 8;
  Scene scene = LoadScene(Cornell(), lo);
  const Bvh bvh = BuildBvh(scene.triangles);
  ApplyBvhOrder(scene, bvh);
  RenderSettings st;
  st.spp = 1200;
  st.pass_seconds = 0.2;
  st.progress = false;
  const DeviceInfo device = ChooseDevice("");
  auto hub = MakeTeamHub(2);
  std::vector<long> done(2, 0), passes(2, 0);
  std::vector<double> seconds(2, 0.0);
  std::vector<std::thread> threads;
  for (int i = 0; i < 2; ++i)
    threads.emplace_back([&, i] {
      RenderSession s(scene, st, FilmLayers{}, device, bvh, Team(hub, i));
      PassLoop loop(s, "test");
      const auto per_count = std::chrono::microseconds(i == 0 ? 4000 : 1000);
      loop.Run([&](long, long count) {
        const auto t0 = std::chrono::steady_clock::now();
        std::this_thread::sleep_for(per_count * count);
        seconds[size_t(i)] += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        ++passes[size_t(i)];
      });
      done[size_t(i)] = s.spp_done;
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(done[0] + done[1], 1200);
  ASSERT_GT(done[0], 0);
  ASSERT_GT(done[1], 0);
  const double rate0 = double(done[0]) / seconds[0], rate1 = double(done[1]) / seconds[1];
  const double fast = double(done[1]) / 1200.0, expected = rate1 / (rate0 + rate1);
  std::printf("the faster member's share: %.3f, its share of the rates %.3f (%ld and %ld passes)\n", fast, expected,
              passes[0], passes[1]);
  // Measured 0.797..0.802 against 0.80 on a quiet machine; equal shares (no balancing by
  // rate, planted) give 0.500; the tolerance is the one the fixed 0.8 had.
  EXPECT_GT(expected, 0.6);  // the stand-ins did differ in rate
  EXPECT_NEAR(fast, expected, 0.05) << done[0] << " and " << done[1];
}

TEST(ScaleOut, DevicesOfTwoKindsShareAJob) {
  // PoCL's "basic" device (one thread) and "pthread" (one per core): each takes part, the
  // shares cover the job and the sample count is the one asked for, whatever their rates.
  const std::string dir = test::TempDir();
  Rendered d = RenderWith(dir, "d", "--method pt --spp 32 --no-progress --devices all", "POCL_DEVICES='basic pthread'");
  ASSERT_EQ(d.run.code, 0) << d.run.err;
  EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:devices"), "2") << d.run.err;
  std::istringstream shares(test::HeaderAttribute(d.exr, "selmlt:work_shares"));
  double basic = -1, pthread = -1;
  shares >> basic >> pthread;
  EXPECT_NEAR(basic + pthread, 1.0, 1e-5) << d.run.err;  // six decimals in the header
  EXPECT_GT(basic, 0) << d.run.err;
  EXPECT_GT(pthread, 0) << d.run.err;
  EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:spp"), "32");
}

TEST(ScaleOut, CheckpointsAndInterruptionsAreTheJobs) {
  const std::string dir = test::TempDir();
  // A time budget ends the job: both devices' samples, written once.
  Rendered t = RenderWith(dir, "t", "--method pt --time 0.5 --no-progress --devices all", kTwoDevices);
  ASSERT_EQ(t.run.code, 0) << t.run.err;
  EXPECT_EQ(test::HeaderAttribute(t.exr, "selmlt:devices"), "2");
  EXPECT_GT(std::atol(test::HeaderAttribute(t.exr, "selmlt:spp").c_str()), 0);
  EXPECT_GE(std::atof(test::HeaderAttribute(t.exr, "selmlt:seconds").c_str()), 0.5);
  // Checkpoints while rendering: the merged film of both devices, written by one. The
  // first one's file is the event to signal on: SIGINT, and both stop after their pass
  // with the merged film so far written.
  const std::string exr = dir + "/i.exr", snap = dir + "/snapshot.exr";
  test::BackgroundSelmlt bg("render " + Cornell() + " -o " + exr +
                            " --width 64 --height 64 --time 600 --checkpoint 0.2 --no-progress --devices all",
                            kTwoDevices);
  ASSERT_TRUE(bg.WaitForFile(exr)) << bg.Stderr();
  std::filesystem::copy_file(exr, snap);
  bg.Signal(SIGINT);
  const test::CliRun r = bg.Wait();
  EXPECT_EQ(r.code, 130) << r.err;
  EXPECT_EQ(test::HeaderAttribute(snap, "selmlt:interrupted"), "no");
  EXPECT_EQ(test::HeaderAttribute(snap, "selmlt:devices"), "2");
  const long snap_spp = std::atol(test::HeaderAttribute(snap, "selmlt:spp").c_str());
  EXPECT_GT(snap_spp, 0);
  std::istringstream shares(test::HeaderAttribute(snap, "selmlt:work_shares"));
  double a = -1, b = -1;
  shares >> a >> b;
  EXPECT_GT(a, 0) << "both devices' samples in the checkpoint";
  EXPECT_GT(b, 0) << "both devices' samples in the checkpoint";
  EXPECT_EQ(test::HeaderAttribute(exr, "selmlt:interrupted"), "yes");
  EXPECT_EQ(test::HeaderAttribute(exr, "selmlt:devices"), "2");
  EXPECT_GE(std::atol(test::HeaderAttribute(exr, "selmlt:spp").c_str()), snap_spp);
  for (const auto& e : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
}

TEST(ScaleOut, ADeviceWhoseBootstrapFoundNoLightTakesPartWithNoWork) {
  // A bootstrap of two paths per length on the glass torus: with these seeds one device
  // finds light and the other none (seed 1), or neither does (seed 2). Hash-numbered
  // paths: the same outcome on every run.
  const std::string dir = test::TempDir();
  const std::string torus = test::SourceDir() + "/scenes/glass-torus/glass-torus.gltf";
  const std::string args = "render " + torus + " --width 32 --height 32 --method mmlt --mmlt-light indirect "
                           "--bootstrap 130 --chains 4 --mutations-per-pixel 4 --devices all --no-progress";
  test::CliRun one = test::RunSelmlt(args + " --seed 1 -o " + dir + "/one.exr", kTwoDevices);
  ASSERT_EQ(one.code, 0) << one.err;
  std::istringstream shares(test::HeaderAttribute(dir + "/one.exr", "selmlt:work_shares"));
  double a = -1, b = -1;
  shares >> a >> b;
  EXPECT_EQ(std::min(a, b), 0.0) << one.err;
  EXPECT_EQ(std::max(a, b), 1.0) << one.err;
  double sum = 0;
  for (float v : ReadImage(dir + "/one.exr").data) sum += v;
  EXPECT_GT(sum, 0) << one.err;
  test::CliRun none = test::RunSelmlt(args + " --seed 2 -o " + dir + "/none.exr", kTwoDevices);
  ASSERT_EQ(none.code, 0) << none.err;
  const std::string black = "carries light: the image is black";
  const size_t first = none.err.find(black);
  EXPECT_NE(first, std::string::npos) << none.err;
  EXPECT_EQ(none.err.find(black, first + 1), std::string::npos) << "said once, by the leader: " << none.err;
}

TEST(ScaleOut, TheProgressLineCountsTheWholeJob) {
  const std::string dir = test::TempDir();
  Rendered d = RenderWith(dir, "d", "--method pt --spp 24 --devices all", kTwoDevices);
  ASSERT_EQ(d.run.code, 0) << d.run.err;
  EXPECT_NE(d.run.err.find("pt [2 devices]  24/24 spp"), std::string::npos) << d.run.err;
}

TEST(ScaleOut, AFailedDeviceIsNamedAndTheOthersFinishTheJob) {
  const std::string dir = test::TempDir();
  // The 6th launch of the process fails: one device's, after both have started.
  Rendered d = RenderWith(dir, "d", "--method pt --spp 32 --no-progress --devices all", std::string(kTwoDevices) +
                        " SELMLT_FAULT=launch:6");
  ASSERT_EQ(d.run.code, 0) << d.run.err;
  EXPECT_NE(d.run.err.find("warning: device "), std::string::npos) << d.run.err;
  EXPECT_NE(d.run.err.find("the image holds the other devices' work"), std::string::npos) << d.run.err;
  EXPECT_NE(test::HeaderAttribute(d.exr, "selmlt:failed"), "") << d.run.err;
  // The survivor renders what the failed one did not: the image holds the samples asked
  // for, all of the surviving device (the failed one's are not in it).
  EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:spp"), "32");
  EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:devices"), "1");
}

TEST(ScaleOut, DeviceListsAreChecked) {
  const std::string dir = test::TempDir();
  // Bad options exit 2, a device that is not there 1 (README): the exact code and message, no image.
  struct Case {
    const char* name;
    const char* devices;
    int code;
    const char* message;
  };
  for (const Case& c : {Case{"t", "--devices 0,0", 2, "error: --devices 0,0: device 0 is named twice"},
                        Case{"e", "--devices 0,", 2, "error: --devices 0,: an empty device in the list"},
                        Case{"n", "--devices 0,7", 1, "error: no OpenCL device with index 7 (there are 2"},
                        Case{"b", "--devices all --device 0", 2, "error: --device and --devices cannot both be given"}}) {
    Rendered r = RenderWith(dir, c.name, std::string("--method pt --spp 1 ") + c.devices, kTwoDevices);
    EXPECT_EQ(r.run.code, c.code) << c.devices << "\n" << r.run.err;
    EXPECT_NE(r.run.err.find(c.message), std::string::npos) << c.devices << "\n" << r.run.err;
    EXPECT_FALSE(std::filesystem::exists(r.exr)) << c.devices;
  }
}

// ---- MPI ranks ------------------------------------------------------------------------------

namespace {
std::string Mpirun() {
  std::string m = SELMLT_MPIEXEC;
  if (m.empty() || m.find("NOTFOUND") != std::string::npos) return "";
  return m + " --oversubscribe";
}
}  // namespace

TEST(ScaleOutMpi, TwoRanksAgreeWithOneProcess) {
  if (Mpirun().empty()) GTEST_SKIP() << "selmlt was built without MPI";
  const std::string dir = test::TempDir();
  const std::string env = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1";
  for (const char* method : {"pt", "mmlt", "selective"}) {
    // Two ranks are a job of two members as two devices of one process are: with fixed
    // passes, the same streams and chains, the same image (TwoDevicesAgreeWithOneForEvery-
    // Method holds that one to one device's), up to float sums in another order.
    const std::string budget = std::string(method) == "pt"     ? "--spp 16"
                               : std::string(method) == "mmlt" ? "--mutations-per-pixel 16 --chains 2048"
                                                               : "--spp 16 --mutations-per-pixel 16 --chains 2048";
    const std::string m = std::string("--method ") + method + " " + budget + " --pass-size 4 --no-progress --seed 1";
    Rendered d = RenderWith(dir, std::string(method) + "-mpi", m, env, Mpirun() + " -np 2");
    Rendered j = RenderWith(dir, std::string(method) + "-job", m + " --devices all", kTwoDevices);
    ASSERT_EQ(d.run.code, 0) << d.run.err;
    ASSERT_EQ(j.run.code, 0) << j.run.err;
    EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:ranks"), "2") << d.run.err;
    EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:devices"), "2") << d.run.err;
    EXPECT_NE(d.run.err.find("rank 1 ("), std::string::npos) << d.run.err;
    // One rank wrote, once.
    size_t wrote = 0;
    for (size_t p = d.run.err.find("wrote "); p != std::string::npos; p = d.run.err.find("wrote ", p + 1)) ++wrote;
    EXPECT_EQ(wrote, 1u) << d.run.err;
    double worst = 0;
    for (const char* layer : {"direct", "indirect"}) {
      const Image a = ReadImage(d.exr, layer), b = ReadImage(j.exr, layer);
      ASSERT_EQ(a.data.size(), b.data.size()) << method << " " << layer;
      for (size_t i = 0; i < a.data.size(); ++i) {
        ASSERT_TRUE(std::isfinite(a.data[i]) && a.data[i] >= 0.0f) << method << " " << layer << ": " << a.data[i];
        worst = std::max(worst, std::abs(double(a.data[i]) - b.data[i]) / (std::abs(double(b.data[i])) + 1e-3));
      }
    }
    std::printf("%s: two ranks against two devices, largest relative pixel difference %.2e\n", method, worst);
    // Measured 0 (pt), 2.3e-7 (mmlt), 3.3e-7 (selective): float rounding; ranks not summing (planted): 1 or more.
    EXPECT_LT(worst, 1e-5) << method;
  }
}

TEST(ScaleOutMpi, ARankThatFailsIsNamedAndTheOtherWritesTheImage) {
  if (Mpirun().empty()) GTEST_SKIP() << "selmlt was built without MPI";
  const std::string dir = test::TempDir();
  const std::string exr = dir + "/f.exr";
  const std::string args = "render " + Cornell() + " -o " + exr + " --width 64 --height 64 --spp 16 --no-progress";
  // Rank 0's device fails at its third launch; rank 1 renders on and writes the image.
  const std::string cmd = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 " + Mpirun() +
                          " -np 1 env SELMLT_FAULT=launch:3 " + test::SelmltBinary() + " " + args + " : -np 1 " +
                          test::SelmltBinary() + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[4096];
  size_t k;
  while ((k = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, k);
  const int status = ::pclose(p);
  EXPECT_EQ(status, 0) << out;
  EXPECT_NE(out.find("rank 0 ("), std::string::npos) << out;
  EXPECT_NE(out.find("the image holds the other devices' work"), std::string::npos) << out;
  ASSERT_TRUE(std::filesystem::exists(exr)) << out;
  EXPECT_EQ(test::HeaderAttribute(exr, "selmlt:spp"), "16") << out;
  EXPECT_EQ(test::HeaderAttribute(exr, "selmlt:devices"), "1") << out;
}
