// The BSDF (kernels/bsdf/bsdf.h) as the device runs it, through kernels/tests/bsdf_probe.cl:
// sampling matches the pdf (chi-square goodness of fit, as pbrt and Mitsuba test it), sample
// weights agree with bsdf_eval, the pdf integrates to the fraction of successful samples,
// reflection is reciprocal and refraction obeys the adjoint relation, no material creates
// energy, and the delta lobes reflect and refract where and as often as they must.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <map>
#include <memory>
#include <ostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cl/program.h"

using namespace selmlt;

namespace {

constexpr double kPi = 3.14159265358979323846;
// Lobe indices of bsdf.h.
constexpr int kLobeMetal = 1;
constexpr int kLobeGlass = 4;

struct V3 {
  double x = 0, y = 0, z = 0;
};
V3 operator-(V3 a) { return {-a.x, -a.y, -a.z}; }
double Len(V3 a) { return std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z); }
V3 Dir(double cos_theta, double phi) {
  double s = std::sqrt(std::max(0.0, 1.0 - cos_theta * cos_theta));
  return {s * std::cos(phi), s * std::sin(phi), cos_theta};
}

// A material in glTF terms; Params() is the probe's flat layout (bsdf_probe.cl's comment),
// with the alphas kernels/scene/surface.h's material_bsdf derives.
struct Material {
  std::string name;
  std::array<double, 3> base{1, 1, 1};
  double metallic = 0, roughness = 0.5, spec_weight = 1, ior = 1.5;
  double transmission = 0, clearcoat = 0, cc_roughness = 0;
  bool thin = false;
  double anisotropy = 0;  // KHR_materials_anisotropy strength
  std::array<double, 3> sheen{0, 0, 0};
  double sheen_roughness = 0;
  // Anisotropy or sheen: the probe built with SL_FEATURE_ANISOTROPY and SL_FEATURE_SHEEN.
  bool Featured() const { return anisotropy > 0 || sheen[0] > 0 || sheen[1] > 0 || sheen[2] > 0; }
  std::vector<float> Params() const {
    double f0 = std::pow((ior - 1) / (ior + 1), 2);
    double a = roughness * roughness, a_t = sl_anisotropic_alpha(float(a), float(anisotropy));
    double a_y = Featured() ? std::max(a, 1e-3) : a;
    double sr = std::max(sheen_roughness, 0.07);
    return {float(base[0]), float(base[1]), float(base[2]), float(f0), float(f0), float(f0),
            float(spec_weight), float(metallic), float(a_t), float(ior),
            float(transmission), float(clearcoat), float(cc_roughness * cc_roughness), thin ? 1.0f : 0.0f,
            float(a_y), float(sheen[0]), float(sheen[1]), float(sheen[2]), float(sr * sr), 0.0f};
  }
};

Material Lambert() {
  Material m;
  m.name = "Lambert";
  m.base = {0.8, 0.6, 0.4};
  m.roughness = 1;
  m.spec_weight = 0;
  return m;
}
Material Dielectric() {
  Material m;
  m.name = "Dielectric";
  m.base = {0.8, 0.6, 0.4};
  m.roughness = 0.5;
  return m;
}
Material Metal(double roughness, const std::string& name) {
  Material m;
  m.name = name;
  m.base = {0.9, 0.6, 0.3};
  m.metallic = 1;
  m.roughness = roughness;
  return m;
}
Material Glass(double roughness, bool thin, const std::string& name) {
  Material m;
  m.name = name;
  m.transmission = 1;
  m.roughness = roughness;
  m.thin = thin;
  return m;
}
Material Clearcoat() {
  Material m = Lambert();
  m.name = "Clearcoat";
  m.clearcoat = 1;
  m.cc_roughness = 0.2;
  return m;
}
Material Mixture() {
  Material m;
  m.name = "Mixture";
  m.base = {0.9, 0.7, 0.5};
  m.metallic = 0.5;
  m.transmission = 0.5;
  m.roughness = 0.4;
  return m;
}
// Transmission mixed with the opaque lobes (0 < (1 - metallic) transmission < 1), the
// materials whose glass lobe is only a part of the surface.
Material MixedGlass(double transmission, double metallic, double roughness, double clearcoat, bool thin,
                    const std::string& name) {
  Material m;
  m.name = name;
  m.base = {0.9, 0.8, 0.6};
  m.transmission = transmission;
  m.metallic = metallic;
  m.roughness = roughness;
  m.clearcoat = clearcoat;
  m.cc_roughness = 0.2;
  m.thin = thin;
  return m;
}
Material CoatedGlass() { return MixedGlass(0.7, 0, 0.25, 1, false, "CoatedGlass"); }
Material ThinMixture() { return MixedGlass(0.5, 0.4, 0.3, 0, true, "ThinMixture"); }
// KHR_materials_anisotropy: brushed metal (alpha 0.67 along the tangent, 0.09 across), a
// smooth one (a ridge: alpha 0.64 along, 1e-3 across) and rough anisotropic glass.
Material BrushedMetal(double roughness, const std::string& name) {
  Material m = Metal(roughness, name);
  m.anisotropy = 0.8;
  return m;
}
Material AnisotropicGlass() {
  Material m = Glass(0.3, false, "AnisotropicGlass");
  m.anisotropy = 0.6;
  return m;
}
// KHR_materials_dispersion: glass as a path of 380 nm meets it, through the most dispersive
// glass the extension's table names (rutile's Abbe number 9.8): the ior 1.5 becomes 1.61
// (integrators/dispersion.h sets it, and F0 with it, as bsdf_set_ior does here).
Material DispersedGlass() {
  Material m = Glass(0.3, false, "DispersedGlass");
  m.ior = sl_dispersion_ior(1.5f, 2.04f, 380.0f);
  return m;
}
// KHR_materials_sheen: velvet over a diffuse base, a smooth sheen over a dielectric under a
// clear coat, and a sheen too bright for its albedo (renormalised, sheen.h).
Material Velvet() {
  Material m = Lambert();
  m.name = "Velvet";
  m.sheen = {0.9, 0.5, 0.7};
  m.sheen_roughness = 0.6;
  return m;
}
Material CoatedSheen() {
  Material m = Dielectric();
  m.name = "CoatedSheen";
  m.sheen = {0.8, 0.8, 0.8};
  m.sheen_roughness = 0.15;
  m.clearcoat = 0.7;
  m.cc_roughness = 0.2;
  return m;
}
Material WhiteSmoothSheen() {
  Material m = Lambert();
  m.name = "WhiteSmoothSheen";
  m.base = {1, 1, 1};
  m.sheen = {1, 1, 1};
  m.sheen_roughness = 0;
  return m;
}

struct Sample {
  V3 wi;
  std::array<double, 3> weight{};
  double pdf = 0;
  bool delta = false, ok = false;
  int lobe = -1;
};
struct Eval {
  std::array<double, 3> f{};
  double pdf = 0;
};

// The probe program and its kernels, built once.
class Probe {
 public:
  static Probe& Get() {
    static Probe probe;
    return probe;
  }

