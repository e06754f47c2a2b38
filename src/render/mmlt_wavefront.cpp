// Wavefront MMLT: the host's side of kernels/wavefront/mmlt.cl (its opening comment has
// the stages). A launch's mutations are one loop of passes over the queues, each pass
//   step (shadow rays, steps, next proposals) -> extend -> shade camera, shade light,
// until no chain has a path in flight and none has a mutation left.
#include "render/mmlt_wavefront.h"

// The record sizes the kernels use (plain #defines, shared with kernels/wavefront/).
#include "../../kernels/wavefront/layout.h"

#include <initializer_list>
#include <stdexcept>
#include <tuple>

namespace selmlt {

namespace {

// The counters kernels/wavefront/mmlt.cl pushes by (SL_WF_TO_*).
enum Queue { kCamera, kLight, kShadow, kDone, kQueues };

}  // namespace

MmltWavefront::MmltWavefront(RenderSession& s, KernelDesign design, const MmltChainBuffers& b, size_t num_chains,
                             int max_length)
    : s_(s), chains_(num_chains), max_length_(max_length), launches_(s, s.settings.method) {
  const size_t f4 = 4 * sizeof(float);
  // One path in flight per chain: the queues hold at most every chain once (the next-path
  // queues twice over: camera paths in the first half, light paths in the second).
  state_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, chains_ * SL_WF_MMLT_SLOTS * f4, "wavefront MMLT path states");
  shadows_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, chains_ * SL_WF_SHADOW_SLOTS * f4, "wavefront MMLT shadow rays");
  for (cl::Buffer& q : next_)
    q = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, 2 * chains_ * sizeof(cl_uint), "wavefront MMLT path queue");
  for (cl::Buffer& q : shadow_queue_)
    q = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, chains_ * sizeof(cl_uint), "wavefront MMLT shadow queue");
  done_queue_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, chains_ * sizeof(cl_uint), "wavefront MMLT step queue");
  counts_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, kQueues * sizeof(cl_uint), "wavefront MMLT queue counters");

  std::string opts = "-DSL_SOURCE_PSS -DSL_WF_IBPT -DSL_WF_MMLT";
  if (design == KernelDesign::kWavefrontSoa) opts += " -DSL_WF_SOA";
  program_ = s.Program("wavefront/mmlt.cl", opts);
  const cl_float large_step = cl_float(s.settings.large_step), sigma = cl_float(s.settings.small_step);
  const cl_uint cap = cl_uint(chains_);
  // The arguments every pushing kernel ends with (next, shadow_queue, done_queue, counts,
  // capacity); the first two are set per launch.
  auto queues = [&](cl::Kernel& k, int a) {
    k.setArg(a + 2, done_queue_);
    k.setArg(a + 3, counts_);
    k.setArg(a + 4, cap);
  };
  auto buffers = [](cl::Kernel& k, int a, std::initializer_list<const cl::Buffer*> list) {
    for (const cl::Buffer* buf : list) k.setArg(a++, *buf);
    return a;
  };

  begin_ = cl::Kernel(program_, "wf_mmlt_begin");
  int a = buffers(begin_, s.dscene.SetArgs(begin_), {&b.chains, &b.coords, &state_, &shadows_, &b.length_duty});
  begin_.setArg(a++, cap);
  begin_arg_ = a;  // mutations
  begin_.setArg(a + 1, large_step);
  begin_.setArg(a + 2, sigma);
  begin_.setArg(a + 3, next_[0]);
  begin_.setArg(a + 4, shadow_queue_[0]);
  queues(begin_, a + 3);

  step_ = cl::Kernel(program_, "wf_mmlt_step");
  a = buffers(step_, s.dscene.SetArgs(step_),
              {&b.chains, &b.coords, &state_, &shadows_, &b.importance, &b.length_scale, &b.length_mis,
               &b.splat_direct, &b.splat_indirect, &b.odd_splat_direct, &b.odd_splat_indirect});
  step_arg_ = a;  // shadow_in, n_shadow, n_done; next and shadow_queue at + 5
  step_.setArg(a + 3, large_step);
  step_.setArg(a + 4, sigma);
  queues(step_, a + 5);

  extend_ = cl::Kernel(program_, "wf_mmlt_extend");
  a = s.dscene.SetArgs(extend_);
  extend_.setArg(a++, state_);
  extend_arg_ = a;  // queue, n_camera, n_light
  extend_.setArg(a + 3, cap);

  for (auto [k, name, arg] : {std::tuple{&shade_camera_, "wf_mmlt_shade_camera", &camera_arg_},
                              std::tuple{&shade_light_, "wf_mmlt_shade_light", &light_arg_}}) {
    *k = cl::Kernel(program_, name);
    a = buffers(*k, s.dscene.SetArgs(*k), {&b.chains, &b.coords, &state_, &shadows_});
    *arg = a;  // queue, first, n; next and shadow_queue at + 5
    k->setArg(a + 3, large_step);
    k->setArg(a + 4, sigma);
    queues(*k, a + 5);
  }
}

