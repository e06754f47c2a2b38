// Wavefront MMLT: the host's side of kernels/wavefront/mmlt.cl (its opening comment has
// the stages). A launch's mutations are one loop of passes over the queues, each pass
//   shadow rays -> steps (and next proposals) -> extend -> shade camera, shade light,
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
  shadow_queue_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, chains_ * sizeof(cl_uint), "wavefront MMLT shadow queue");
  done_queue_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, chains_ * sizeof(cl_uint), "wavefront MMLT step queue");
  counts_ = AllocateBuffer(s.dc, CL_MEM_READ_WRITE, kQueues * sizeof(cl_uint), "wavefront MMLT queue counters");

  std::string opts = "-DSL_SOURCE_PSS -DSL_WF_IBPT -DSL_WF_MMLT";
  if (design == KernelDesign::kWavefrontSoa) opts += " -DSL_WF_SOA";
  program_ = s.Program("wavefront/mmlt.cl", opts);
  const cl_float large_step = cl_float(s.settings.large_step), sigma = cl_float(s.settings.small_step);
  const cl_uint cap = cl_uint(chains_);
  // The queue arguments every pushing kernel ends with; `next` is set per launch.
  auto queues = [&](cl::Kernel& k, int a) {
    k.setArg(a + 1, shadow_queue_);
    k.setArg(a + 2, done_queue_);
    k.setArg(a + 3, counts_);
    k.setArg(a + 4, cap);
  };

  begin_ = cl::Kernel(program_, "wf_mmlt_begin");
  int a = s.dscene.SetArgs(begin_);
  for (const cl::Buffer* buf : std::initializer_list<const cl::Buffer*>{&b.chains, &b.coords, &state_, &shadows_, &b.length_duty}) begin_.setArg(a++, *buf);
  begin_.setArg(a++, cap);
  begin_arg_ = a;  // mutations
  begin_.setArg(a + 1, large_step);
  begin_.setArg(a + 2, sigma);
  begin_.setArg(a + 3, next_[0]);
  queues(begin_, a + 3);

  shadow_ = cl::Kernel(program_, "wf_mmlt_shadow");
  a = s.dscene.SetArgs(shadow_);
  shadow_.setArg(a++, state_);
  shadow_.setArg(a++, shadows_);
  shadow_arg_ = a;  // n, next
  queues(shadow_, a + 1);

  step_ = cl::Kernel(program_, "wf_mmlt_step");
  a = s.dscene.SetArgs(step_);
  for (const cl::Buffer* buf : std::initializer_list<const cl::Buffer*>{&b.chains, &b.coords, &state_, &shadows_, &b.importance, &b.length_scale,
                                &b.length_mis, &b.splat_direct, &b.splat_indirect, &b.odd_splat_direct,
                                &b.odd_splat_indirect})
    step_.setArg(a++, *buf);
  step_arg_ = a;  // n, then next at + 3
  step_.setArg(a + 1, large_step);
  step_.setArg(a + 2, sigma);
  queues(step_, a + 3);

  extend_ = cl::Kernel(program_, "wf_mmlt_extend");
  a = s.dscene.SetArgs(extend_);
  extend_.setArg(a++, state_);
  extend_arg_ = a;  // queue, n_camera, n_light
  extend_.setArg(a + 3, cap);

  for (auto [k, name, arg] : {std::tuple{&shade_camera_, "wf_mmlt_shade_camera", &camera_arg_},
                              std::tuple{&shade_light_, "wf_mmlt_shade_light", &light_arg_}}) {
    *k = cl::Kernel(program_, name);
    a = s.dscene.SetArgs(*k);
    for (const cl::Buffer* buf : std::initializer_list<const cl::Buffer*>{&b.chains, &b.coords, &state_, &shadows_}) k->setArg(a++, *buf);
    *arg = a;  // queue, first, n, then next at + 5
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
  for (int cur = 0; n[kCamera] + n[kLight] + n[kShadow] + n[kDone] > 0; cur ^= 1) {
    if (++passes > max_passes)
      throw std::logic_error("wavefront MMLT: the queues did not drain in " + std::to_string(max_passes) + " passes");
    if (n[kShadow] > 0) {
      const cl_uint m = n[kShadow];
      n[kShadow] = 0;
      shadow_.setArg(shadow_arg_, m);
      shadow_.setArg(shadow_arg_ + 1, next_[cur]);
      launches_.LaunchCounting(shadow_, m, "mmlt shadow rays", counts_, n, kQueues);
    }
    if (n[kDone] > 0) {
      // The steps' next proposals join the paths the last shade left in next_[cur].
      const cl_uint m = n[kDone];
      n[kDone] = 0;
      step_.setArg(step_arg_, m);
      step_.setArg(step_arg_ + 3, next_[cur]);
      launches_.LaunchCounting(step_, m, "mmlt step", counts_, n, kQueues);
    }
    const cl_uint camera = n[kCamera], light = n[kLight];
    if (camera + light == 0) continue;  // what is left are shadow rays of new proposals
    extend_.setArg(extend_arg_, next_[cur]);
    extend_.setArg(extend_arg_ + 1, camera);
    extend_.setArg(extend_arg_ + 2, light);
    launches_.Launch(extend_, camera + light, "mmlt extend");
    n[kCamera] = n[kLight] = 0;
    // Both shade kernels count on from the counters n (the second after the first).
    for (auto [k, arg, m, offset, what] : {std::tuple{&shade_camera_, camera_arg_, camera, cl_uint(0), "mmlt shade camera"},
                                           std::tuple{&shade_light_, light_arg_, light, cl_uint(chains_), "mmlt shade light"}}) {
      if (m == 0) continue;
      k->setArg(arg, next_[cur]);
      k->setArg(arg + 1, offset);
      k->setArg(arg + 2, m);
      k->setArg(arg + 5, next_[cur ^ 1]);
      launches_.LaunchCounting(*k, m, what, counts_, n, kQueues);
    }
  }
}

}  // namespace selmlt