  // lambertian: the program built with SL_LAMBERTIAN_ONLY (for Lambertian materials only).
  std::vector<Sample> SampleMany(const Material& m, V3 wo, int radiance, size_t n, uint64_t seed, bool lambertian = false) {
    std::mt19937_64 rng(seed);
    std::vector<float> u(3 * n);
    for (auto& x : u) x = float(rng() >> 40) * 0x1p-24f;  // [0, 1)
    std::vector<float> params = m.Params();
    cl::Buffer pb(dc_.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, params.size() * sizeof(float), params.data());
    cl::Buffer ub(dc_.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, u.size() * sizeof(float), u.data());
    cl::Buffer ob(dc_.context, CL_MEM_WRITE_ONLY, 12 * n * sizeof(float));
    cl_float4 w = {{float(wo.x), float(wo.y), float(wo.z), 0.0f}};
    cl::Kernel& sample = lambertian ? lambertian_sample_ : m.Featured() ? featured_sample_ : sample_;
    sample.setArg(0, pb);
    sample.setArg(1, w);
    sample.setArg(2, cl_int(radiance));
    sample.setArg(3, ub);
    sample.setArg(4, ob);
    sample.setArg(5, cl_int(n));
    dc_.queue.enqueueNDRangeKernel(sample, cl::NullRange, Global(n), cl::NDRange(kLocal));
    std::vector<float> out(12 * n);
    dc_.queue.enqueueReadBuffer(ob, CL_TRUE, 0, out.size() * sizeof(float), out.data());
    std::vector<Sample> s(n);
    for (size_t i = 0; i < n; ++i) {
      const float* o = &out[12 * i];
      s[i].wi = {o[0], o[1], o[2]};
      s[i].weight = {o[3], o[4], o[5]};
      s[i].pdf = o[6];
      s[i].delta = o[7] != 0;
      s[i].lobe = int(o[8]);
      s[i].ok = o[9] != 0;
    }
    return s;
  }

  // wo has one entry (the same for every wi) or one per wi.
  // featured: the program built with anisotropy and sheen, whatever the material.
  std::vector<Eval> EvalMany(const Material& m, const std::vector<V3>& wo, const std::vector<V3>& wi, int radiance,
                             bool featured = false, bool lambertian = false) {
    size_t n = wi.size();
    if (n == 0) return {};
    std::vector<float> wof, wif(3 * n);
    for (const V3& v : wo) wof.insert(wof.end(), {float(v.x), float(v.y), float(v.z)});
    for (size_t i = 0; i < n; ++i) {
      wif[3 * i] = float(wi[i].x);
      wif[3 * i + 1] = float(wi[i].y);
      wif[3 * i + 2] = float(wi[i].z);
    }
    std::vector<float> params = m.Params();
    cl::Buffer pb(dc_.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, params.size() * sizeof(float), params.data());
    cl::Buffer ob_wo(dc_.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, wof.size() * sizeof(float), wof.data());
    cl::Buffer ob_wi(dc_.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, wif.size() * sizeof(float), wif.data());
    cl::Buffer ob(dc_.context, CL_MEM_WRITE_ONLY, 4 * n * sizeof(float));
    cl::Kernel& eval = lambertian ? lambertian_eval_ : featured || m.Featured() ? featured_eval_ : eval_;
    eval.setArg(0, pb);
    eval.setArg(1, ob_wo);
    eval.setArg(2, cl_int(wo.size() == 1 ? 0 : 3));
    eval.setArg(3, ob_wi);
    eval.setArg(4, cl_int(radiance));
    eval.setArg(5, ob);
    eval.setArg(6, cl_int(n));
    dc_.queue.enqueueNDRangeKernel(eval, cl::NullRange, Global(n), cl::NDRange(kLocal));
    std::vector<float> out(4 * n);
    dc_.queue.enqueueReadBuffer(ob, CL_TRUE, 0, out.size() * sizeof(float), out.data());
    std::vector<Eval> e(n);
    for (size_t i = 0; i < n; ++i) {
      e[i].f = {out[4 * i], out[4 * i + 1], out[4 * i + 2]};
      e[i].pdf = out[4 * i + 3];
    }
    return e;
  }

  // The sheen albedo table's lookup (kernels/bsdf/sheen.h) at each cosine, for sheen alpha a.
  std::vector<double> SheenAlbedo(const std::vector<double>& cos_o, double a) {
    std::vector<float> c(cos_o.begin(), cos_o.end()), out(c.size());
    cl::Buffer cb(dc_.context, CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, c.size() * sizeof(float), c.data());
    cl::Buffer ob(dc_.context, CL_MEM_WRITE_ONLY, c.size() * sizeof(float));
    cl::Kernel k(featured_program_, "bsdf_probe_sheen_albedo");
    k.setArg(0, cb);
    k.setArg(1, cl_float(a));
    k.setArg(2, ob);
    k.setArg(3, cl_int(c.size()));
    dc_.queue.enqueueNDRangeKernel(k, cl::NullRange, Global(c.size()), cl::NDRange(kLocal));
    dc_.queue.enqueueReadBuffer(ob, CL_TRUE, 0, out.size() * sizeof(float), out.data());
    return {out.begin(), out.end()};
  }

 private:
  // One work-group size for every launch, so PoCL compiles each kernel once.
  static constexpr size_t kLocal = 64;
  static cl::NDRange Global(size_t n) { return cl::NDRange((n + kLocal - 1) / kLocal * kLocal); }
  Probe() : dc_(ChooseDevice("")) {
    const std::string base = "-DSL_FEATURE_TRANSMISSION -DSL_FEATURE_CLEARCOAT -DSL_FEATURE_SPECULAR -DSL_FEATURE_METAL";
    program_ = BuildProgram(dc_, "tests/bsdf_probe.cl", base);
    sample_ = cl::Kernel(program_, "bsdf_probe_sample");
    eval_ = cl::Kernel(program_, "bsdf_probe_eval");
    featured_program_ = BuildProgram(dc_, "tests/bsdf_probe.cl", base + " -DSL_FEATURE_ANISOTROPY -DSL_FEATURE_SHEEN");
    featured_sample_ = cl::Kernel(featured_program_, "bsdf_probe_sample");
    featured_eval_ = cl::Kernel(featured_program_, "bsdf_probe_eval");
    lambertian_program_ = BuildProgram(dc_, "tests/bsdf_probe.cl", base + " -DSL_LAMBERTIAN_ONLY");
    lambertian_sample_ = cl::Kernel(lambertian_program_, "bsdf_probe_sample");
    lambertian_eval_ = cl::Kernel(lambertian_program_, "bsdf_probe_eval");
  }
  DeviceContext dc_;
  cl::Program program_, featured_program_, lambertian_program_;
  cl::Kernel sample_, eval_, featured_sample_, featured_eval_, lambertian_sample_, lambertian_eval_;
};

// ---------------------------------------------------------------------------------------
// Statistics.

// Regularised lower incomplete gamma P(a, x): series for x < a + 1, else 1 - the continued
// fraction of Q (modified Lentz), both to double precision.
double RegularisedGammaP(double a, double x) {
  if (x <= 0) return 0;
  double log_prefix = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1) {
    double term = 1 / a, sum = term;
    for (int n = 1; n < 100000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::fabs(term) < std::fabs(sum) * 1e-15) break;
    }
    return std::min(1.0, sum * std::exp(log_prefix));
  }
  const double tiny = 1e-300;
  double b = x + 1 - a, c = 1 / tiny, d = 1 / b, h = d;
  for (int i = 1; i < 100000; ++i) {
    double an = -i * (i - a);
    b += 2;
    d = an * d + b;
    if (std::fabs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1 / d;
    double delta = d * c;
    h *= delta;
    if (std::fabs(delta - 1) < 1e-15) break;
  }
  return std::max(0.0, 1 - std::exp(log_prefix) * h);
}

// Upper tail of the chi-square distribution with k degrees of freedom.
double ChiSquarePValue(double chi2, int dof) { return 1 - RegularisedGammaP(0.5 * dof, 0.5 * chi2); }

