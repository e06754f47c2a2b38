// Disjoint random streams for the members of a job.
//
// Every random number of selmlt is a hash of (seed, index, sample): pixel and sample
// index for the OMC methods (kernels/sampling/source_hash.h), bootstrap path index and
// chain index for MMLT (kernels/mmlt.cl). A job of N members splits the 32-bit index
// space of samples, bootstrap paths and chains into N disjoint ranges, member m taking
// [m * stride, (m + 1) * stride) with stride = floor(2^32 / N): no two members ever use
// the same (seed, index, sample), for any N, and member 0 of a job of one renders
// exactly what a single-device render does.
#pragma once

#include <cstdint>

namespace selmlt {

struct StreamRange {
  uint32_t base = 0;
  uint64_t size = uint64_t(1) << 32;  // indices base .. base + size - 1
  bool Contains(uint64_t i) const { return i >= base && i < uint64_t(base) + size; }
};

inline StreamRange MemberStreams(int member, int members) {
  StreamRange r;
  if (members <= 1) return r;
  r.size = (uint64_t(1) << 32) / uint64_t(members);
  r.base = uint32_t(uint64_t(member) * r.size);
  return r;
}

}  // namespace selmlt
