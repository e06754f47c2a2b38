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

// 4x4 block means of the combined image's luminance.
std::vector<double> Blocks(const std::string& path) {
  Image im = ReadImage(path);
  std::vector<double> b;
  for (int by = 0; by + 4 <= im.height; by += 4)
    for (int bx = 0; bx + 4 <= im.width; bx += 4) {
      double s = 0;
      for (int y = by; y < by + 4; ++y)
        for (int x = bx; x < bx + 4; ++x)
          s += 0.2126 * im.at(x, y, 0) + 0.7152 * im.at(x, y, 1) + 0.0722 * im.at(x, y, 2);
      b.push_back(s / 16);
    }
  return b;
}

double MeanSquaredDifference(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return s / double(a.size());
}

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

// The two-device image `d` against one-device renders `s1` and `s2` of other seeds (of
// the same budget): d's distance to s2 is the noise of two independent renders (the
// distance between s1 and s2), not more; the means agree within a few of their errors.
void ExpectWithinNoise(const std::string& d, const std::string& s1, const std::string& s2, double slack,
                       const std::string& what) {
  // Merged films hold only finite, non-negative values (every layer, not just the image).
  for (const char* layer : {"", "direct", "indirect"}) {
    const Image im = ReadImage(d, layer);
    ASSERT_FALSE(im.data.empty()) << what << " " << layer;
    for (float v : im.data) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f) << what << " layer '" << layer << "': " << v;
  }
  const std::vector<double> bd = Blocks(d), b1 = Blocks(s1), b2 = Blocks(s2);
  ASSERT_EQ(bd.size(), b1.size());
  const double noise = MeanSquaredDifference(b1, b2);  // 2 x one render's block variance
  const double dist = MeanSquaredDifference(bd, b2);
  ASSERT_GT(noise, 0) << what;
  std::printf("%s: two devices against one seed / two seeds of one device: %.3f (below %.1f)\n", what.c_str(),
              dist / noise, slack);
  EXPECT_LT(dist / noise, slack) << what << ": two devices against one differ by " << dist << ", two seeds by " << noise;
  // The image mean: its error from the block spread (blocks are nearly independent).
  const double mean_err = std::sqrt(noise / 2 / double(b1.size()));
  EXPECT_NEAR(Mean(bd), Mean(b2), 5 * std::sqrt(2.0) * mean_err + 1e-3 * Mean(b2)) << what;
}

}  // namespace

TEST(ScaleOut, TwoDevicesAgreeWithOneForEveryMethod) {
  const std::string dir = test::TempDir();
  struct Case {
    const char* method;
    const char* budget;
    double slack;  // MMLT's block errors are correlated and heavy-tailed: more room
  };
  for (const Case& c : {Case{"pt", "--spp 32", 1.6}, Case{"lt", "--spp 32", 1.6}, Case{"ibpt", "--spp 16", 1.6},
                        Case{"mmlt", "--mutations-per-pixel 64", 2.5},
                        Case{"selective", "--spp 32 --mutations-per-pixel 32", 2.5}}) {
    const std::string m = std::string("--method ") + c.method + " " + c.budget + " --no-progress";
    Rendered d = RenderWith(dir, std::string(c.method) + "-d", m + " --devices all --seed 1", kTwoDevices);
    Rendered s1 = RenderWith(dir, std::string(c.method) + "-s1", m + " --seed 2", kTwoDevices);
    Rendered s2 = RenderWith(dir, std::string(c.method) + "-s2", m + " --seed 3", kTwoDevices);
    ASSERT_EQ(d.run.code, 0) << d.run.err;
    ASSERT_EQ(s1.run.code, 0) << s1.run.err;
    ASSERT_EQ(s2.run.code, 0) << s2.run.err;
    EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:devices"), "2") << c.method;
    EXPECT_NE(d.run.err.find("device: 2 devices:"), std::string::npos) << d.run.err;
    ExpectWithinNoise(d.exr, s1.exr, s2.exr, c.slack, c.method);
    if (std::string(c.method) == "pt") {
      // The job's sample count is the one asked for, over both devices.
      EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:spp"), "32");
    }
  }
}

TEST(ScaleOut, TheSecondDeviceRendersNewSamples) {
  // Device 0 of two uses the sample indices of a one-device render (0, 1, ...), device 1
  // others: were its streams the same, 32 spp on two devices would be 16 spp on one.
  const std::string dir = test::TempDir();
  Rendered d = RenderWith(dir, "d", "--spp 32 --no-progress --devices all", kTwoDevices);
  Rendered half = RenderWith(dir, "half", "--spp 16 --no-progress", kTwoDevices);
  Rendered full = RenderWith(dir, "full", "--spp 32 --no-progress", kTwoDevices);
  ASSERT_EQ(d.run.code, 0) << d.run.err;
  ASSERT_EQ(half.run.code, 0) << half.run.err;
  ASSERT_EQ(full.run.code, 0) << full.run.err;
  const std::vector<double> bd = Blocks(d.exr), bh = Blocks(half.exr), bf = Blocks(full.exr);
  // Disjoint streams: d differs from the 16-spp image by about the noise of 16 spp more
  // (as the 32-spp one-device image does), and is not it.
  const double to_half = MeanSquaredDifference(bd, bh), full_to_half = MeanSquaredDifference(bf, bh);
  EXPECT_GT(to_half, 0.3 * full_to_half);
  EXPECT_LT(to_half, 3.0 * full_to_half);
}