// The (theta, phi) grid over the full sphere. theta cells split at the horizon.
constexpr int kThetaCells = 20, kPhiCells = 40, kCells = kThetaCells * kPhiCells;

int CellOf(V3 w) {
  double z = std::clamp(w.z / Len(w), -1.0, 1.0);
  double theta = std::acos(z), phi = std::atan2(w.y, w.x);
  if (phi < 0) phi += 2 * kPi;
  int t = std::min(kThetaCells - 1, int(theta / kPi * kThetaCells));
  int p = std::min(kPhiCells - 1, int(phi / (2 * kPi) * kPhiCells));
  return t * kPhiCells + p;
}

// Integral of bsdf_pdf(wo, .) over each cell (solid angle: sin(theta) dtheta dphi), by the
// midpoint rule on n x n sub-cells, n doubling (8 ... 256) in the cells where successive
// estimates still disagree by more than `tolerance(estimate)`, and in the cells that read 0
// while samples landed there (`observed`): a lobe's edge (total internal reflection's) may
// cut a sliver off a cell that the coarse grids miss.
std::vector<double> CellIntegrals(const Material& m, V3 wo, double sample_count, const std::vector<double>& observed) {
  Probe& probe = Probe::Get();
  const double dt = kPi / kThetaCells, dp = 2 * kPi / kPhiCells;
  auto integrate = [&](const std::vector<int>& cells, int n) {
    std::vector<V3> wi;
    wi.reserve(cells.size() * n * n);
    for (int c : cells) {
      int t = c / kPhiCells, p = c % kPhiCells;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          double theta = (t + (i + 0.5) / n) * dt, phi = (p + (j + 0.5) / n) * dp;
          wi.push_back({std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta)});
        }
    }
    std::vector<Eval> e = probe.EvalMany(m, {wo}, wi, 1);
    std::vector<double> result(cells.size());
    size_t k = 0;
    for (size_t ci = 0; ci < cells.size(); ++ci) {
      int t = cells[ci] / kPhiCells;
      double sum = 0;
      for (int i = 0; i < n; ++i) {
        double theta = (t + (i + 0.5) / n) * dt;
        for (int j = 0; j < n; ++j) sum += e[k++].pdf * std::sin(theta);
      }
      result[ci] = sum * (dt / n) * (dp / n);
    }
    return result;
  };
  // An error in an expected count of 2% of its standard deviation changes chi-square by
  // far less than its own noise.
  auto converged = [&](double coarse, double fine) {
    double e = fine * sample_count;
    return std::fabs(fine - coarse) * sample_count <= 0.02 * std::sqrt(std::max(e, 1.0));
  };
  std::vector<int> active(kCells);
  for (int c = 0; c < kCells; ++c) active[c] = c;
  std::vector<double> coarse = integrate(active, 8), result(kCells);
  int n = 16;
  while (!active.empty()) {
    std::vector<double> fine = integrate(active, n);
    std::vector<int> next;
    std::vector<double> next_coarse;
    for (size_t i = 0; i < active.size(); ++i) {
      result[active[i]] = fine[i];
      const bool unseen = fine[i] == 0 && observed[size_t(active[i])] > 0;
      if ((!converged(coarse[i], fine[i]) || unseen) && n < 256) {
        next.push_back(active[i]);
        next_coarse.push_back(fine[i]);
      }
    }
    active.swap(next);
    coarse.swap(next_coarse);
    n *= 2;
  }
  return result;
}

struct Chi2Result {
  double chi2 = 0, p_value = 1;
  int dof = 0;
  std::string error;  // a cell with samples where the pdf is 0
};

// Pearson's test of observed against expected counts, cells with an expected count below 5
// pooled (pbrt's procedure). Expected counts are not renormalised: a pdf that integrates
// to something else than the success rate fails too.
Chi2Result ChiSquare(const std::vector<double>& observed, const std::vector<double>& expected, double sample_count) {
  std::vector<int> order(observed.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = int(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return expected[a] < expected[b]; });
  Chi2Result r;
  double pooled_obs = 0, pooled_exp = 0;
  int pooled_cells = 0;
  for (int i : order) {
    if (expected[i] == 0) {
      if (observed[i] > sample_count * 1e-5) {
        std::ostringstream s;
        s << observed[i] << " samples in cell " << i << " (theta " << i / kPhiCells << ", phi " << i % kPhiCells
          << ") where the pdf is 0";
        r.error = s.str();
        r.p_value = 0;
        return r;
      }
    } else if (expected[i] < 5 || (pooled_cells > 0 && pooled_exp < 5)) {
      pooled_obs += observed[i];
      pooled_exp += expected[i];
      ++pooled_cells;
    } else {
      r.chi2 += (observed[i] - expected[i]) * (observed[i] - expected[i]) / expected[i];
      ++r.dof;
    }
  }
  if (pooled_cells > 0) {
    r.chi2 += (pooled_obs - pooled_exp) * (pooled_obs - pooled_exp) / pooled_exp;
    ++r.dof;
  }
  r.dof -= 1;
  if (r.dof < 1) {
    r.error = "fewer than two cells with enough expected samples";
    r.p_value = 0;
    return r;
  }
  r.p_value = ChiSquarePValue(r.chi2, r.dof);
  return r;
}

// ---------------------------------------------------------------------------------------
// The cases: a material seen from outside (wo.z > 0) or from inside (wo.z < 0).

struct Case {
  Material m;
  bool inside = false;
  std::string Name() const { return m.name + (inside ? "Inside" : ""); }
  V3 Wo(double cos_theta, double phi = 0.7) const { return Dir(inside ? -cos_theta : cos_theta, phi); }
};

std::vector<Case> NonDeltaCases() {
  return {{Lambert()},
          {Dielectric()},
          {Metal(0.3, "RoughMetal")},
          {Metal(0.1, "SmoothMetal")},
          {Glass(0.3, false, "RoughGlass")},
          {Glass(0.3, false, "RoughGlass"), true},
          {Glass(0.3, true, "ThinGlass")},
          {Glass(0.3, true, "ThinGlass"), true},
          {Clearcoat()},
          {Mixture()},
          {Mixture(), true},
          {CoatedGlass()},
          {CoatedGlass(), true},
          {ThinMixture(), true},
          {BrushedMetal(0.3, "BrushedMetal")},
          {BrushedMetal(0.0, "BrushedSmoothMetal")},
          {AnisotropicGlass()},
          {AnisotropicGlass(), true},
          {DispersedGlass(), true},
          {Velvet()},
          {CoatedSheen()},
          {WhiteSmoothSheen()}};
}

const std::vector<double> kChi2Cosines = {0.9, 0.5, 0.1};
constexpr size_t kChi2Samples = 400000;
// Sidak: the family of all chi-square tests rejects a correct sampler with probability 1%.
double Chi2Significance() {
  double tests = double(NonDeltaCases().size() * kChi2Cosines.size());
  return 1 - std::pow(1 - 0.01, 1 / tests);
}

struct Chi2Data {
  std::vector<double> observed, expected;
  double ok_fraction = 0, pdf_integral = 0;
};

