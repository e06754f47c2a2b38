// The glTF loader's parts (private to src/scene/): the Loader class, whose methods live in
// one file per section of the work (gltf_loader.cpp: files, GLB, parsing, the node walk;
// gltf_materials.cpp: textures and materials; gltf_geometry.cpp: accessors and triangles;
// gltf_lights_camera.cpp: punctual lights, emitters and the camera), and the small helpers
// they share.
#pragma once

#include <selmlt/image.h>
#include <selmlt/scene.h>

#include "gltf_math.h"
#include "scene_memory.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace selmlt::gltf {

constexpr double kPi = 3.14159265358979323846;
// World-space coordinates beyond this are treated like infinite ones: float ray tracing
// cannot resolve them (edges, areas and the scene radius would overflow a float).
constexpr double kMaxCoordinate = 1e18;
// Emitted radiance and light intensities are clamped to this (finite in float with room
// for the products the kernels form).
constexpr double kMaxRadiance = 1e20;

// "2^28" for powers of two, else the number.
inline std::string LimitText(size_t v) {
  for (int k = 10; k < 64; ++k)
    if (v == (size_t(1) << k)) return "2^" + std::to_string(k);
  return std::to_string(v);
}

inline std::string NumText(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

// A JSON number as an index: -1 unless it is an integer that fits an int.
inline int ToIndex(double v) {
  if (!(v >= 0 && v <= double(std::numeric_limits<int>::max()))) return -1;
  return int(v);
}

inline const std::set<std::string> kSupportedExtensions = {
    "KHR_materials_emissive_strength", "KHR_materials_ior",      "KHR_materials_transmission",
    "KHR_materials_volume",            "KHR_materials_specular", "KHR_materials_clearcoat",
    "KHR_texture_transform",           "KHR_lights_punctual",    "KHR_materials_anisotropy",
    "KHR_materials_sheen",             "KHR_materials_dispersion"};
inline const std::set<std::string> kMetadataExtensions = {"KHR_xmp", "KHR_xmp_json_ld"};

inline std::string FirstLine(const std::string& s) {
  std::istringstream in(s);
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) return line;
  }
  return "";
}

inline std::string OneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