TEST(ScaleOut, MergedNormalisationEqualsOneDevicesWithinItsError) {
  const std::string dir = test::TempDir();
  const std::string m = "--method mmlt --mutations-per-pixel 16 --no-progress --seed 5";
  Rendered d = RenderWith(dir, "d", m + " --devices all", kTwoDevices);
  Rendered s = RenderWith(dir, "s", m, kTwoDevices);
  ASSERT_EQ(d.run.code, 0) << d.run.err;
  ASSERT_EQ(s.run.code, 0) << s.run.err;
  auto [bd, ed] = MmltB(d.run.err);
  auto [bs, es] = MmltB(s.run.err);
  ASSERT_GT(bd, 0) << d.run.err;
  ASSERT_GT(bs, 0) << s.run.err;
  EXPECT_NEAR(bd, bs, 3 * std::sqrt(ed * ed + es * es));
  // Pooled over twice the samples, the merged estimate is the tighter one.
  EXPECT_LT(ed, es);
}

TEST(ScaleOut, AFasterDeviceTakesTheLargerShare) {
  // The job's pass loop with two members whose passes take 4 and 1 ms per count: sleeps
  // stand in for devices of those rates, the same on any machine and under any load (an
  // oversleep lengthens both members' passes alike). Each sizes its passes to
  // pass_seconds by its own measured rate and the rest near the target goes by rate, so
  // the faster does four times the counts of the slower.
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
  std::vector<std::thread> threads;
  for (int i = 0; i < 2; ++i)
    threads.emplace_back([&, i] {
      RenderSession s(scene, st, FilmLayers{}, device, bvh, Team(hub, i));
      PassLoop loop(s, "test");
      const auto per_count = std::chrono::microseconds(i == 0 ? 4000 : 1000);
      loop.Run([&](long, long count) {
        std::this_thread::sleep_for(per_count * count);
        ++passes[size_t(i)];
      });
      done[size_t(i)] = s.spp_done;
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(done[0] + done[1], 1200);
  const double fast = double(done[1]) / 1200.0;
  std::printf("the faster member's share: %.3f (%ld and %ld passes)\n", fast, passes[0], passes[1]);
  // Measured 0.797..0.802 in 6 runs at load 10 on 2 cores; +-0.05 holds a 50 ms oversleep of
  // one member's 0.2 s pass; equal shares (no balancing by rate, planted) give 0.500.
  EXPECT_NEAR(fast, 0.8, 0.05) << done[0] << " and " << done[1];
}

TEST(ScaleOut, DevicesOfTwoKindsShareAJob) {
  // PoCL's "basic" device (one thread) and "pthread" (one per core): each takes part, the
  // shares cover the job and the sample count is the one asked for, whatever their rates.
  const std::string dir = test::TempDir();
  Rendered d = RenderWith(dir, "d", "--spp 32 --no-progress --devices all", "POCL_DEVICES='basic pthread'");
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
  Rendered t = RenderWith(dir, "t", "--time 0.5 --no-progress --devices all", kTwoDevices);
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
  Rendered d = RenderWith(dir, "d", "--spp 24 --devices all", kTwoDevices);
  ASSERT_EQ(d.run.code, 0) << d.run.err;
  EXPECT_NE(d.run.err.find("pt [2 devices]  24/24 spp"), std::string::npos) << d.run.err;
}

TEST(ScaleOut, AFailedDeviceIsNamedAndTheOthersFinishTheJob) {
  const std::string dir = test::TempDir();
  // The 6th launch of the process fails: one device's, after both have started.
  Rendered d = RenderWith(dir, "d", "--spp 32 --no-progress --devices all", std::string(kTwoDevices) +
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
    Rendered r = RenderWith(dir, c.name, std::string("--spp 1 ") + c.devices, kTwoDevices);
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
    const std::string budget = std::string(method) == "pt"     ? " --spp 32"
                               : std::string(method) == "mmlt" ? " --mutations-per-pixel 32"
                                                               : " --spp 32 --mutations-per-pixel 32";
    const std::string m = std::string("--method ") + method + budget + " --no-progress";
    Rendered d = RenderWith(dir, std::string(method) + "-mpi", m + " --seed 1", env, Mpirun() + " -np 2");
    Rendered s1 = RenderWith(dir, std::string(method) + "-s1", m + " --seed 2", "");
    Rendered s2 = RenderWith(dir, std::string(method) + "-s2", m + " --seed 3", "");
    ASSERT_EQ(d.run.code, 0) << d.run.err;
    ASSERT_EQ(s1.run.code, 0) << s1.run.err;
    ASSERT_EQ(s2.run.code, 0) << s2.run.err;
    EXPECT_EQ(test::HeaderAttribute(d.exr, "selmlt:ranks"), "2") << d.run.err;
    EXPECT_NE(d.run.err.find("rank 1 ("), std::string::npos) << d.run.err;
    // One rank wrote, once.
    size_t wrote = 0;
    for (size_t p = d.run.err.find("wrote "); p != std::string::npos; p = d.run.err.find("wrote ", p + 1)) ++wrote;
    EXPECT_EQ(wrote, 1u) << d.run.err;
    ExpectWithinNoise(d.exr, s1.exr, s2.exr, std::string(method) == "pt" ? 1.6 : 2.5, method);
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
