// libFuzzer target: the glTF scene loader on arbitrary bytes, as .gltf JSON or .glb
// (chosen by the magic bytes, as for a file). Every input must either load or be refused
// with a SceneError whose message is one line naming the input; anything else (a crash,
// a sanitizer report, another exception, a NaN in the arrays the device reads) is a bug.
//
// Loads from memory with no external files and limits small enough that the fuzzer
// finds bugs rather than the memory limit.
#include <selmlt/scene.h>

#include "scene/scene_memory.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace {

void Check(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz_scene_loader: invariant broken: %s\n", what);
  std::abort();
}

bool Finite4(const sl_float4& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) && std::isfinite(v.w);
}

// What a loaded scene promises the renderer.
void CheckScene(const selmlt::Scene& s) {
  using namespace selmlt;
  Check(!s.triangles.empty(), "a loaded scene has triangles");
  Check(!s.lights.empty(), "a loaded scene has an emitter");
  Check(s.triangles.size() == s.triangle_info.size(), "one TriangleInfo per triangle");
  for (size_t t = 0; t < s.triangles.size(); ++t) {
    const Triangle& tri = s.triangles[t];
    const TriangleInfo& info = s.triangle_info[t];
    Check(Finite4(tri.v0) && Finite4(tri.e1) && Finite4(tri.e2), "finite triangle");
    Check(info.area > 0 && std::isfinite(info.area), "positive finite area");
    for (int k = 0; k < 3; ++k)
      Check(info.v[k] >= 0 && size_t(info.v[k]) < s.vertices.size(), "vertex index in range");
    Check(info.material >= 0 && size_t(info.material) < s.materials.size(), "material in range");
    Check(info.light < 0 || size_t(info.light) < s.lights.size(), "light in range");
  }
  for (const Vertex& v : s.vertices) {
    Check(Finite4(v.normal) && Finite4(v.uv) && Finite4(v.tangent), "finite vertex attributes");
  }
  for (const Material& m : s.materials) {
    Check(Finite4(m.base_color) && Finite4(m.emission) && Finite4(m.specular) &&
              Finite4(m.sigma_a),
          "finite material colours");
    Check(std::isfinite(m.metallic) && std::isfinite(m.roughness) && std::isfinite(m.ior) &&
              std::isfinite(m.transmission) && std::isfinite(m.alpha_cutoff),
          "finite material factors");
    for (const TextureRef& r : m.tex) {
      Check(r.texture < 0 || size_t(r.texture) < s.textures.size(), "texture in range");
      Check(std::isfinite(r.scale) && std::isfinite(r.rotation) && std::isfinite(r.offset[0]) &&
                std::isfinite(r.offset[1]) && std::isfinite(r.uv_scale[0]) &&
                std::isfinite(r.uv_scale[1]),
            "finite texture transform");
    }
  }
  for (const TextureInfo& t : s.textures)
    Check(t.width > 0 && t.height > 0 && t.offset >= 0 &&
              size_t(t.offset) + size_t(t.width) * size_t(t.height) <= s.texels.size(),
          "texture inside the texel array");
  double psum = 0;
  for (const Light& l : s.lights) {
    Check(Finite4(l.radiance) && Finite4(l.position) && Finite4(l.direction), "finite light");
    Check(std::isfinite(l.power) && l.power >= 0, "finite light power");
    Check(std::isfinite(l.pdf_select) && l.pdf_select >= 0, "finite selection pdf");
    Check(l.type != SL_LIGHT_TRIANGLE ||
              (l.triangle >= 0 && size_t(l.triangle) < s.triangles.size()),
          "triangle light in range");
    Check(std::isfinite(l.cos_inner) && std::isfinite(l.cos_outer), "finite spot cone");
    psum += l.pdf_select;
  }
  Check(std::fabs(psum - 1) < 1e-3, "selection pdfs sum to 1");
  const Camera& c = s.camera;
  Check(Finite4(c.position) && Finite4(c.forward) && Finite4(c.up) && Finite4(c.right),
        "finite camera");
  Check(c.width >= 1 && c.height >= 1 && c.width <= 16384 && c.height <= 16384, "image size");
  Check(std::isfinite(c.tan_half_x) && std::isfinite(c.tan_half_y) && c.tan_half_y > 0,
        "finite field of view");
  Check(std::isfinite(s.globals.scene_radius) && std::isfinite(s.globals.ray_epsilon),
        "finite scene radius");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  selmlt::LoadLimits limits;
  limits.max_accessor_count = 1 << 20;
  limits.max_vertices = 1 << 20;
  limits.max_triangles = 1 << 20;
  limits.max_node_instances = 1 << 16;
  limits.max_texture_size = 1024;
  limits.max_texels = 1 << 22;
  selmlt::LoadOptions options;
  options.env_white = size > 0 && (data[size - 1] & 1);  // both ways, chosen by the input
  const std::string name = "fuzz-input";
  try {
    selmlt::Scene s = selmlt::LoadSceneFromMemory(name, data, size, options, "", limits);
    CheckScene(s);
  } catch (const selmlt::SceneError& e) {
    const std::string m = e.what();
    Check(m.rfind(name + ": ", 0) == 0, "the message starts with the input's name");
    Check(m.find('\n') == std::string::npos, "the message is one line");
    Check(m.size() > name.size() + 2, "the message says the problem");
  }
  return 0;
}
