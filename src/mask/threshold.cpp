// The binary importance S (METHOD.md section 3, step 5).
//
// Binary on purpose: intermediate importances blend OMC and MMLT visibly worse than a
// clean split. The low value is eps, not 0, because MLT estimates the whole image and a
// zero importance where the target is nonzero would leave seams between the two parts.
#include "selmlt/mask.h"

namespace selmlt {

std::vector<float> Threshold(const std::vector<float>& values, float threshold, float eps) {
  std::vector<float> out(values.size());
  // A NaN is not below the threshold, so it goes to 1: when the noise is unknown, MMLT
  // (which renders everything, only less efficiently) is the safe side.
  for (size_t i = 0; i < values.size(); ++i) out[i] = values[i] < threshold ? eps : 1.f;
  return out;
}

}  // namespace selmlt