// Histogram and expected counts of one case and wo, computed once for both tests that
// use them.
const Chi2Data& Chi2For(const Case& c, int wo_index, const Material* pdf_material = nullptr) {
  static std::map<std::string, Chi2Data> cache;
  std::string key = c.Name() + "/" + std::to_string(wo_index) + (pdf_material ? "/" + pdf_material->name : "");
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  V3 wo = c.Wo(kChi2Cosines[wo_index]);
  Chi2Data d;
  d.observed.assign(kCells, 0);
  std::vector<Sample> s = Probe::Get().SampleMany(c.m, wo, 1, kChi2Samples, 1000 + wo_index + (c.inside ? 100 : 0));
  size_t ok = 0;
  for (const Sample& x : s)
    if (x.ok) {
      ++ok;
      d.observed[CellOf(x.wi)] += 1;
    }
  d.ok_fraction = double(ok) / kChi2Samples;
  std::vector<double> integrals = CellIntegrals(pdf_material ? *pdf_material : c.m, wo, kChi2Samples, d.observed);
  d.expected.resize(kCells);
  for (int i = 0; i < kCells; ++i) {
    d.expected[i] = integrals[i] * kChi2Samples;
    d.pdf_integral += integrals[i];
  }
  return cache[key] = d;
}

void PrintTo(const Case& c, std::ostream* os) { *os << c.Name(); }

class BsdfMaterial : public ::testing::TestWithParam<Case> {};

// 1. The samples of bsdf_sample are distributed as bsdf_pdf says.
void CheckChi2(const Case& c) {
  double significance = Chi2Significance();
  for (int k = 0; k < int(kChi2Cosines.size()); ++k) {
    const Chi2Data& d = Chi2For(c, k);
    Chi2Result r = ChiSquare(d.observed, d.expected, kChi2Samples);
    EXPECT_TRUE(r.error.empty()) << c.Name() << " cos " << kChi2Cosines[k] << ": " << r.error;
    EXPECT_GE(r.p_value, significance) << c.Name() << " cos " << kChi2Cosines[k] << ": chi2 " << r.chi2 << ", dof "
                                       << r.dof << ", p " << r.p_value;
  }
}

// 3. The pdf integrates to at most 1, and to the fraction of bsdf_sample calls that succeed
// (the samples' density is the pdf, a failed sample has none).
void CheckPdfIntegral(const Case& c) {
  for (int k = 0; k < int(kChi2Cosines.size()); ++k) {
    const Chi2Data& d = Chi2For(c, k);
    double sigma = std::sqrt(d.ok_fraction * (1 - d.ok_fraction) / kChi2Samples);
    // Measured |integral - success rate| <= 5.3e-4 over the 42 pairs; 1e-3 + 4 sigma (the midpoint rule: 1.9e-4 on SmoothMetal).
    EXPECT_LE(d.pdf_integral, 1.0 + 1e-3) << c.Name() << " cos " << kChi2Cosines[k];
    EXPECT_NEAR(d.pdf_integral, d.ok_fraction, 1e-3 + 4 * sigma) << c.Name() << " cos " << kChi2Cosines[k];
    std::cout << "  " << c.Name() << " cos " << kChi2Cosines[k] << ": pdf integral " << d.pdf_integral
              << ", success rate " << d.ok_fraction << " (sigma " << sigma << ")\n";
  }
}

bool Close(double a, double b, double rel, double abs_floor = 0) {
  return std::fabs(a - b) <= rel * std::max(std::fabs(a), std::fabs(b)) + abs_floor;
}

// 2. A non-delta sample's weight is f |cos_i| / pdf, its pdf is bsdf_pdf.
void CheckSampleWeights(const Case& c) {
  Probe& probe = Probe::Get();
  for (double cos_o : {1.0, 0.7, 0.3, 0.1}) {
    V3 wo = c.Wo(cos_o, 2.1);
    std::vector<Sample> s = probe.SampleMany(c.m, wo, 1, 20000, 77);
    std::vector<V3> wi;
    std::vector<const Sample*> ns;
    for (const Sample& x : s)
      if (x.ok) {
        EXPECT_FALSE(x.delta) << c.Name();
        wi.push_back(x.wi);
        ns.push_back(&x);
      }
    ASSERT_GT(wi.size(), 1000u) << c.Name() << " cos " << cos_o;
    std::vector<Eval> e = probe.EvalMany(c.m, {wo}, wi, 1);
    int bad = 0;
    for (size_t i = 0; i < wi.size(); ++i) {
      const Sample& x = *ns[i];
      bool good = Close(x.pdf, e[i].pdf, 1e-3);
      for (int ch = 0; ch < 3; ++ch) good = good && Close(x.weight[ch], e[i].f[ch] * std::fabs(x.wi.z) / e[i].pdf, 1e-3);
      if (!good && ++bad <= 3)
        ADD_FAILURE() << c.Name() << " cos " << cos_o << ": wi (" << x.wi.x << ", " << x.wi.y << ", " << x.wi.z
                      << ") sample pdf " << x.pdf << " bsdf_pdf " << e[i].pdf << ", weight " << x.weight[0]
                      << " f cos / pdf " << e[i].f[0] * std::fabs(x.wi.z) / e[i].pdf;
    }
    EXPECT_EQ(bad, 0) << c.Name() << " cos " << cos_o;
  }
}

// 5. Directional albedo (mean weight, failures counting 0) <= 1 + 3 sigma for every wo.
// radiance = 0 so refraction carries no 1/eta^2 (which would exceed 1 leaving a medium).
void CheckAlbedo(const Material& m, bool inside, size_t n, std::vector<double>* albedo_out = nullptr,
                 std::vector<double>* sigma_out = nullptr) {
  Case c{m, inside};
  for (double cos_o : {0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 0.85, 1.0}) {
    std::vector<Sample> s = Probe::Get().SampleMany(m, c.Wo(cos_o, 0.3), 0, n, 4242);
    double max_albedo = 0, max_sigma = 0;
    for (int ch = 0; ch < 3; ++ch) {
      double sum = 0, sum2 = 0;
      for (const Sample& x : s)
        if (x.ok) {
          sum += x.weight[ch];
          sum2 += x.weight[ch] * x.weight[ch];
        }
      double mean = sum / n, var = std::max(0.0, sum2 / n - mean * mean);
      double sigma = std::sqrt(var / n);
      EXPECT_LE(mean, 1 + 3 * sigma + 1e-5) << c.Name() << " cos " << cos_o << " channel " << ch;
      if (mean > max_albedo) max_albedo = mean, max_sigma = sigma;
    }
    if (albedo_out) albedo_out->push_back(max_albedo);
    if (sigma_out) sigma_out->push_back(max_sigma);
  }
}

// 4. Reciprocity. Reflection: f(wo, wi) = f(wi, wo), in either transport mode (the mode
// only matters for refraction); for the inside cases, reflection inside the medium.
void CheckReflectionReciprocity(const Case& c) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<V3> a, b;  // both on the side of the case's wo
  for (int i = 0; i < 4000; ++i) {
    a.push_back(c.Wo(u(rng), 2 * kPi * u(rng)));
    b.push_back(c.Wo(u(rng), 2 * kPi * u(rng)));
  }
  Probe& probe = Probe::Get();
  for (int radiance : {0, 1}) {
    std::vector<Eval> fab = probe.EvalMany(c.m, a, b, radiance), fba = probe.EvalMany(c.m, b, a, radiance);
    int bad = 0;
    double max_f = 0;
    for (size_t i = 0; i < a.size(); ++i)
      for (int ch = 0; ch < 3; ++ch) {
        max_f = std::max(max_f, fab[i].f[ch]);
        if (!Close(fab[i].f[ch], fba[i].f[ch], 1e-4, 1e-7) && ++bad <= 3)
          ADD_FAILURE() << c.Name() << " radiance " << radiance << ": f(wo, wi) " << fab[i].f[ch] << " f(wi, wo) "
                        << fba[i].f[ch] << " at wo.z " << a[i].z << " wi.z " << b[i].z;
      }
    EXPECT_EQ(bad, 0) << c.Name();
    EXPECT_GT(max_f, 0) << c.Name();
  }
}

