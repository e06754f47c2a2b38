// The device reads host structs as they are: their layout must agree member by member.
#include <gtest/gtest.h>

#include <selmlt/device_types.h>

#include <cstddef>
#include <string>
#include <vector>

#include "cl/program.h"
#include "../../kernels/tests/layout_fields.h"

using namespace selmlt;

TEST(Layout, HostAndDeviceAgreeOnEveryStruct) {
  DeviceContext dc(ChooseDevice(""));
  cl::Program p = BuildProgram(dc, "tests/layout_probe.cl", "");
  cl::Kernel k(p, "layout_probe");
  std::vector<unsigned> host;
  std::vector<std::string> names;
#define SL_SIZE(T)                 \
  host.push_back(sizeof(T));       \
  names.push_back("sizeof(" #T ")");
#define SL_FIELD(T, f)                \
  host.push_back(offsetof(T, f));     \
  names.push_back("offsetof(" #T ", " #f ")");
  SL_LAYOUT_STRUCTS(SL_SIZE)
  SL_LAYOUT_FIELDS(SL_FIELD)
  cl::Buffer out(dc.context, CL_MEM_WRITE_ONLY, host.size() * sizeof(unsigned));
  k.setArg(0, out);
  dc.queue.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(1));
  std::vector<unsigned> dev(host.size());
  dc.queue.enqueueReadBuffer(out, CL_TRUE, 0, dev.size() * sizeof(unsigned), dev.data());
  for (size_t i = 0; i < host.size(); ++i) EXPECT_EQ(host[i], dev[i]) << names[i];
  // Every struct's size is a multiple of 16 so arrays of them align sl_float4 members.
#define SL_ALIGNED(T) EXPECT_EQ(sizeof(T) % 16, 0u) << #T;
  SL_LAYOUT_STRUCTS(SL_ALIGNED)
}