inline double SrgbToLinear(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

// Images as tinygltf decodes them (gltf_loader.cpp, LoadImageCallback): an image that
// cannot be decoded is recorded here and only becomes an error if a material uses it.
struct ImageLoadState {
  std::map<int, std::string> failures;  // image index -> why it has no pixels
  const tinygltf::Model* model = nullptr;  // being filled; buffers come before images
  int max_size = 16384;
};

// ---- tinygltf::Value helpers ----------------------------------------------------------

inline const tinygltf::Value* FindExt(const tinygltf::ExtensionMap& m, const char* name) {
  auto it = m.find(name);
  if (it == m.end() || !it->second.IsObject()) return nullptr;
  return &it->second;
}

inline const tinygltf::Value* Member(const tinygltf::Value* obj, const char* key) {
  if (!obj || !obj->IsObject() || !obj->Has(key)) return nullptr;
  return &obj->Get(key);
}

inline double Number(const tinygltf::Value* obj, const char* key, double def) {
  const tinygltf::Value* v = Member(obj, key);
  if (!v || !v->IsNumber()) return def;
  return v->GetNumberAsDouble();
}

inline void NumberArray(const tinygltf::Value* obj, const char* key, double* out, int n) {
  const tinygltf::Value* v = Member(obj, key);
  if (!v || !v->IsArray() || int(v->ArrayLen()) < n) return;
  for (int i = 0; i < n; ++i) {
    const tinygltf::Value& e = v->Get(i);
    if (e.IsNumber()) out[i] = e.GetNumberAsDouble();
  }
}

// A textureInfo, either parsed by tinygltf or read from an extension's JSON.
struct TexInfoView {
  int index = -1;
  int texcoord = 0;
  double scale = 1;
  const tinygltf::ExtensionMap* extensions = nullptr;
  const tinygltf::Value* json = nullptr;  // the textureInfo object when from an extension
};

inline TexInfoView ViewOf(const tinygltf::TextureInfo& t) {
  TexInfoView v;
  v.index = t.index;
  v.texcoord = t.texCoord;
  v.extensions = &t.extensions;
  return v;
}
inline TexInfoView ViewOf(const tinygltf::NormalTextureInfo& t) {
  TexInfoView v;
  v.index = t.index;
  v.texcoord = t.texCoord;
  v.scale = t.scale;
  v.extensions = &t.extensions;
  return v;
}
inline TexInfoView ViewOf(const tinygltf::Value* ext, const char* key) {
  TexInfoView v;
  const tinygltf::Value* t = Member(ext, key);
  if (!t || !t->IsObject()) return v;
  v.index = ToIndex(Number(t, "index", -1));
  v.texcoord = ToIndex(Number(t, "texCoord", 0));
  v.json = t;
  return v;
}


// The default material (gltf_materials.cpp): white, rough, opaque dielectric.
Material DefaultMaterial();

// Clamps v into [lo, hi] (NaN -> lo), counting a change.
inline float Clamp(double v, double lo, double hi, int& clamped) {
  if (std::isnan(v)) {
    ++clamped;
    return float(lo);
  }
  if (v < lo || v > hi) {
    ++clamped;
    return float(std::clamp(v, lo, hi));
  }
  return float(v);
}

// ---- the loader -------------------------------------------------------------------------

struct Instance {
  int node;
  M4 world;
};

struct RawTri {
  V3 p[3];
  int v[3];
  int material;
  int object;
  int flags;
};

class Loader {
 public:
  Loader(const std::string& path, const LoadOptions& options, const LoadLimits& limits)
      : path_(path), options_(options), limits_(limits) {
    scene_.path = path;
  }

  // From a file, or from bytes in memory (base_dir empty: no external files).
  Scene Run();
  Scene RunFromMemory(const unsigned char* data, size_t size, const std::string& base_dir);

 private:
  [[noreturn]] void Fail(const std::string& problem) const {
    throw SceneError(OneLine(path_ + ": " + problem));
  }
  void Warn(const std::string& w) { scene_.warnings.push_back(OneLine(w)); }

  std::string MeshName(int mesh) const {
    const std::string& n = model_.meshes[size_t(mesh)].name;
    return n.empty() ? "mesh " + std::to_string(mesh) : "mesh '" + n + "'";
  }

  void Parse();
  void ParseBytes(const unsigned char* data, size_t size, const std::string& base_dir,
                  bool allow_files);
  void CheckGlbLayout(const unsigned char* data, size_t size) const;
  Scene Convert();
  void CheckAssetVersion() const;
  void CheckExtensions();
  void WalkNodes();
  void Enter(int node, const M4& parent);
  void ConvertMaterials();
  void ConvertMaterial(const tinygltf::Material& src, Material& dst, int& clamped);
  void SetTexRef(const TexInfoView& info, int slot, bool srgb, Material& dst,
                 const std::string& what);
  int TextureFor(int gltf_texture, bool srgb, const std::string& what);
  const unsigned char* AccessorBytes(int acc_index, size_t* stride, size_t* elem_size,
                                     const tinygltf::Accessor** acc_out);
  void ReadFloats(int acc_index, int comps, std::vector<double>& out, const char* what,
                  int mesh);
  void ReadIndices(int acc_index, std::vector<uint32_t>& out, int mesh);
  void AddPrimitive(const Instance& inst, int mesh, int prim_index);
  void BuildTriangles();
  void BuildLights();
  void BuildCamera();
  void ComputeFeatures();
  double EmissiveTextureMean(int texture);

  std::string path_;
  LoadOptions options_;
  LoadLimits limits_;
  Scene scene_;
  tinygltf::Model model_;
  ImageLoadState image_state_;

  std::vector<Instance> mesh_instances_, camera_instances_, light_instances_;
  std::vector<RawTri> raw_;
  int default_material_ = -1;
  bool has_default_material_ = false;

  std::map<int, size_t> image_offset_;             // image -> first texel
  std::map<std::pair<int, int>, int> texture_map_;  // (image, flags) -> TextureInfo
  std::map<int, double> texture_mean_;             // TextureInfo -> mean linear luminance
  int points_lines_skipped_ = 0;
  int bad_tangents_ = 0;
  int generated_tangent_prims_ = 0;
  size_t nonunit_normals_ = 0;   // finite, nonzero file normals not of unit length
  size_t bad_uvs_ = 0;           // non-finite texture coordinates, set to 0
  int clamped_ = 0;              // out-of-range material values
  int dispersion_ignored_ = 0;   // KHR_materials_dispersion where nothing can disperse
  int light_clamped_ = 0;        // out-of-range punctual light values

  // The node walk (an explicit stack, so a deep chain of nodes cannot overflow the
  // call stack).
  struct Frame {
    int node;
    M4 world;
    size_t next_child;
  };
  std::vector<Frame> walk_;
  std::vector<char> on_path_;
  size_t node_instances_ = 0;
};

// File access for tinygltf's external URIs: regular files only (never a FIFO or a device

}  // namespace selmlt::gltf