// One test per case: ctest runs each test in its own process, and checks 1 and 3 share the case's histograms.
TEST_P(BsdfMaterial, SamplesPdfWeightsAlbedoAndReciprocity) {
  const Case& c = GetParam();
  {
    SCOPED_TRACE("1. chi-square: samples follow the pdf");
    CheckChi2(c);
  }
  {
    SCOPED_TRACE("3. the pdf integrates to the success rate");
    CheckPdfIntegral(c);
  }
  {
    SCOPED_TRACE("2. sample weight is f cos / pdf");
    CheckSampleWeights(c);
  }
  {
    SCOPED_TRACE("5. albedo at most one");
    CheckAlbedo(c.m, c.inside, 50000);
  }
  {
    SCOPED_TRACE("4. reflection is reciprocal");
    CheckReflectionReciprocity(c);
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, BsdfMaterial, ::testing::ValuesIn(NonDeltaCases()),
                         [](const ::testing::TestParamInfo<Case>& i) { return i.param.Name(); });

// 4. Refraction. bsdf.h: radiance = 1 divides refraction by etap^2 (etap = eta_i / eta_o,
// the relative ior across the interface in the direction wo -> wi), radiance = 0 does not.
// The radiance BSDF's adjoint is the importance BSDF with the directions swapped:
//   f_radiance(wo, wi) = f_importance(wi, wo)      (Veach 1997, eq. 5.16 / pbrt-v4 9.5.2),
// equivalently f_radiance(wo, wi) / eta_i^2 = f_radiance(wi, wo) / eta_o^2. Thin-walled
// transmission does not bend: f(wo, wi) = f(wi, wo) in both modes. Reflection from inside
// is reciprocal too. And bsdf_pdf is positive both ways wherever f is: a bidirectional
// method needs the reverse pdf bsdf_pdf(wi, wo) of every vertex it can connect.

// A direction near the specular continuation of w through (transmit) or off the smooth
// interface, so that the narrow lobes of smooth-ish materials are probed where they are
// large, not only where they are nearly 0. Total internal reflection gives the reflection.
V3 NearSpecular(V3 w, const Material& m, bool transmit, double spread, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, spread);
  V3 r{-w.x, -w.y, w.z};
  if (transmit && m.thin) {
    r = -w;
  } else if (transmit) {
    double eta = w.z > 0 ? m.ior : 1 / m.ior, c = std::fabs(w.z);
    double sin2_t = (1 - c * c) / (eta * eta);
    if (sin2_t < 1) r = {-w.x / eta, -w.y / eta, -std::copysign(std::sqrt(1 - sin2_t), w.z)};
  }
  V3 p{r.x + g(rng), r.y + g(rng), r.z + g(rng)};
  double l = Len(p);
  p = {p.x / l, p.y / l, p.z / l};
  if (p.z * r.z < 0) p.z = -p.z;
  return p;
}

// Checks the adjoint relation, reciprocity and the reverse pdf of m on 8000 direction
// pairs: wo on either side, wi on the other (transmission) or, one in four, the same side;
// half of them uniform, half near the specular direction. Returns how many transmitting
// pairs have f > 0 (out of about 6000).
int CheckAdjoint(const Material& m, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Probe& probe = Probe::Get();
  std::vector<V3> a, b;
  for (int i = 0; i < 8000; ++i) {
    V3 wa = Dir(u(rng), 2 * kPi * u(rng)), wb = Dir(u(rng), 2 * kPi * u(rng));
    if (i % 2) wa = -wa;
    bool transmit = i % 4 != 3;
    if (i % 8 >= 4) {
      // Away from grazing angles, where float rounding of cos_o and cos_i alone is beyond
      // the tolerances below.
      wa = Dir(std::copysign(0.05 + 0.95 * u(rng), wa.z), 2 * kPi * u(rng));
      do wb = NearSpecular(wa, m, transmit, 0.1 * u(rng), rng);
      while (std::fabs(wb.z) < 0.05);
    } else {
      wb.z = transmit ? -std::copysign(wb.z, wa.z) : std::copysign(wb.z, wa.z);
    }
    a.push_back(wa);
    b.push_back(wb);
  }
  std::vector<Eval> rad_ab = probe.EvalMany(m, a, b, 1), imp_ab = probe.EvalMany(m, a, b, 0);
  std::vector<Eval> rad_ba = probe.EvalMany(m, b, a, 1), imp_ba = probe.EvalMany(m, b, a, 0);
  int bad = 0, transmitted = 0, no_pdf = 0, skipped = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    bool transmission = a[i].z * b[i].z < 0;
    double etap = transmission && !m.thin ? (a[i].z > 0 ? m.ior : 1 / m.ior) : 1.0;
    // Pairs nearly at grazing incidence on their microfacet h are left out: there Fresnel
    // from the optically denser side is evaluated next to the critical angle, where a
    // direction's float length (1 +- 6e-8) moves cos_t by as much as its value (and f, and
    // whether f is 0, with it). Such pairs are a few percent.
    V3 wb = b[i];
    if (transmission && m.thin) wb.z = -wb.z;
    double s = transmission && !m.thin ? etap : 1;
    V3 h{a[i].x + s * wb.x, a[i].y + s * wb.y, a[i].z + s * wb.z};
    double hl = Len(h), oh = (a[i].x * h.x + a[i].y * h.y + a[i].z * h.z) / hl,
           ih = (wb.x * h.x + wb.y * h.y + wb.z * h.z) / hl;
    if (!(std::min(std::fabs(oh), std::fabs(ih)) > 0.02)) {
      ++skipped;
      continue;
    }
    // Refraction through a rough interface is evaluated in float through (i.h + o.h / etap)^2,
    // a difference of terms of opposite sign: the two directions round differently, up to
    // ~2e-3 relative near the edge of the lobe's support (the same formulas in double agree
    // to 1e-15). A wrong adjoint factor would be off by etap^2 = 2.25, a lobe weighted
    // differently from the two sides by 1 / ((1 - metallic) transmission) or more.
    double tol = transmission && !m.thin ? 5e-3 : 1e-4;
    bool good = true, positive = false;
    for (int ch = 0; ch < 3; ++ch) {
      double fr = rad_ab[i].f[ch], fi = imp_ab[i].f[ch];
      positive = positive || fr > 0;
      good = good && Close(fr, imp_ba[i].f[ch], tol, 1e-7) && Close(fr * etap * etap, fi, 1e-5, 1e-7);
      if (m.thin || !transmission) good = good && Close(fr, rad_ba[i].f[ch], tol, 1e-7);
    }
    if (transmission && positive) ++transmitted;
    if (!good && ++bad <= 3)
      ADD_FAILURE() << m.name << ": wo (" << a[i].x << ", " << a[i].y << ", " << a[i].z << ") wi (" << b[i].x << ", "
                    << b[i].y << ", " << b[i].z << "): f_rad(wo, wi) " << rad_ab[i].f[0] << " f_imp(wo, wi) "
                    << imp_ab[i].f[0] << " f_rad(wi, wo) " << rad_ba[i].f[0] << " f_imp(wi, wo) " << imp_ba[i].f[0];
    if (positive && !(rad_ab[i].pdf > 0 && rad_ba[i].pdf > 0) && ++no_pdf <= 3)
      ADD_FAILURE() << m.name << ": f(wo, wi) " << rad_ab[i].f[0] << " > 0 at wo.z " << a[i].z << " wi.z " << b[i].z
                    << " but bsdf_pdf(wo, wi) " << rad_ab[i].pdf << ", reverse bsdf_pdf(wi, wo) " << rad_ba[i].pdf;
  }
  EXPECT_EQ(bad, 0) << m.name << ": pairs that break the adjoint relation";
  EXPECT_EQ(no_pdf, 0) << m.name << ": pairs with f > 0 and a pdf of 0 one way";
  EXPECT_LT(skipped, int(a.size()) / 20) << m.name;
  std::cout << "  " << m.name << ": " << a.size() - skipped << " pairs checked (" << transmitted
            << " transmitting with f > 0), " << skipped << " at grazing microfacet incidence left out\n";
  return transmitted;
}