void MmltWavefront::Mutate(long count) {
  if (count <= 0 || chains_ == 0) return;
  cl_uint n[kQueues] = {0, 0, 0, 0};
  begin_.setArg(begin_arg_, cl_uint(count));
  launches_.LaunchCounting(begin_, chains_, "mmlt begin", counts_, n, kQueues);
  // A proposal's path takes at most max_length extends, and a chain makes `count`
  // proposals one after another: more passes than that is a bug, not a slow scene.
  const long max_passes = count * long(max_length_ + 3) + 8;
  long passes = 0;
  // next_[cur] and shadow_queue_[cur] hold what the last pass (or begin) queued; this
  // pass's step and shade kernels queue into the others.
  for (int cur = 0; n[kCamera] + n[kLight] + n[kShadow] + n[kDone] > 0; cur ^= 1) {
    if (++passes > max_passes)
      throw std::logic_error("wavefront MMLT: the queues did not drain in " + std::to_string(max_passes) + " passes");
    const cl_uint shadowed = n[kShadow], done = n[kDone];
    n[kShadow] = n[kDone] = 0;
    if (shadowed + done > 0) {
      // The steps' next proposals join the paths the last shade left in next_[cur].
      step_.setArg(step_arg_, shadow_queue_[cur]);
      step_.setArg(step_arg_ + 1, shadowed);
      step_.setArg(step_arg_ + 2, done);
      step_.setArg(step_arg_ + 5, next_[cur]);
      step_.setArg(step_arg_ + 6, shadow_queue_[cur ^ 1]);
      launches_.LaunchCounting(step_, shadowed + done, "mmlt step", counts_, n, kQueues);
    }
    const cl_uint camera = n[kCamera], light = n[kLight];
    if (camera + light == 0) continue;  // what is left are the shadow rays of new proposals
    extend_.setArg(extend_arg_, next_[cur]);
    extend_.setArg(extend_arg_ + 1, camera);
    extend_.setArg(extend_arg_ + 2, light);
    launches_.Launch(extend_, camera + light, "mmlt extend");
    n[kCamera] = n[kLight] = 0;
    // Both shade kernels count on from the counters: one write before, one read after.
    launches_.WriteCounters(counts_, n, kQueues, "mmlt shade");
    for (auto [k, arg, m, offset, what] : {std::tuple{&shade_camera_, camera_arg_, camera, cl_uint(0), "mmlt shade camera"},
                                           std::tuple{&shade_light_, light_arg_, light, cl_uint(chains_), "mmlt shade light"}}) {
      if (m == 0) continue;
      k->setArg(arg, next_[cur]);
      k->setArg(arg + 1, offset);
      k->setArg(arg + 2, m);
      k->setArg(arg + 5, next_[cur ^ 1]);
      k->setArg(arg + 6, shadow_queue_[cur ^ 1]);
      launches_.Launch(*k, m, what);
    }
    launches_.ReadCounters(counts_, n, kQueues, "mmlt shade");
  }
}

}  // namespace selmlt
