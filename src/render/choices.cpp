// The names of the settings' choices (selmlt/render.h) and their one parse.
#include <selmlt/render.h>

#include <iterator>
#include <stdexcept>

namespace selmlt {

namespace {

// Each in its enum's order.
constexpr const char* kMethodNames[] = {"pt", "lt", "ibpt", "mmlt", "mis", "selective"};
constexpr const char* kOmcMethodNames[] = {"ibpt", "lt", "pt", "auto"};
constexpr const char* kCompositeNames[] = {"blend", "binary"};
constexpr const char* kMmltLightNames[] = {"all", "indirect"};
constexpr const char* kMmltNormalisationNames[] = {"bootstrap", "omc"};
static_assert(std::size(kMethodNames) == size_t(Method::kSelective) + 1);
static_assert(std::size(kOmcMethodNames) == size_t(OmcMethod::kAuto) + 1);
static_assert(std::size(kCompositeNames) == size_t(Composite::kBinary) + 1);
static_assert(std::size(kMmltLightNames) == size_t(MmltLight::kIndirect) + 1);
static_assert(std::size(kMmltNormalisationNames) == size_t(MmltNormalisation::kOmc) + 1);

// The value of E that `names` (in E's order) gives `name`; `what` names the choice.
template <class E, size_t N>
E Parse(const std::string& name, const char* const (&names)[N], const char* what) {
  std::string list;
  for (size_t i = 0; i < N; ++i) {
    if (name == names[i]) return E(i);
    list += (list.empty() ? "" : ", ") + std::string(names[i]);
  }
  throw std::invalid_argument("unknown " + std::string(what) + " '" + name + "' (available: " + list + ")");
}

}  // namespace

const char* MethodName(Method m) { return kMethodNames[size_t(m)]; }
Method ParseMethod(const std::string& name) { return Parse<Method>(name, kMethodNames, "method"); }
std::vector<std::string> MethodNames() { return {std::begin(kMethodNames), std::end(kMethodNames)}; }

const char* OmcMethodName(OmcMethod m) { return kOmcMethodNames[size_t(m)]; }
OmcMethod ParseOmcMethod(const std::string& name) { return Parse<OmcMethod>(name, kOmcMethodNames, "OMC method"); }

const char* CompositeName(Composite c) { return kCompositeNames[size_t(c)]; }
Composite ParseComposite(const std::string& name) { return Parse<Composite>(name, kCompositeNames, "composite"); }

const char* MmltLightName(MmltLight l) { return kMmltLightNames[size_t(l)]; }
MmltLight ParseMmltLight(const std::string& name) { return Parse<MmltLight>(name, kMmltLightNames, "MMLT light"); }

const char* MmltNormalisationName(MmltNormalisation n) { return kMmltNormalisationNames[size_t(n)]; }
MmltNormalisation ParseMmltNormalisation(const std::string& name) {
  return Parse<MmltNormalisation>(name, kMmltNormalisationNames, "MMLT normalisation");
}

}  // namespace selmlt