TEST(Bsdf, RefractionObeysTheAdjointRelation) {
  for (bool thin : {false, true}) {
    Material m = Glass(0.3, thin, thin ? "ThinGlass" : "RoughGlass");
    EXPECT_GT(CheckAdjoint(m, 11), 1000) << m.name;
  }
}

// The same for transmission mixed with the opaque lobes: the glass lobe must carry the
// same weight seen from outside and from inside, or light going in and light coming out
// of an object disagree (f_radiance(wo, wi) != f_importance(wi, wo)).
TEST(Bsdf, MixedTransmissionIsReciprocal) {
  std::vector<Material> materials = {
      MixedGlass(0.3, 0, 0.3, 0, false, "Transmission03"),
      MixedGlass(0.7, 0, 0.1, 0, false, "Transmission07Smoothish"),
      MixedGlass(0.5, 0.4, 0.3, 0, false, "Metal04Transmission05"),
      MixedGlass(0.5, 0.4, 0.1, 0, false, "Metal04Transmission05Smoothish"),
      CoatedGlass(),
      MixedGlass(0.3, 0.4, 0.1, 1, false, "CoatedMetal04Transmission03Smoothish"),
      Mixture(),
      ThinMixture(),
      MixedGlass(0.5, 0.4, 0.3, 1, true, "ThinCoatedMixture")};
  for (const Material& m : materials) EXPECT_GT(CheckAdjoint(m, 13), 1000) << m.name;
}

// 1. The chi-square test can fail: roughness 0.3 samples against the roughness 0.35 pdf.
TEST(Bsdf, Chi2RejectsAWrongPdf) {
  Case c{Metal(0.3, "RoughMetal")};
  Material wrong = Metal(0.35, "RoughMetal035");
  const Chi2Data& d = Chi2For(c, 1, &wrong);
  Chi2Result r = ChiSquare(d.observed, d.expected, kChi2Samples);
  EXPECT_TRUE(r.error.empty()) << r.error;
  EXPECT_LT(r.p_value, Chi2Significance()) << "chi2 " << r.chi2 << " dof " << r.dof;
  std::cout << "  roughness 0.3 samples vs roughness 0.35 pdf: chi2 " << r.chi2 << ", dof " << r.dof << ", p "
            << r.p_value << "\n";
  // And the statistics themselves: P(a, x) at known values.
  EXPECT_NEAR(ChiSquarePValue(3.841458820694124, 1), 0.05, 1e-9);
  EXPECT_NEAR(ChiSquarePValue(124.342113404, 100), 0.05, 1e-8);
  EXPECT_NEAR(ChiSquarePValue(2, 2), std::exp(-1.0), 1e-12);
}

Material SmoothMirror() { return Metal(0, "SmoothMirror"); }
Material SmoothGlass() { return Glass(0, false, "SmoothGlass"); }

// 5. Delta lobes conserve energy; a white Lambertian reflects everything (white furnace,
// one bounce); a white rough metal with F0 = 1 loses only what masking loses.
TEST(Bsdf, AlbedoOfDeltaAndWhiteMaterials) {
  CheckAlbedo(SmoothMirror(), false, 20000);
  CheckAlbedo(SmoothGlass(), false, 20000);
  CheckAlbedo(SmoothGlass(), true, 20000);
  // A coat over glass: the light the coat reflects does not reach the interface below.
  Material coated = SmoothGlass();
  coated.name = "SmoothCoatedGlass";
  coated.clearcoat = 1;
  CheckAlbedo(coated, false, 20000);
  CheckAlbedo(coated, true, 20000);
  Material white = Lambert();
  white.name = "WhiteLambert";
  white.base = {1, 1, 1};
  std::vector<double> albedo, sigma;
  CheckAlbedo(white, false, 20000, &albedo, &sigma);
  // Every sample weighs exactly 1 (measured 1 + 2.3e-8); 1e-6 fails on one lost sample in 20000.
  for (double a : albedo) EXPECT_NEAR(a, 1.0, 1e-6) << "white Lambert";
  Material metal = Metal(0.3, "WhiteMetal");
  metal.base = {1, 1, 1};
  albedo.clear();
  CheckAlbedo(metal, false, 50000, &albedo, &sigma);
  // Measured 0.99009, sigma 4.2e-4 (masking's ~1% loss): 5 sigma fails a further 0.25% loss.
  EXPECT_NEAR(albedo.back(), 0.99009, 5 * sigma.back()) << "white rough metal at normal incidence";
}

double SchlickHost(double f0, double c) { return f0 + (1 - f0) * std::pow(1 - c, 5); }
// Exact unpolarised Fresnel reflectance, cos_i < 0 from inside (eta = n_inside / n_outside).
double FresnelHost(double cos_i, double eta) {
  if (cos_i < 0) {
    eta = 1 / eta;
    cos_i = -cos_i;
  }
  double sin2_t = (1 - cos_i * cos_i) / (eta * eta);
  if (sin2_t >= 1) return 1;
  double cos_t = std::sqrt(1 - sin2_t);
  double rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t), rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  return 0.5 * (rp * rp + rs * rs);
}

// 6. A smooth mirror reflects about the normal with Schlick's F (F0 = base colour).
TEST(Bsdf, SmoothMirrorIsADeltaReflection) {
  Material m = SmoothMirror();
  for (double cos_o : {1.0, 0.8, 0.5, 0.2, 0.05}) {
    V3 wo = Dir(cos_o, 1.3);
    std::vector<Sample> s = Probe::Get().SampleMany(m, wo, 1, 1000, 3);
    int bad = 0;
    for (const Sample& x : s) {
      bool good = x.ok && x.delta && x.lobe == kLobeMetal && std::fabs(x.wi.x + wo.x) < 1e-6 &&
                  std::fabs(x.wi.y + wo.y) < 1e-6 && std::fabs(x.wi.z - wo.z) < 1e-6;
      for (int ch = 0; ch < 3; ++ch) good = good && Close(x.weight[ch], SchlickHost(m.base[ch], cos_o), 1e-5);
      if (!good && ++bad <= 3)
        ADD_FAILURE() << "cos " << cos_o << ": ok " << x.ok << " delta " << x.delta << " lobe " << x.lobe << " wi ("
                      << x.wi.x << ", " << x.wi.y << ", " << x.wi.z << ") weight " << x.weight[0] << " expected "
                      << SchlickHost(m.base[0], cos_o);
    }
    EXPECT_EQ(bad, 0) << "cos " << cos_o;
  }
}

