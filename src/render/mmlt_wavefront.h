// MMLT's mutations by the wavefront kernels (kernels/wavefront/mmlt.cl), the form
// SELMLT_KERNELS=wavefront picks for mmlt, mis and the MMLT half of selective: the same
// chains as the megakernel mmlt_mutate, each proposal's path traced by stage kernels
// over queues by stage and by kind of sub-path. MmltChains (render/mmlt_chains.h) owns
// the chains and calls Mutate in place of its megakernel launch; the bootstrap and the
// chains' start stay megakernels (one launch each per render).
#pragma once

#include "render/wavefront.h"

namespace selmlt {

// The chain population's device buffers the mutations read and write (MmltChains's).
struct MmltChainBuffers {
  cl::Buffer chains, coords, importance, length_scale, length_duty, length_mis;
  cl::Buffer splat_direct, splat_indirect, odd_splat_direct, odd_splat_indirect;
};

class MmltWavefront {
 public:
  MmltWavefront(RenderSession& session, KernelDesign design, const MmltChainBuffers& buffers, size_t num_chains,
                int max_length);
  // `count` mutations of every full-duty chain (mmlt_chain_mutations), as one launch of
  // mmlt_mutate makes them.
  void Mutate(long count);

 private:
  size_t chains_;
  int max_length_;
  StageLaunches launches_;
  // Path states and pending shadow rays per chain; the next-path and shadow queues, each
  // in two buffers that take turns (one is read in a pass while the other fills); the
  // step queue; the queue counters.
  cl::Buffer state_, shadows_, next_[2], shadow_queue_[2], done_queue_, counts_;
  cl::Program program_;
  cl::Kernel begin_, step_, extend_, shade_camera_, shade_light_;
  // The first argument of each kernel that Mutate sets per launch.
  int begin_arg_ = 0, step_arg_ = 0, extend_arg_ = 0, camera_arg_ = 0, light_arg_ = 0;
};

}  // namespace selmlt