// 6. Smooth glass reflects with the exact Fresnel probability, refracts by Snell's law, and
// reflects totally from inside beyond the critical angle.
TEST(Bsdf, SmoothGlassFollowsFresnelAndSnell) {
  Material m = SmoothGlass();
  const size_t n = 100000;
  struct Dirn {
    double cos_o;
    bool inside;
  };
  // From inside the critical angle is at cos = sqrt(1 - 1/1.5^2) = 0.745.
  for (Dirn d : std::vector<Dirn>{{1.0, false}, {0.8, false}, {0.5, false}, {0.2, false}, {0.05, false},
                                  {1.0, true}, {0.9, true}, {0.8, true}, {0.7, true}, {0.4, true}, {0.05, true}}) {
    SCOPED_TRACE(std::string(d.inside ? "inside" : "outside") + " cos " + std::to_string(d.cos_o));
    V3 wo = Dir(d.inside ? -d.cos_o : d.cos_o, 0.4);
    double F = FresnelHost(wo.z, m.ior);
    double sin_i = std::sqrt(1 - d.cos_o * d.cos_o);
    double eta_t = d.inside ? 1 / m.ior : m.ior;  // n_t / n_i
    if (d.inside && d.cos_o < 0.74) EXPECT_EQ(F, 1.0);
    std::vector<Sample> s = Probe::Get().SampleMany(m, wo, 0, n, 9);
    size_t reflected = 0;
    int bad = 0;
    for (const Sample& x : s) {
      bool good = x.ok && x.delta && x.lobe == kLobeGlass && Close(x.weight[0], 1.0, 1e-5);
      if (x.wi.z * wo.z > 0) {
        ++reflected;
        good = good && std::fabs(x.wi.x + wo.x) < 1e-6 && std::fabs(x.wi.y + wo.y) < 1e-6 &&
               std::fabs(x.wi.z - wo.z) < 1e-6 && Close(x.pdf, F, 1e-4);
      } else {
        double sin_t = std::hypot(x.wi.x, x.wi.y);
        // Snell: sin_t = sin_i / (n_t / n_i); in the plane of incidence, on the other side.
        good = good && std::fabs(sin_t - sin_i / eta_t) < 1e-5 && std::fabs(Len(x.wi) - 1) < 1e-5 &&
               (sin_i < 1e-6 || std::fabs(x.wi.x * wo.y - x.wi.y * wo.x) < 1e-5) &&
               x.wi.x * wo.x + x.wi.y * wo.y <= 0 && Close(x.pdf, 1 - F, 1e-4);
      }
      if (!good && ++bad <= 3)
        ADD_FAILURE() << "ok " << x.ok << " delta " << x.delta << " lobe " << x.lobe << " wi (" << x.wi.x << ", "
                      << x.wi.y << ", " << x.wi.z << ") weight " << x.weight[0] << " pdf " << x.pdf << " F " << F;
    }
    EXPECT_EQ(bad, 0);
    double frac = double(reflected) / n;
    EXPECT_NEAR(frac, F, 4 * std::sqrt(F * (1 - F) / n) + 1e-4) << "reflection probability";
  }
}

// 6. From inside an object whose surface only partly transmits (w = (1 - metallic)
// transmission), smooth glass refracts out with probability w (1 - F), as light from
// outside refracts in, and reflects the rest, 1 - w (1 - F), back in: nothing is lost
// inside, so every sample weighs 1 (white base, no coat, importance mode).
TEST(Bsdf, SmoothMixtureFromInsideKeepsItsEnergy) {
  Material m = MixedGlass(0.5, 0.4, 0, 0, false, "SmoothMixture");
  m.base = {1, 1, 1};
  const double w = (1 - m.metallic) * m.transmission;
  const size_t n = 100000;
  for (double cos_o : {1.0, 0.9, 0.8, 0.5}) {
    SCOPED_TRACE("inside cos " + std::to_string(cos_o));
    V3 wo = Dir(-cos_o, 0.4);
    double R = 1 - w * (1 - FresnelHost(wo.z, m.ior));
    std::vector<Sample> s = Probe::Get().SampleMany(m, wo, 0, n, 21);
    size_t reflected = 0;
    int bad = 0;
    for (const Sample& x : s) {
      bool refl = x.wi.z * wo.z > 0;
      reflected += refl;
      bool good = x.ok && x.delta && x.lobe == kLobeGlass && Close(x.pdf, refl ? R : 1 - R, 1e-4);
      for (int ch = 0; ch < 3; ++ch) good = good && Close(x.weight[ch], 1.0, 1e-5);
      if (!good && ++bad <= 3)
        ADD_FAILURE() << "ok " << x.ok << " delta " << x.delta << " lobe " << x.lobe << " wi.z " << x.wi.z
                      << " weight " << x.weight[0] << " pdf " << x.pdf << " expected reflection probability " << R;
    }
    EXPECT_EQ(bad, 0);
    double frac = double(reflected) / n;
    EXPECT_NEAR(frac, R, 4 * std::sqrt(R * (1 - R) / n) + 1e-4) << "reflection probability";
  }
}


// The anisotropic forms of microfacet.h (SL_FEATURE_ANISOTROPY) reduce to the isotropic ones
// at zero strength: every isotropic material evaluates the same in both programs.
TEST(Bsdf, AnisotropicFormsAtZeroStrengthAreTheIsotropic) {
  Probe& probe = Probe::Get();
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<V3> wo, wi;
  for (int i = 0; i < 4000; ++i) {
    wo.push_back(Dir(u(rng), 2 * kPi * u(rng)));
    wi.push_back(Dir(2 * u(rng) - 1, 2 * kPi * u(rng)));
  }
  for (const Material& m : {Dielectric(), Metal(0.3, "RoughMetal"), Glass(0.3, false, "RoughGlass"),
                            Glass(0.3, true, "ThinGlass"), Clearcoat(), Mixture()}) {
    std::vector<Eval> iso = probe.EvalMany(m, wo, wi, 1), aniso = probe.EvalMany(m, wo, wi, 1, true);
    int bad = 0, positive = 0;
    for (size_t i = 0; i < wi.size(); ++i) {
      positive += iso[i].f[0] > 0;
      bool good = Close(iso[i].pdf, aniso[i].pdf, 1e-4, 1e-7);
      for (int ch = 0; ch < 3; ++ch) good = good && Close(iso[i].f[ch], aniso[i].f[ch], 1e-4, 1e-7);
      if (!good && ++bad <= 3)
        ADD_FAILURE() << m.name << ": f " << iso[i].f[0] << " vs " << aniso[i].f[0] << ", pdf " << iso[i].pdf
                      << " vs " << aniso[i].pdf;
    }
    EXPECT_EQ(bad, 0) << m.name;
    EXPECT_GT(positive, 1000) << m.name;
  }
}

// KHR_materials_anisotropy's strength widens the lobe along the frame's tangent (x) and
// keeps the material's roughness across it: seen from the normal, a brushed metal's
// reflections spread along x, an isotropic one's equally.
TEST(Bsdf, AnisotropyStretchesTheLobeAlongTheTangent) {
  auto spread = [](const Material& m) {
    std::vector<Sample> s = Probe::Get().SampleMany(m, {0, 0, 1}, 1, 100000, 31);
    double xx = 0, yy = 0;
    for (const Sample& x : s)
      if (x.ok) xx += x.wi.x * x.wi.x, yy += x.wi.y * x.wi.y;
    return xx / yy;
  };
  const double brushed = spread(BrushedMetal(0.3, "BrushedMetal")), iso = spread(Metal(0.3, "RoughMetal"));
  std::printf("<x^2> / <y^2> of reflected directions: brushed %.2f, isotropic %.3f\n", brushed, iso);
  EXPECT_GT(brushed, 4.0);
  EXPECT_NEAR(iso, 1.0, 0.03);
}

// The sheen's albedo table (kernels/bsdf/sheen_albedo.h, from scripts/make_sheen_albedo.py)
// is the sheen lobe's own directional albedo: a white sheen over a black base reflects E(cos)
// of the light, measured by the mean sample weight. A table integrated from another lobe
// (or rows swapped) is off by far more than the bilinear lookup's error.
TEST(Bsdf, SheenAlbedoTableIsTheLobesAlbedo) {
  Probe& probe = Probe::Get();
  const std::vector<double> cosines = {0.2, 0.5, 0.9};
  for (double r : {0.3, 0.6, 1.0}) {
    Material m = Lambert();
    m.name = "SheenOnBlack";
    m.base = {0, 0, 0};
    m.sheen = {1, 1, 1};
    m.sheen_roughness = r;
    std::vector<double> table = probe.SheenAlbedo(cosines, r * r);
    for (size_t k = 0; k < cosines.size(); ++k) {
      const size_t n = 200000;
      std::vector<Sample> s = probe.SampleMany(m, Dir(cosines[k], 0.4), 0, n, 600 + k);
      double sum = 0, sum2 = 0;
      for (const Sample& x : s)
        if (x.ok) sum += x.weight[0], sum2 += x.weight[0] * x.weight[0];
      const double mean = sum / n, sigma = std::sqrt(std::max(0.0, sum2 / n - mean * mean) / n);
      std::printf("sheen r %.1f cos %.1f: albedo %.4f +- %.4f, table %.4f\n", r, cosines[k], mean, sigma, table[k]);
      // The bilinear lookup between nodes 1/31 apart: measured within 0.7 % (r 0.3, cos 0.2)
      // and 2e-4 where the albedo is small (r 0.3, cos 0.9: 0.0054).
      EXPECT_GT(table[k], 1e-3);
      EXPECT_NEAR(mean, table[k], 0.01 * table[k] + 5e-4 + 4 * sigma) << "r " << r << " cos " << cosines[k];
    }
  }
}


// The diffuse lobe's direction is Shirley's concentric map of its two numbers, lifted to
// the hemisphere (sampling.h), computed here in double with the library's cos and sin: the
// kernel's polynomial cos and sin (cos_sin_quarter) must give the same direction to float
// precision. A distorted azimuth keeps every direction a unit vector and shifts the
// chi-square tests' cells too little to fail them, so this test compares samples one by one.
TEST(Bsdf, DiffuseDirectionsAreTheConcentricMapToFloatPrecision) {
  const size_t n = 1 << 14;
  const uint64_t seed = 77;
  std::vector<Sample> s = Probe::Get().SampleMany(Lambert(), {0, 0, 1}, 1, n, seed);
  std::mt19937_64 rng(seed);  // the numbers SampleMany drew: (u_lobe, u_dir.x, u_dir.y) per sample
  double worst = 0;
  for (size_t i = 0; i < n; ++i) {
    float u[3];
    for (float& x : u) x = float(rng() >> 40) * 0x1p-24f;
    const double ox = 2.0 * u[1] - 1, oy = 2.0 * u[2] - 1;
    V3 want{0, 0, 1};
    if (ox != 0 || oy != 0) {
      const bool x_major = std::fabs(ox) > std::fabs(oy);
      const double r = x_major ? ox : oy, t = x_major ? kPi / 4 * (oy / ox) : kPi / 2 - kPi / 4 * (ox / oy);
      want = {r * std::cos(t), r * std::sin(t), std::sqrt(std::max(0.0, 1 - r * r))};
    }
    ASSERT_TRUE(s[i].ok) << i;
    // x and y: z = sqrt(1 - r^2) amplifies float rounding near the rim (either kernel's).
    worst = std::max({worst, std::fabs(s[i].wi.x - want.x), std::fabs(s[i].wi.y - want.y)});
  }
  std::printf("largest difference of x or y: %.3g\n", worst);
  EXPECT_LT(worst, 5e-7);
}

// Scenes whose every material is Lambertian build the BSDF as base / pi alone
// (SL_LAMBERTIAN_ONLY, src/scene/scene_common.cpp): for such materials it must be the
// general model, sample for sample (the same numbers give the same direction, weight and
// pdf) and value for value, above, at and below the horizon, black bases included.
TEST(Bsdf, TheLambertianOnlyBuildIsTheGeneralModelForLambertianMaterials) {
  const size_t n = 4096;
  std::vector<Material> materials;
  for (std::array<double, 3> base : {std::array<double, 3>{0.8, 0.6, 0.4}, {1, 1, 1}, {0, 0, 0}, {0.05, 0.5, 0.9}})
    for (double roughness : {1.0, 0.3}) {
      Material m = Lambert();
      m.base = base;
      m.roughness = roughness;  // no lobe of a Lambertian material depends on it
      materials.push_back(m);
    }
  auto unit = [](V3 v) {
    const double l = Len(v);
    return V3{v.x / l, v.y / l, v.z / l};
  };
  const std::vector<V3> wos = {{0, 0, 1}, unit({0.3, -0.5, 0.8}), unit({1, 0.2, 0.01}), {1, 0, 0}, unit({0.2, 0.1, -0.9})};
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<V3> wis(n);
  for (V3& w : wis) w = unit({u(rng), u(rng), u(rng)});  // both hemispheres
  auto near = [](double a, double b) { return std::fabs(a - b) <= 1e-5 * (std::fabs(a) + std::fabs(b)) + 1e-7; };
  long ok_samples = 0;
  for (const Material& m : materials)
    for (const V3& wo : wos)
      for (int radiance : {0, 1}) {
        const std::vector<Sample> g = Probe::Get().SampleMany(m, wo, radiance, n, 11);
        const std::vector<Sample> l = Probe::Get().SampleMany(m, wo, radiance, n, 11, true);
        for (size_t i = 0; i < n; ++i) {
          ASSERT_EQ(g[i].ok, l[i].ok) << m.name << " sample " << i;
          if (!g[i].ok) continue;
          ++ok_samples;
          ASSERT_EQ(g[i].lobe, l[i].lobe);
          ASSERT_EQ(g[i].delta, l[i].delta);
          ASSERT_TRUE(near(g[i].pdf, l[i].pdf)) << g[i].pdf << " " << l[i].pdf;
          ASSERT_TRUE(near(g[i].wi.x, l[i].wi.x) && near(g[i].wi.y, l[i].wi.y) && near(g[i].wi.z, l[i].wi.z)) << i;
          for (int c = 0; c < 3; ++c)
            ASSERT_TRUE(near(g[i].weight[c], l[i].weight[c])) << g[i].weight[c] << " " << l[i].weight[c];
        }
        const std::vector<Eval> ge = Probe::Get().EvalMany(m, {wo}, wis, radiance);
        const std::vector<Eval> le = Probe::Get().EvalMany(m, {wo}, wis, radiance, false, true);
        for (size_t i = 0; i < n; ++i) {
          ASSERT_TRUE(near(ge[i].pdf, le[i].pdf)) << i << ": " << ge[i].pdf << " " << le[i].pdf;
          for (int c = 0; c < 3; ++c) ASSERT_TRUE(near(ge[i].f[c], le[i].f[c])) << ge[i].f[c] << " " << le[i].f[c];
        }
      }
  EXPECT_GT(ok_samples, long(n) * 10);  // the comparison saw scattering, not only failures
}

}  // namespace
