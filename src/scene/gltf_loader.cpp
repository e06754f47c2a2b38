// glTF 2.0 (.gltf / .glb) to the renderer's flat scene arrays.
//
// tinygltf parses the file (its implementation lives in Debian's libtinygltf.so, so it is
// not compiled here); this file validates what tinygltf accepts without checking (accessor
// ranges, indices, node graphs, camera parameters), flattens the node hierarchy into world
// space, converts materials, textures, lights and the camera, and repairs what can be
// repaired with one warning per kind of repair.
#include <selmlt/scene.h>

#include "gltf_math.h"
#include "scene_memory.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

namespace selmlt {
namespace {

using namespace gltf;

constexpr double kPi = 3.14159265358979323846;
// World-space coordinates beyond this are treated like infinite ones: float ray tracing
// cannot resolve them (edges, areas and the scene radius would overflow a float).
constexpr double kMaxCoordinate = 1e18;
// Emitted radiance and light intensities are clamped to this (finite in float with room
// for the products the kernels form).
constexpr double kMaxRadiance = 1e20;

// "2^28" for powers of two, else the number.
std::string LimitText(size_t v) {
  for (int k = 10; k < 64; ++k)
    if (v == (size_t(1) << k)) return "2^" + std::to_string(k);
  return std::to_string(v);
}

std::string NumText(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

// A JSON number as an index: -1 unless it is an integer that fits an int.
int ToIndex(double v) {
  if (!(v >= 0 && v <= double(std::numeric_limits<int>::max()))) return -1;
  return int(v);
}

const std::set<std::string> kSupportedExtensions = {
    "KHR_materials_emissive_strength", "KHR_materials_ior",      "KHR_materials_transmission",
    "KHR_materials_volume",            "KHR_materials_specular", "KHR_materials_clearcoat",
    "KHR_texture_transform",           "KHR_lights_punctual"};
const std::set<std::string> kMetadataExtensions = {"KHR_xmp", "KHR_xmp_json_ld"};

std::string FirstLine(const std::string& s) {
  std::istringstream in(s);
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) return line;
  }
  return "";
}

std::string OneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

double Luminance(double r, double g, double b) { return 0.2126 * r + 0.7152 * g + 0.0722 * b; }

double SrgbToLinear(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

// ---- image header sniffing (dimensions before decoding) ------------------------------

bool PeekImageSize(const unsigned char* b, size_t n, int* w, int* h) {
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a};
  if (n >= 24 && std::memcmp(b, kPng, 8) == 0) {
    *w = int((uint32_t(b[16]) << 24) | (uint32_t(b[17]) << 16) | (uint32_t(b[18]) << 8) | b[19]);
    *h = int((uint32_t(b[20]) << 24) | (uint32_t(b[21]) << 16) | (uint32_t(b[22]) << 8) | b[23]);
    return true;
  }
  if (n >= 4 && b[0] == 0xff && b[1] == 0xd8) {
    size_t i = 2;
    while (i + 9 < n) {
      if (b[i] != 0xff) {
        ++i;
        continue;
      }
      unsigned char marker = b[i + 1];
      if (marker == 0xff) {
        ++i;
        continue;
      }
      if (marker == 0xd8 || marker == 0x01 || (marker >= 0xd0 && marker <= 0xd7)) {
        i += 2;
        continue;
      }
      size_t len = (size_t(b[i + 2]) << 8) | b[i + 3];
      bool sof = marker >= 0xc0 && marker <= 0xcf && marker != 0xc4 && marker != 0xc8 &&
                 marker != 0xcc;
      if (sof) {
        *h = (int(b[i + 5]) << 8) | b[i + 6];
        *w = (int(b[i + 7]) << 8) | b[i + 8];
        return true;
      }
      i += 2 + len;
    }
  }
  return false;
}

struct ImageLoadState {
  std::map<int, std::string> failures;  // image index -> why it has no pixels
  const tinygltf::Model* model = nullptr;  // being filled; buffers come before images
  int max_size = 16384;
};

// Decodes through tinygltf's stb loader, but never fails the whole parse: an image that
// cannot be decoded is recorded and only becomes an error if a material uses it.
bool LoadImageCallback(tinygltf::Image* image, const int image_idx, std::string* err,
                       std::string* warn, int req_width, int req_height,
                       const unsigned char* bytes, int size, void* user) {
  auto* state = static_cast<ImageLoadState*>(user);
  // tinygltf hands over a buffer view's bytes without checking that the view fits its
  // buffer; check before reading them.
  if (image->bufferView >= 0 && state->model) {
    const auto& views = state->model->bufferViews;
    const auto& buffers = state->model->buffers;
    bool ok = size_t(image->bufferView) < views.size();
    if (ok) {
      const auto& bv = views[size_t(image->bufferView)];
      ok = bv.buffer >= 0 && size_t(bv.buffer) < buffers.size();
      if (ok) {
        const size_t n = buffers[size_t(bv.buffer)].data.size();
        ok = bv.byteOffset <= n && bv.byteLength <= n - bv.byteOffset;
      }
    }
    if (!ok) {
      state->failures[image_idx] =
          "reads past the end of its buffer (buffer view " + std::to_string(image->bufferView) + ")";
      image->image.clear();
      return true;
    }
  }
  // glTF images are PNG or JPEG; anything else (which stb might still decode, at a size
  // it reads from the file) is refused before decoding, as is a size over the limit.
  int w = 0, h = 0;
  if (!bytes || size <= 0 || !PeekImageSize(bytes, size_t(size), &w, &h)) {
    state->failures[image_idx] = "is not a PNG or JPEG image (or its header is damaged)";
    image->image.clear();
    return true;
  }
  if (w > state->max_size || h > state->max_size || w <= 0 || h <= 0) {
    state->failures[image_idx] =
        "is " + std::to_string(w) + "x" + std::to_string(h) + " (" +
        (w <= 0 || h <= 0 ? std::string("an invalid size")
                          : "over the " + std::to_string(state->max_size) + "x" +
                                std::to_string(state->max_size) + " limit") +
        ")";
    image->image.clear();
    return true;
  }
  std::string e;
  if (!tinygltf::LoadImageData(image, image_idx, &e, warn, req_width, req_height, bytes, size,
                               nullptr)) {
    state->failures[image_idx] = "cannot be decoded (" + FirstLine(e) + ")";
    image->image.clear();
  }
  return true;
}

// ---- tinygltf::Value helpers ----------------------------------------------------------

const tinygltf::Value* FindExt(const tinygltf::ExtensionMap& m, const char* name) {
  auto it = m.find(name);
  if (it == m.end() || !it->second.IsObject()) return nullptr;
  return &it->second;
}

const tinygltf::Value* Member(const tinygltf::Value* obj, const char* key) {
  if (!obj || !obj->IsObject() || !obj->Has(key)) return nullptr;
  return &obj->Get(key);
}

double Number(const tinygltf::Value* obj, const char* key, double def) {
  const tinygltf::Value* v = Member(obj, key);
  if (!v || !v->IsNumber()) return def;
  return v->GetNumberAsDouble();
}

void NumberArray(const tinygltf::Value* obj, const char* key, double* out, int n) {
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

TexInfoView ViewOf(const tinygltf::TextureInfo& t) {
  TexInfoView v;
  v.index = t.index;
  v.texcoord = t.texCoord;
  v.extensions = &t.extensions;
  return v;
}
TexInfoView ViewOf(const tinygltf::NormalTextureInfo& t) {
  TexInfoView v;
  v.index = t.index;
  v.texcoord = t.texCoord;
  v.scale = t.scale;
  v.extensions = &t.extensions;
  return v;
}
TexInfoView ViewOf(const tinygltf::Value* ext, const char* key) {
  TexInfoView v;
  const tinygltf::Value* t = Member(ext, key);
  if (!t || !t->IsObject()) return v;
  v.index = ToIndex(Number(t, "index", -1));
  v.texcoord = ToIndex(Number(t, "texCoord", 0));
  v.json = t;
  return v;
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
// that would block or never end), within the size limit; none at all from memory.
struct FsState {
  bool allow = true;
  size_t max_bytes = 0;
};

bool FsFileExists(const std::string& path, void* user) {
  const auto* st = static_cast<const FsState*>(user);
  std::error_code ec;
  return st->allow && std::filesystem::is_regular_file(path, ec);
}

std::string FsExpand(const std::string& path, void*) { return path; }

bool FsReadWholeFile(std::vector<unsigned char>* out, std::string* err, const std::string& path,
                     void* user) {
  const auto* st = static_cast<const FsState*>(user);
  auto fail = [&](const std::string& why) {
    if (err) *err += "'" + path + "' " + why + "\n";
    return false;
  };
  if (!st->allow) return fail("is an external file (not read when loading from memory)");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return fail("is not a regular file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return fail("cannot be read");
  if (size > st->max_bytes) return fail("is larger than " + std::to_string(st->max_bytes) + " bytes");
  std::ifstream f(path, std::ios::binary);
  if (!f) return fail("cannot be opened");
  out->resize(size_t(size));
  if (size > 0) f.read(reinterpret_cast<char*>(out->data()), std::streamsize(size));
  if (size_t(f.gcount()) != size_t(size)) return fail("cannot be read");
  return true;
}

bool FsWriteWholeFile(std::string* err, const std::string&, const std::vector<unsigned char>&,
                      void*) {
  if (err) *err += "writing is not supported\n";
  return false;
}

uint32_t ReadLe32(const unsigned char* p) {
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}

// The GLB container checked before tinygltf sees it (its own check lets a BIN chunk end
// up to 8 bytes past the data): header, a JSON chunk, an optional BIN chunk, all inside
// the bytes and inside the header's length.
void Loader::CheckGlbLayout(const unsigned char* b, size_t n) const {
  if (n < 20) Fail("truncated glTF binary (" + std::to_string(n) + " bytes, the header alone is 20)");
  const uint32_t version = ReadLe32(b + 4), length = ReadLe32(b + 8);
  if (version != 2) Fail("glTF binary version " + std::to_string(version) + " (only 2 is supported)");
  if (length > n)
    Fail("truncated glTF binary (the header says " + std::to_string(length) + " bytes, the file has " +
         std::to_string(n) + ")");
  const uint64_t json_len = ReadLe32(b + 12);
  if (ReadLe32(b + 16) != 0x4E4F534Au) Fail("glTF binary without a JSON chunk first");
  if (json_len == 0 || 20 + json_len > length)
    Fail("truncated glTF binary (the JSON chunk of " + std::to_string(json_len) +
         " bytes does not fit in " + std::to_string(length) + ")");
  const uint64_t at = 20 + json_len;  // where tinygltf reads the BIN chunk's header
  if (at + 8 <= length) {
    const uint64_t bin_len = ReadLe32(b + at);
    if (at + 8 + bin_len > length)
      Fail("truncated glTF binary (the BIN chunk of " + std::to_string(bin_len) +
           " bytes does not fit in " + std::to_string(length) + ")");
  }
}

void Loader::ParseBytes(const unsigned char* data, size_t size, const std::string& base_dir,
                        bool allow_files) {
  if (size > limits_.max_file_bytes)
    Fail("is " + std::to_string(size) + " bytes (over the " + std::to_string(limits_.max_file_bytes) +
         " byte limit)");
  const bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
  if (binary) CheckGlbLayout(data, size);
  if (!binary && size == 0) Fail("is empty");

  tinygltf::TinyGLTF parser;
  FsState fs_state;
  fs_state.allow = allow_files;
  fs_state.max_bytes = limits_.max_file_bytes;
  tinygltf::FsCallbacks fs{&FsFileExists, &FsExpand, &FsReadWholeFile, &FsWriteWholeFile,
                           &fs_state};
  parser.SetFsCallbacks(fs);
  image_state_.model = &model_;
  image_state_.max_size = limits_.max_texture_size;
  parser.SetImageLoader(&LoadImageCallback, &image_state_);
  std::string err, warn;
  const unsigned len = unsigned(size);
  bool ok = binary ? parser.LoadBinaryFromMemory(&model_, &err, &warn, data, len, base_dir)
                   : parser.LoadASCIIFromString(&model_, &err, &warn,
                                                reinterpret_cast<const char*>(data), len, base_dir);
  if (!ok) {
    std::string line = FirstLine(err);
    if (line.empty()) line = FirstLine(warn);
    if (line.empty()) line = "cannot parse the glTF file";
    Fail(line);
  }
}

void Loader::Parse() {
  std::error_code ec;
  if (!std::filesystem::exists(path_, ec)) Fail("cannot open (no such file)");
  if (!std::filesystem::is_regular_file(path_, ec)) Fail("cannot open (not a regular file)");
  const auto size = std::filesystem::file_size(path_, ec);
  if (ec) Fail("cannot open (" + ec.message() + ")");
  if (size > limits_.max_file_bytes)
    Fail("is " + std::to_string(size) + " bytes (over the " + std::to_string(limits_.max_file_bytes) +
         " byte limit)");
  std::ifstream f(path_, std::ios::binary);
  if (!f) Fail("cannot open");
  std::vector<unsigned char> bytes(static_cast<size_t>(size));
  if (size > 0) f.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(size));
  if (size_t(f.gcount()) != size_t(size)) Fail("cannot read");
  f.close();
  std::string base = std::filesystem::path(path_).parent_path().string();
  if (base.empty()) base = ".";
  ParseBytes(bytes.data(), bytes.size(), base, true);
}

// glTF 2.0, section 3.2: a file whose asset.version has another major version, or whose
// minVersion is above the version a loader reads, must not be loaded.
void Loader::CheckAssetVersion() const {
  auto parse = [](const std::string& v, int* major, int* minor) {
    char dot = 0, rest = 0;
    return std::sscanf(v.c_str(), "%d%c%d%c", major, &dot, minor, &rest) == 3 && dot == '.' && *major >= 0 &&
           *minor >= 0;
  };
  int major = 0, minor = 0;
  const std::string& version = model_.asset.version;
  if (!parse(version, &major, &minor)) Fail("asset.version \"" + version + "\" is not MAJOR.MINOR (glTF 2.0 is \"2.0\")");
  if (major != 2) Fail("is glTF " + version + " (only glTF 2.x is read)");
  const std::string& min_version = model_.asset.minVersion;
  if (!min_version.empty()) {
    if (!parse(min_version, &major, &minor))
      Fail("asset.minVersion \"" + min_version + "\" is not MAJOR.MINOR");
    if (major != 2 || minor > 0) Fail("requires glTF " + min_version + " (asset.minVersion; this reader reads 2.0)");
  }
}

void Loader::CheckExtensions() {
  for (const std::string& e : model_.extensionsRequired)
    if (!kSupportedExtensions.count(e) && !kMetadataExtensions.count(e))
      Fail("requires unsupported extension " + e);
  for (const std::string& e : model_.extensionsUsed) {
    if (kSupportedExtensions.count(e) || kMetadataExtensions.count(e)) continue;
    if (std::find(scene_.unsupported_extensions.begin(), scene_.unsupported_extensions.end(),
                  e) != scene_.unsupported_extensions.end())
      continue;
    scene_.unsupported_extensions.push_back(e);
    Warn("extension " + e + " is not supported; ignored");
  }
}

M4 LocalMatrix(const tinygltf::Node& n) {
  M4 m;
  if (n.matrix.size() == 16) {
    for (int i = 0; i < 16; ++i) m.m[i] = n.matrix[size_t(i)];
    return m;
  }
  double t[3] = {0, 0, 0}, s[3] = {1, 1, 1}, q[4] = {0, 0, 0, 1};
  if (n.translation.size() == 3)
    for (int i = 0; i < 3; ++i) t[i] = n.translation[size_t(i)];
  if (n.scale.size() == 3)
    for (int i = 0; i < 3; ++i) s[i] = n.scale[size_t(i)];
  if (n.rotation.size() == 4) {
    double l = 0;
    for (int i = 0; i < 4; ++i) {
      q[i] = n.rotation[size_t(i)];
      l += q[i] * q[i];
    }
    l = std::sqrt(l);
    if (l > 0)
      for (double& c : q) c /= l;
    else
      q[0] = q[1] = q[2] = 0, q[3] = 1;
  }
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double r[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
                          {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
                          {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)}};
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) m.at(row, col) = r[row][col] * s[col];
    m.at(row, 3) = t[row];
  }
  return m;
}

// Puts `node` on the walk's stack with its world transform (checks first).
void Loader::Enter(int node, const M4& parent) {
  if (node < 0 || size_t(node) >= model_.nodes.size())
    Fail("node " + std::to_string(node) + " does not exist");
  if (on_path_[size_t(node)]) Fail("node cycle through node " + std::to_string(node));
  if (++node_instances_ > limits_.max_node_instances)
    Fail("the node graph reaches more than " + LimitText(limits_.max_node_instances) +
         " node instances (absurd size)");
  const tinygltf::Node& n = model_.nodes[size_t(node)];
  M4 world = Mul(parent, LocalMatrix(n));
  for (double v : world.m)
    if (!std::isfinite(v)) Fail("node " + std::to_string(node) + " has a non-finite transform");
  if (n.mesh >= 0) {
    if (size_t(n.mesh) >= model_.meshes.size())
      Fail("node " + std::to_string(node) + " refers to mesh " + std::to_string(n.mesh) +
           " which does not exist");
    mesh_instances_.push_back({node, world});
  }
  if (n.camera >= 0) {
    if (size_t(n.camera) >= model_.cameras.size())
      Fail("node " + std::to_string(node) + " refers to camera " + std::to_string(n.camera) +
           " which does not exist");
    camera_instances_.push_back({node, world});
  }
  if (const tinygltf::Value* ext = FindExt(n.extensions, "KHR_lights_punctual")) {
    if (Member(ext, "light")) light_instances_.push_back({node, world});
  }
  on_path_[size_t(node)] = 1;
  walk_.push_back({node, world, 0});
}

void Loader::WalkNodes() {
  std::vector<int> roots;
  int scene_index = model_.defaultScene >= 0 ? model_.defaultScene : 0;
  if (!model_.scenes.empty()) {
    if (size_t(scene_index) >= model_.scenes.size())
      Fail("scene " + std::to_string(scene_index) + " does not exist");
    roots = model_.scenes[size_t(scene_index)].nodes;
  } else {
    // No scene: every node that no other node lists as a child.
    std::vector<char> is_child(model_.nodes.size(), 0);
    for (const auto& n : model_.nodes)
      for (int c : n.children)
        if (c >= 0 && size_t(c) < is_child.size()) is_child[size_t(c)] = 1;
    for (size_t i = 0; i < model_.nodes.size(); ++i)
      if (!is_child[i]) roots.push_back(int(i));
    if (!model_.nodes.empty()) Warn("no scene defined: using every root node");
  }
  // The node graph first, as a whole: every child exists and there is no cycle (also
  // among nodes the scene does not reach: still malformed). The post-order it leaves
  // gives each node's instance count, children first, so that a graph expanding to an
  // absurd number of instances is refused in time linear in its size, not walked.
  std::vector<char> color(model_.nodes.size(), 0);
  std::vector<std::pair<int, size_t>> stack;
  std::vector<int> post;
  for (size_t s = 0; s < model_.nodes.size(); ++s) {
    if (color[s]) continue;
    stack.push_back({int(s), 0});
    color[s] = 1;
    while (!stack.empty()) {
      auto& [n, i] = stack.back();
      const auto& ch = model_.nodes[size_t(n)].children;
      if (i < ch.size()) {
        int c = ch[i++];
        if (c < 0 || size_t(c) >= model_.nodes.size())
          Fail("node " + std::to_string(n) + " has child " + std::to_string(c) +
               " which does not exist");
        if (color[size_t(c)] == 1) Fail("node cycle through node " + std::to_string(c));
        if (color[size_t(c)] == 0) {
          color[size_t(c)] = 1;
          stack.push_back({c, 0});
        }
      } else {
        color[size_t(n)] = 2;
        post.push_back(n);
        stack.pop_back();
      }
    }
  }
  const size_t cap = limits_.max_node_instances + 1;  // counts saturate here
  std::vector<size_t> instances(model_.nodes.size(), 0);
  for (int n : post) {
    size_t c = 1;
    for (int child : model_.nodes[size_t(n)].children) c = std::min(cap, c + instances[size_t(child)]);
    instances[size_t(n)] = c;
  }
  size_t total = 0;
  for (int r : roots)
    if (r >= 0 && size_t(r) < instances.size()) total = std::min(cap, total + instances[size_t(r)]);
  if (total > limits_.max_node_instances)
    Fail("the node graph reaches more than " + LimitText(limits_.max_node_instances) +
         " node instances (absurd size)");
  // A node reached again through another parent is instanced again; only a path back
  // to a node that is still being visited (on the path from the root) is a cycle.
  on_path_.assign(model_.nodes.size(), 0);
  for (int r : roots) {
    Enter(r, M4{});
    while (!walk_.empty()) {
      Frame& top = walk_.back();
      const auto& children = model_.nodes[size_t(top.node)].children;
      if (top.next_child < children.size()) {
        const int child = children[top.next_child++];
        const M4 world = top.world;  // Enter may reallocate walk_
        Enter(child, world);
      } else {
        on_path_[size_t(top.node)] = 0;
        walk_.pop_back();
      }
    }
  }
}

// ---- textures ---------------------------------------------------------------------------

int Loader::TextureFor(int gltf_texture, bool srgb, const std::string& what) {
  if (gltf_texture < 0) return -1;
  if (size_t(gltf_texture) >= model_.textures.size())
    Fail(what + " refers to texture " + std::to_string(gltf_texture) + " which does not exist");
  const tinygltf::Texture& tex = model_.textures[size_t(gltf_texture)];
  const int image = tex.source;
  if (image < 0) {
    Warn("texture " + std::to_string(gltf_texture) +
         " has no PNG/JPEG source (only an extension's); " + what + " ignores it");
    return -1;
  }
  if (size_t(image) >= model_.images.size())
    Fail("texture " + std::to_string(gltf_texture) + " refers to image " +
         std::to_string(image) + " which does not exist");
  const tinygltf::Image& img = model_.images[size_t(image)];
  const std::string img_name =
      "image " + std::to_string(image) +
      (!img.uri.empty() && img.uri.rfind("data:", 0) != 0 ? " '" + img.uri + "'"
       : !img.name.empty()                                 ? " '" + img.name + "'"
                                                           : std::string());
  auto fail_it = image_state_.failures.find(image);
  if (fail_it != image_state_.failures.end()) Fail(img_name + " " + fail_it->second);
  if (img.image.empty() || img.width <= 0 || img.height <= 0)
    Fail(img_name + " is missing or cannot be read");
  if (img.width > limits_.max_texture_size || img.height > limits_.max_texture_size)
    Fail(img_name + " is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
         " (over the " + std::to_string(limits_.max_texture_size) + "x" +
         std::to_string(limits_.max_texture_size) + " limit)");

  int flags = srgb ? SL_TEXF_SRGB : 0;
  if (tex.sampler >= 0 && size_t(tex.sampler) < model_.samplers.size()) {
    const tinygltf::Sampler& s = model_.samplers[size_t(tex.sampler)];
    if (s.wrapS == TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE) flags |= SL_TEXF_CLAMP_U;
    if (s.wrapS == TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT) flags |= SL_TEXF_MIRROR_U;
    if (s.wrapT == TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE) flags |= SL_TEXF_CLAMP_V;
    if (s.wrapT == TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT) flags |= SL_TEXF_MIRROR_V;
    if (s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST) flags |= SL_TEXF_NEAREST;
  }
  auto key = std::make_pair(image, flags);
  auto found = texture_map_.find(key);
  if (found != texture_map_.end()) return found->second;

  auto off = image_offset_.find(image);
  size_t offset;
  if (off != image_offset_.end()) {
    offset = off->second;
  } else {
    const size_t texels = size_t(img.width) * size_t(img.height);
    offset = scene_.texels.size();
    if (offset + texels > size_t(std::numeric_limits<sl_int>::max()) ||
        offset + texels > limits_.max_texels)
      Fail("textures exceed " + LimitText(std::min(limits_.max_texels + 1, size_t(1) << 31)) +
           " texels in total");
    const int comp = img.component;
    const int bytes = img.bits == 16 ? 2 : img.bits == 32 ? 4 : 1;
    if (comp < 1 || comp > 4 || img.image.size() < texels * size_t(comp) * size_t(bytes))
      Fail(img_name + " has unexpected pixel data (" + std::to_string(comp) + " channels, " +
           std::to_string(img.bits) + " bits)");
    scene_.texels.resize(offset + texels);
    const unsigned char* p = img.image.data();
    auto chan = [&](size_t t, int c) -> uint32_t {
      const unsigned char* q = p + (t * size_t(comp) + size_t(c)) * size_t(bytes);
      if (bytes == 1) return q[0];
      if (bytes == 2) {
        uint16_t v;
        std::memcpy(&v, q, 2);
        return uint32_t((uint32_t(v) * 255u + 32767u) / 65535u);
      }
      float f;
      std::memcpy(&f, q, 4);
      return uint32_t(std::clamp(f, 0.0f, 1.0f) * 255.0f + 0.5f);
    };
    for (size_t t = 0; t < texels; ++t) {
      uint32_t r, g, b, a = 255;
      if (comp <= 2) {
        r = g = b = chan(t, 0);
        if (comp == 2) a = chan(t, 1);
      } else {
        r = chan(t, 0), g = chan(t, 1), b = chan(t, 2);
        if (comp == 4) a = chan(t, 3);
      }
      scene_.texels[offset + t] = r | (g << 8) | (b << 16) | (a << 24);
    }
    image_offset_[image] = offset;
  }
  TextureInfo ti;
  ti.offset = sl_int(offset);
  ti.width = img.width;
  ti.height = img.height;
  ti.flags = flags;
  scene_.textures.push_back(ti);
  int index = int(scene_.textures.size()) - 1;
  texture_map_[key] = index;
  return index;
}

double Loader::EmissiveTextureMean(int texture) {
  auto it = texture_mean_.find(texture);
  if (it != texture_mean_.end()) return it->second;
  const TextureInfo& ti = scene_.textures[size_t(texture)];
  double lut[256];
  for (int i = 0; i < 256; ++i)
    lut[i] = (ti.flags & SL_TEXF_SRGB) ? SrgbToLinear(i / 255.0) : i / 255.0;
  const size_t n = size_t(ti.width) * size_t(ti.height);
  double sum = 0;
  for (size_t t = 0; t < n; ++t) {
    uint32_t v = scene_.texels[size_t(ti.offset) + t];
    sum += Luminance(lut[v & 255], lut[(v >> 8) & 255], lut[(v >> 16) & 255]);
  }
  double mean = n ? sum / double(n) : 0;
  texture_mean_[texture] = mean;
  return mean;
}

void Loader::SetTexRef(const TexInfoView& info, int slot, bool srgb, Material& dst,
                       const std::string& what) {
  TextureRef& ref = dst.tex[slot];
  ref.texture = TextureFor(info.index, srgb, what);
  ref.texcoord = info.texcoord;
  ref.scale = float(info.scale);
  if (!std::isfinite(ref.scale)) {
    ++clamped_;
    ref.scale = 1;
  }
  ref.rotation = 0;
  ref.offset[0] = ref.offset[1] = 0;
  ref.uv_scale[0] = ref.uv_scale[1] = 1;
  const tinygltf::Value* tt = nullptr;
  if (info.extensions) tt = FindExt(*info.extensions, "KHR_texture_transform");
  if (!tt && info.json) {
    const tinygltf::Value* exts = Member(info.json, "extensions");
    tt = Member(exts, "KHR_texture_transform");
  }
  if (tt && tt->IsObject()) {
    double off[2] = {0, 0}, sc[2] = {1, 1};
    NumberArray(tt, "offset", off, 2);
    NumberArray(tt, "scale", sc, 2);
    double rot = Number(tt, "rotation", 0);
    const double def[5] = {0, 0, 1, 1, 0};
    double* vals[5] = {&off[0], &off[1], &sc[0], &sc[1], &rot};
    for (int k = 0; k < 5; ++k)
      if (!std::isfinite(float(*vals[k]))) {
        ++clamped_;
        *vals[k] = def[k];
      }
    ref.offset[0] = float(off[0]);
    ref.offset[1] = float(off[1]);
    ref.uv_scale[0] = float(sc[0]);
    ref.uv_scale[1] = float(sc[1]);
    ref.rotation = float(rot);
    if (Member(tt, "texCoord")) ref.texcoord = ToIndex(Number(tt, "texCoord", ref.texcoord));
  }
  if (ref.texture >= 0 && (ref.texcoord < 0 || ref.texcoord > 1)) {
    Warn(what + " uses TEXCOORD_" + std::to_string(ref.texcoord) +
         "; only TEXCOORD_0 and _1 are supported, using TEXCOORD_0");
    ref.texcoord = 0;
  }
  if (ref.texture < 0) ref.texcoord = 0;
}

// ---- materials ------------------------------------------------------------------------

Material DefaultMaterial() {
  Material m{};
  m.base_color = {1, 1, 1, 1};
  m.emission = {0, 0, 0, 0};
  m.specular = {1, 1, 1, 1};
  m.sigma_a = {0, 0, 0, 0};
  m.metallic = 0;
  m.roughness = 1;
  m.ior = 1.5f;
  m.transmission = 0;
  m.clearcoat = 0;
  m.clearcoat_roughness = 0;
  m.alpha_cutoff = 0.5f;
  m.flags = 0;
  for (auto& t : m.tex) {
    t.texture = -1;
    t.texcoord = 0;
    t.scale = 1;
    t.rotation = 0;
    t.offset[0] = t.offset[1] = 0;
    t.uv_scale[0] = t.uv_scale[1] = 1;
  }
  return m;
}

// Clamps v into [lo, hi] (NaN -> lo), counting a change.
float Clamp(double v, double lo, double hi, int& clamped) {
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

void Loader::ConvertMaterial(const tinygltf::Material& src, Material& m, int& clamped) {
  m = DefaultMaterial();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const auto& pbr = src.pbrMetallicRoughness;
  double bc[4] = {1, 1, 1, 1};
  for (size_t i = 0; i < 4 && i < pbr.baseColorFactor.size(); ++i) bc[i] = pbr.baseColorFactor[i];
  m.base_color = {Clamp(bc[0], 0, 1, clamped), Clamp(bc[1], 0, 1, clamped),
                  Clamp(bc[2], 0, 1, clamped), Clamp(bc[3], 0, 1, clamped)};
  m.metallic = Clamp(pbr.metallicFactor, 0, 1, clamped);
  m.roughness = Clamp(pbr.roughnessFactor, 0, 1, clamped);

  double strength = 1;
  if (const auto* es = FindExt(src.extensions, "KHR_materials_emissive_strength"))
    strength = Clamp(Number(es, "emissiveStrength", 1), 0, kMaxRadiance, clamped);
  double ef[3] = {0, 0, 0};
  for (size_t i = 0; i < 3 && i < src.emissiveFactor.size(); ++i) ef[i] = src.emissiveFactor[i];
  float e[3];
  for (int k = 0; k < 3; ++k)
    e[k] = Clamp(double(Clamp(ef[k], 0, kMaxRadiance, clamped)) * strength, 0, kMaxRadiance,
                 clamped);
  m.emission = {e[0], e[1], e[2], 0};

  if (const auto* sp = FindExt(src.extensions, "KHR_materials_specular")) {
    double sc[3] = {1, 1, 1};
    NumberArray(sp, "specularColorFactor", sc, 3);
    m.specular = {Clamp(sc[0], 0, kMaxRadiance, clamped), Clamp(sc[1], 0, kMaxRadiance, clamped),
                  Clamp(sc[2], 0, kMaxRadiance, clamped),
                  Clamp(Number(sp, "specularFactor", 1), 0, 1, clamped)};
  }
  if (const auto* io = FindExt(src.extensions, "KHR_materials_ior")) {
    double ior = Number(io, "ior", 1.5);
    m.ior = Clamp(ior, 1, 5, clamped);
  }
  const tinygltf::Value* tr = FindExt(src.extensions, "KHR_materials_transmission");
  if (tr) m.transmission = Clamp(Number(tr, "transmissionFactor", 0), 0, 1, clamped);
  const tinygltf::Value* cc = FindExt(src.extensions, "KHR_materials_clearcoat");
  if (cc) {
    m.clearcoat = Clamp(Number(cc, "clearcoatFactor", 0), 0, 1, clamped);
    m.clearcoat_roughness = Clamp(Number(cc, "clearcoatRoughnessFactor", 0), 0, 1, clamped);
  }
  bool has_volume = false;
  if (const auto* vol = FindExt(src.extensions, "KHR_materials_volume")) {
    double thickness = Number(vol, "thicknessFactor", 0);
    has_volume = thickness > 0;
    double dist = Number(vol, "attenuationDistance", kInf);
    if (!(dist > 0)) {  // invalid (0, negative, NaN): the default, no absorption
      ++clamped;
      dist = kInf;
    }
    double ac[3] = {1, 1, 1};
    NumberArray(vol, "attenuationColor", ac, 3);
    float sig[3];
    for (int k = 0; k < 3; ++k) {
      double c = Clamp(ac[k], 0, 1, clamped);
      double sigma = 0;
      if (std::isinf(dist) || c >= 1)
        sigma = 0;
      else if (c <= 0)
        sigma = 1e4 / dist;
      else
        sigma = -std::log(c) / dist;
      sig[k] = Clamp(sigma, 0, 1e30, clamped);  // a distance of 1e-300 is not a number to trace
    }
    m.sigma_a = {sig[0], sig[1], sig[2], 0};
  }
  if (src.alphaMode == "MASK") {
    m.flags |= SL_MAT_ALPHA_MASK;
    m.alpha_cutoff = Clamp(src.alphaCutoff, 0, 1e30, clamped);
  } else {
    m.alpha_cutoff = float(src.alphaCutoff >= 0 && src.alphaCutoff <= 1 ? src.alphaCutoff : 0.5);
  }
  if (src.doubleSided) m.flags |= SL_MAT_DOUBLE_SIDED;
  const bool thin = m.transmission > 0 && !has_volume;
  if (thin) m.flags |= SL_MAT_THIN_WALLED;
  if (has_volume && !thin && (m.sigma_a.x > 0 || m.sigma_a.y > 0 || m.sigma_a.z > 0))
    m.flags |= SL_MAT_VOLUME;

  const std::string what = "material '" + src.name + "'";
  SetTexRef(ViewOf(pbr.baseColorTexture), SL_TEX_BASE_COLOR, true, m, what);
  SetTexRef(ViewOf(pbr.metallicRoughnessTexture), SL_TEX_METALLIC_ROUGHNESS, false, m, what);
  SetTexRef(ViewOf(src.normalTexture), SL_TEX_NORMAL, false, m, what);
  SetTexRef(ViewOf(src.emissiveTexture), SL_TEX_EMISSIVE, true, m, what);
  SetTexRef(ViewOf(tr, "transmissionTexture"), SL_TEX_TRANSMISSION, false, m, what);
  SetTexRef(ViewOf(cc, "clearcoatTexture"), SL_TEX_CLEARCOAT, false, m, what);
  SetTexRef(ViewOf(cc, "clearcoatRoughnessTexture"), SL_TEX_CLEARCOAT_ROUGHNESS, false, m, what);
}

void Loader::ConvertMaterials() {
  int& clamped = clamped_;  // SetTexRef counts texture transforms into it too
  int blend = 0;
  scene_.materials.resize(model_.materials.size());
  scene_.material_names.resize(model_.materials.size());
  for (size_t i = 0; i < model_.materials.size(); ++i) {
    const tinygltf::Material& src = model_.materials[i];
    ConvertMaterial(src, scene_.materials[i], clamped);
    scene_.material_names[i] = src.name.empty() ? "material" + std::to_string(i) : src.name;
    if (src.alphaMode == "BLEND") ++blend;
  }
  if (clamped)
    Warn("clamped " + std::to_string(clamped) +
         " out-of-range material values (negative, NaN or huge colours, factors outside "
         "[0,1], ior outside [1,5], invalid attenuation or texture transforms)");
  if (blend)
    Warn(std::to_string(blend) + " material(s) use alphaMode BLEND: treated as opaque");
}

// ---- accessors ------------------------------------------------------------------------

const unsigned char* Loader::AccessorBytes(int acc_index, size_t* stride, size_t* elem_size,
                                           const tinygltf::Accessor** acc_out) {
  if (acc_index < 0 || size_t(acc_index) >= model_.accessors.size())
    Fail("accessor " + std::to_string(acc_index) + " does not exist");
  const tinygltf::Accessor& acc = model_.accessors[size_t(acc_index)];
  *acc_out = &acc;
  const std::string name = "accessor " + std::to_string(acc_index);
  if (acc.sparse.isSparse) Fail(name + " is sparse (sparse accessors are not supported)");
  if (acc.count > limits_.max_accessor_count)
    Fail(name + " has count " + std::to_string(acc.count) + " (over the " +
         LimitText(limits_.max_accessor_count) + " limit)");
  const int csize = tinygltf::GetComponentSizeInBytes(uint32_t(acc.componentType));
  const int ncomp = tinygltf::GetNumComponentsInType(uint32_t(acc.type));
  if (csize <= 0 || ncomp <= 0) Fail(name + " has an invalid component type or type");
  *elem_size = size_t(csize) * size_t(ncomp);
  if (acc.bufferView < 0) {
    *stride = *elem_size;
    return nullptr;  // all zeros
  }
  if (size_t(acc.bufferView) >= model_.bufferViews.size())
    Fail(name + " refers to buffer view " + std::to_string(acc.bufferView) +
         " which does not exist");
  const tinygltf::BufferView& bv = model_.bufferViews[size_t(acc.bufferView)];
  const std::string bvname = "buffer view " + std::to_string(acc.bufferView);
  if (bv.buffer < 0 || size_t(bv.buffer) >= model_.buffers.size())
    Fail(bvname + " refers to buffer " + std::to_string(bv.buffer) + " which does not exist");
  const tinygltf::Buffer& buf = model_.buffers[size_t(bv.buffer)];
  // Compared without sums that could wrap around.
  const size_t have = buf.data.size();
  if (bv.byteOffset > have || bv.byteLength > have - bv.byteOffset)
    Fail(bvname + " reads past the end of buffer " + std::to_string(bv.buffer) + " (" +
         std::to_string(have) + " bytes)");
  *stride = bv.byteStride ? bv.byteStride : *elem_size;
  if (*stride < *elem_size)
    Fail(bvname + " has byteStride " + std::to_string(bv.byteStride) + " smaller than " + name +
         "'s element size " + std::to_string(*elem_size));
  if (acc.count > 0) {
    const size_t len = bv.byteLength;
    const bool fits = acc.byteOffset <= len && *elem_size <= len - acc.byteOffset &&
                      (acc.count - 1) <= (len - acc.byteOffset - *elem_size) / *stride;
    if (!fits) Fail(name + " reads past the end of " + bvname);
  }
  return buf.data.data() + bv.byteOffset + acc.byteOffset;
}

double ReadComponent(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      int8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? p[0] / 255.0 : p[0];
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return normalized ? v / 4294967295.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_DOUBLE: {
      double d;
      std::memcpy(&d, p, 8);
      return d;
    }
    default:
      return 0;
  }
}

void Loader::ReadFloats(int acc_index, int comps, std::vector<double>& out, const char* what,
                        int mesh) {
  size_t stride, elem;
  const tinygltf::Accessor* acc;
  const unsigned char* base = AccessorBytes(acc_index, &stride, &elem, &acc);
  const int ncomp = tinygltf::GetNumComponentsInType(uint32_t(acc->type));
  if (ncomp != comps)
    Fail(std::string(what) + " accessor " + std::to_string(acc_index) + " in " +
         MeshName(mesh) + " has " + std::to_string(ncomp) + " components, expected " +
         std::to_string(comps));
  const int csize = tinygltf::GetComponentSizeInBytes(uint32_t(acc->componentType));
  out.assign(acc->count * size_t(comps), 0.0);
  if (!base) return;
  for (size_t i = 0; i < acc->count; ++i)
    for (int c = 0; c < comps; ++c)
      out[i * size_t(comps) + size_t(c)] =
          ReadComponent(base + i * stride + size_t(c) * size_t(csize), acc->componentType,
                        acc->normalized);
}

void Loader::ReadIndices(int acc_index, std::vector<uint32_t>& out, int mesh) {
  size_t stride, elem;
  const tinygltf::Accessor* acc;
  const unsigned char* base = AccessorBytes(acc_index, &stride, &elem, &acc);
  const int t = acc->componentType;
  if (acc->type != TINYGLTF_TYPE_SCALAR ||
      (t != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && t != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
       t != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
    Fail("index accessor " + std::to_string(acc_index) + " in " + MeshName(mesh) +
         " is not a scalar of unsigned byte, short or int");
  out.assign(acc->count, 0);
  if (!base) return;
  for (size_t i = 0; i < acc->count; ++i)
    out[i] = uint32_t(ReadComponent(base + i * stride, t, false));
}

// ---- geometry -------------------------------------------------------------------------

void Loader::AddPrimitive(const Instance& inst, int mesh, int prim_index) {
  const tinygltf::Mesh& m = model_.meshes[size_t(mesh)];
  const tinygltf::Primitive& prim = m.primitives[size_t(prim_index)];
  int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
  if (mode == TINYGLTF_MODE_POINTS || mode == TINYGLTF_MODE_LINE ||
      mode == TINYGLTF_MODE_LINE_LOOP || mode == TINYGLTF_MODE_LINE_STRIP) {
    ++points_lines_skipped_;
    return;
  }
  if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
      mode != TINYGLTF_MODE_TRIANGLE_FAN)
    Fail("primitive " + std::to_string(prim_index) + " of " + MeshName(mesh) +
         " has invalid mode " + std::to_string(mode));

  auto attr = [&](const char* name) {
    auto it = prim.attributes.find(name);
    return it == prim.attributes.end() ? -1 : it->second;
  };
  const int pos_acc = attr("POSITION");
  if (pos_acc < 0)
    Fail("primitive " + std::to_string(prim_index) + " of " + MeshName(mesh) +
         " has no POSITION");
  // Absurd sizes are refused before anything that large is read (instancing multiplies
  // what one accessor holds).
  auto acc_count = [&](int a) -> size_t {
    if (a < 0 || size_t(a) >= model_.accessors.size()) return 0;
    const size_t c = model_.accessors[size_t(a)].count;
    return c > limits_.max_accessor_count ? 0 : c;  // AccessorBytes says why
  };
  {
    const size_t nv_est = acc_count(pos_acc);
    if (nv_est > limits_.max_vertices || scene_.vertices.size() > limits_.max_vertices - nv_est)
      Fail("more than " + LimitText(limits_.max_vertices) + " vertices in total (absurd size)");
    const size_t n_est = prim.indices >= 0 ? acc_count(prim.indices) : nv_est;
    const size_t t_est = mode == TINYGLTF_MODE_TRIANGLES ? n_est / 3 : n_est > 2 ? n_est - 2 : 0;
    if (t_est > limits_.max_triangles || raw_.size() > limits_.max_triangles - t_est)
      Fail("more than " + LimitText(limits_.max_triangles) + " triangles in total (absurd size)");
  }
  std::vector<double> pos, nrm, tan, uv0, uv1;
  ReadFloats(pos_acc, 3, pos, "POSITION", mesh);
  const size_t nv = pos.size() / 3;
  auto read_opt = [&](const char* name, int comps, std::vector<double>& out) {
    int a = attr(name);
    if (a < 0) return false;
    ReadFloats(a, comps, out, name, mesh);
    if (out.size() / size_t(comps) != nv)
      Fail(std::string(name) + " of " + MeshName(mesh) + " has " +
           std::to_string(out.size() / size_t(comps)) + " elements but POSITION has " +
           std::to_string(nv));
    return true;
  };
  const bool has_n = read_opt("NORMAL", 3, nrm);
  bool has_t = read_opt("TANGENT", 4, tan);
  const bool has_uv0 = read_opt("TEXCOORD_0", 2, uv0);
  const bool has_uv1 = read_opt("TEXCOORD_1", 2, uv1);

  int material = prim.material;
  if (material >= 0 && size_t(material) >= model_.materials.size())
    Fail("primitive " + std::to_string(prim_index) + " of " + MeshName(mesh) +
         " refers to material " + std::to_string(material) + " which does not exist");
  if (material < 0) {
    if (!has_default_material_) {
      has_default_material_ = true;
      default_material_ = int(scene_.materials.size());
      scene_.materials.push_back(DefaultMaterial());
      scene_.material_names.push_back("default");
    }
    material = default_material_;
  }

  // Index list -> triangles (local vertex ids).
  std::vector<uint32_t> idx;
  if (prim.indices >= 0) {
    ReadIndices(prim.indices, idx, mesh);
    for (uint32_t i : idx)
      if (size_t(i) >= nv)
        Fail("index " + std::to_string(i) + " past vertex count " + std::to_string(nv) +
             " in " + MeshName(mesh));
  } else {
    idx.resize(nv);
    for (size_t i = 0; i < nv; ++i) idx[i] = uint32_t(i);
  }
  std::vector<uint32_t> tris;
  const size_t n = idx.size();
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    tris.assign(idx.begin(), idx.begin() + long(n - n % 3));
  } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
    for (size_t i = 0; i + 2 < n; ++i) {
      tris.push_back(idx[i]);
      tris.push_back(idx[i + 1 + (i % 2)]);
      tris.push_back(idx[i + 2 - (i % 2)]);
    }
  } else {
    for (size_t i = 1; i + 1 < n; ++i) {
      tris.push_back(idx[i]);
      tris.push_back(idx[i + 1]);
      tris.push_back(idx[0]);
    }
  }
  const bool mirrored = Det3(inst.world) < 0;
  if (mirrored)
    for (size_t t = 0; t + 2 < tris.size(); t += 3) std::swap(tris[t + 1], tris[t + 2]);

  // World-space vertex attributes.
  const N3 nm = NormalMatrix(inst.world);
  std::vector<V3> wp(nv), wn(nv);
  const size_t vbase = scene_.vertices.size();
  if (vbase + nv > size_t(std::numeric_limits<sl_int>::max()))
    Fail("more than 2^31 vertices in total");
  scene_.vertices.resize(vbase + nv);
  for (size_t i = 0; i < nv; ++i) {
    wp[i] = TransformPoint(inst.world, {pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]});
    Vertex& v = scene_.vertices[vbase + i];
    v = Vertex{};
    if (has_n) {
      const V3 local{nrm[3 * i], nrm[3 * i + 1], nrm[3 * i + 2]};
      const double len = Length(local);
      if (std::isfinite(len) && len >= 1e-6 && std::fabs(len - 1) > 1e-3) ++nonunit_normals_;
      wn[i] = Normalize(Apply(nm, local));
      v.normal = {float(wn[i].x), float(wn[i].y), float(wn[i].z), 0};
    }
    if (has_t) {
      V3 t = Normalize(TransformVector(inst.world, {tan[4 * i], tan[4 * i + 1], tan[4 * i + 2]}));
      double w = tan[4 * i + 3] < 0 ? -1 : 1;
      if (mirrored) w = -w;
      v.tangent = {float(t.x), float(t.y), float(t.z), float(w)};
    }
    double uv[4] = {has_uv0 ? uv0[2 * i] : 0, has_uv0 ? uv0[2 * i + 1] : 0,
                    has_uv1 ? uv1[2 * i] : 0, has_uv1 ? uv1[2 * i + 1] : 0};
    for (double& c : uv)
      if (!std::isfinite(float(c))) {
        ++bad_uvs_;
        c = 0;
      }
    v.uv = {float(uv[0]), float(uv[1]), float(uv[2]), float(uv[3])};
  }

  // Tangents from UV derivatives where a normal map needs them.
  const Material& mat = scene_.materials[size_t(material)];
  const TextureRef& nref = mat.tex[SL_TEX_NORMAL];
  const bool nuv = nref.texcoord == 1 ? has_uv1 : has_uv0;
  if (nref.texture >= 0 && !has_t && nuv) {
    const std::vector<double>& uv = nref.texcoord == 1 ? uv1 : uv0;
    std::vector<V3> ts(nv), bs(nv), fn(nv);
    for (size_t t = 0; t + 2 < tris.size(); t += 3) {
      const uint32_t a = tris[t], b = tris[t + 1], c = tris[t + 2];
      V3 dp1 = wp[b] - wp[a], dp2 = wp[c] - wp[a];
      V3 face = Cross(dp1, dp2);
      if (!Finite(face)) continue;
      double du1 = uv[2 * b] - uv[2 * a], dv1 = uv[2 * b + 1] - uv[2 * a + 1];
      double du2 = uv[2 * c] - uv[2 * a], dv2 = uv[2 * c + 1] - uv[2 * a + 1];
      for (uint32_t k : {a, b, c}) fn[k] = fn[k] + face;
      double r = du1 * dv2 - du2 * dv1;
      if (!(std::fabs(r) > 1e-20) || !std::isfinite(r)) continue;
      V3 tt = (dp1 * dv2 - dp2 * dv1) * (1.0 / r);
      V3 bb = (dp2 * du1 - dp1 * du2) * (1.0 / r);
      if (!Finite(tt) || !Finite(bb)) continue;
      for (uint32_t k : {a, b, c}) {
        ts[k] = ts[k] + tt;
        bs[k] = bs[k] + bb;
      }
    }
    for (size_t i = 0; i < nv; ++i) {
      V3 nn = has_n ? wn[i] : Normalize(fn[i]);
      if (Length(nn) == 0) nn = Normalize(fn[i]);
      V3 t = Normalize(ts[i] - nn * Dot(nn, ts[i]));
      if (Length(t) == 0) {
        // No usable UV gradient: any direction perpendicular to the normal.
        V3 axis = std::fabs(nn.x) < 0.9 ? V3{1, 0, 0} : V3{0, 1, 0};
        t = Normalize(axis - nn * Dot(nn, axis));
        if (Length(t) == 0) t = {1, 0, 0};
      }
      double w = Dot(Cross(nn, t), bs[i]) < 0 ? -1 : 1;
      scene_.vertices[vbase + i].tangent = {float(t.x), float(t.y), float(t.z), float(w)};
    }
    has_t = true;
    ++generated_tangent_prims_;
  } else if (has_t) {
    for (size_t i = 0; i < nv; ++i) {
      sl_float4& tg = scene_.vertices[vbase + i].tangent;
      if (tg.x == 0 && tg.y == 0 && tg.z == 0) {
        ++bad_tangents_;
        V3 nn = wn[i];
        V3 axis = std::fabs(nn.x) < 0.9 ? V3{1, 0, 0} : V3{0, 1, 0};
        V3 t = Normalize(axis - nn * Dot(nn, axis));
        if (Length(t) == 0) t = {1, 0, 0};
        tg = {float(t.x), float(t.y), float(t.z), tg.w};
      }
    }
  }

  const int object = int(scene_.objects.size());
  ObjectInfo obj;
  const tinygltf::Node& node = model_.nodes[size_t(inst.node)];
  obj.name = !node.name.empty() ? node.name
             : !m.name.empty()  ? m.name
                                : "node" + std::to_string(inst.node);
  obj.mesh = m.name;
  obj.material = material;
  scene_.objects.push_back(obj);

  int flags = (has_n ? SL_TRI_HAS_NORMALS : 0) | (has_t ? SL_TRI_HAS_TANGENTS : 0) |
              (has_uv0 ? SL_TRI_HAS_UV0 : 0) | (has_uv1 ? SL_TRI_HAS_UV1 : 0);
  for (size_t t = 0; t + 2 < tris.size(); t += 3) {
    RawTri r;
    for (int k = 0; k < 3; ++k) {
      r.p[k] = wp[tris[t + size_t(k)]];
      r.v[k] = int(vbase + tris[t + size_t(k)]);
    }
    r.material = material;
    r.object = object;
    r.flags = flags;
    raw_.push_back(r);
  }
  if (raw_.size() > size_t(std::numeric_limits<sl_int>::max()))
    Fail("more than 2^31 triangles");
  if (raw_.size() > limits_.max_triangles)
    Fail("more than " + LimitText(limits_.max_triangles) + " triangles in total (absurd size)");
}

void Loader::BuildTriangles() {
  // Pass 1: drop triangles with non-finite vertices; bounds of the rest.
  size_t nonfinite = 0;
  std::vector<RawTri> kept;
  kept.reserve(raw_.size());
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  auto grow = [](double* lo, double* hi, V3 p) {
    lo[0] = std::min(lo[0], p.x), lo[1] = std::min(lo[1], p.y), lo[2] = std::min(lo[2], p.z);
    hi[0] = std::max(hi[0], p.x), hi[1] = std::max(hi[1], p.y), hi[2] = std::max(hi[2], p.z);
  };
  for (const RawTri& r : raw_) {
    bool ok = true;
    for (const V3& p : r.p) {
      V3 pf{float(p.x), float(p.y), float(p.z)};
      ok = ok && Finite(pf) && std::fabs(p.x) <= kMaxCoordinate &&
           std::fabs(p.y) <= kMaxCoordinate && std::fabs(p.z) <= kMaxCoordinate;
    }
    if (!ok) {
      ++nonfinite;
      continue;
    }
    for (const V3& p : r.p) grow(lo, hi, p);
    kept.push_back(r);
  }
  raw_.clear();
  raw_.shrink_to_fit();
  if (nonfinite)
    Warn("dropped " + std::to_string(nonfinite) +
         " triangle(s) with NaN or infinite vertices (or coordinates beyond 1e18)");

  // Pass 2: drop degenerate triangles, each relative to its own coordinates: an area
  // below (1e-7 m)^2, m its largest coordinate, is below float resolution where it is
  // (relative to the scene's bounds, a few stray far vertices dropped real geometry).
  size_t degenerate = 0, degenerate_emitters = 0;
  const size_t candidates = kept.size();
  lo[0] = lo[1] = lo[2] = 1e300;
  hi[0] = hi[1] = hi[2] = -1e300;
  scene_.triangles.reserve(kept.size());
  scene_.triangle_info.reserve(kept.size());
  for (const RawTri& r : kept) {
    Triangle tri;
    tri.v0 = {float(r.p[0].x), float(r.p[0].y), float(r.p[0].z), 0};
    V3 v0{tri.v0.x, tri.v0.y, tri.v0.z};
    V3 v1{float(r.p[1].x), float(r.p[1].y), float(r.p[1].z)};
    V3 v2{float(r.p[2].x), float(r.p[2].y), float(r.p[2].z)};
    V3 e1 = v1 - v0, e2 = v2 - v0;
    tri.e1 = {float(e1.x), float(e1.y), float(e1.z), 0};
    tri.e2 = {float(e2.x), float(e2.y), float(e2.z), 0};
    V3 e1f{tri.e1.x, tri.e1.y, tri.e1.z}, e2f{tri.e2.x, tri.e2.y, tri.e2.z};
    double m = 0;
    for (const V3& p : {v0, v1, v2}) m = std::max({m, std::fabs(p.x), std::fabs(p.y), std::fabs(p.z)});
    const double min_area = std::max(1e-14 * m * m, 1e-35);
    const double area = 0.5 * Length(Cross(e1f, e2f));
    if (!(area > min_area) || !std::isfinite(float(area))) {
      ++degenerate;
      const sl_float4& e = scene_.materials[size_t(r.material)].emission;
      if (Luminance(e.x, e.y, e.z) > 0) ++degenerate_emitters;
      continue;
    }
    grow(lo, hi, v0), grow(lo, hi, v1), grow(lo, hi, v2);
    TriangleInfo info;
    for (int k = 0; k < 3; ++k) info.v[k] = r.v[k];
    info.material = r.material;
    info.object = r.object;
    info.light = -1;
    info.flags = r.flags;
    info.area = float(area);
    scene_.triangles.push_back(tri);
    scene_.triangle_info.push_back(info);
  }
  if (degenerate) {
    char share[32];
    std::snprintf(share, sizeof share, "%.3g %%", 100.0 * double(degenerate) / double(std::max<size_t>(candidates, 1)));
    Warn("dropped " + std::to_string(degenerate) + " degenerate (zero-area) triangle(s)" +
         (degenerate_emitters ? ", " + std::to_string(degenerate_emitters) + " of them emissive" : std::string()) +
         " (" + share + " of the triangles)");
  }
  if (scene_.triangles.empty()) Fail("no triangles");
  for (int k = 0; k < 3; ++k) {
    scene_.bounds_min[k] = float(lo[k]);
    scene_.bounds_max[k] = float(hi[k]);
  }

  // Zero or NaN vertex normals: the area-weighted geometric normal of the triangles
  // that use the vertex.
  std::vector<char> bad(scene_.vertices.size(), 0);
  std::vector<V3> acc;
  size_t nbad = 0;
  for (size_t t = 0; t < scene_.triangles.size(); ++t) {
    const TriangleInfo& info = scene_.triangle_info[t];
    if (!(info.flags & SL_TRI_HAS_NORMALS)) continue;
    for (int k = 0; k < 3; ++k) {
      const sl_float4& n = scene_.vertices[size_t(info.v[k])].normal;
      V3 nn{n.x, n.y, n.z};
      if (!Finite(nn) || Length(nn) < 1e-6) {
        if (acc.empty()) acc.resize(scene_.vertices.size());
        if (!bad[size_t(info.v[k])]) ++nbad;
        bad[size_t(info.v[k])] = 1;
        const Triangle& tri = scene_.triangles[t];
        acc[size_t(info.v[k])] =
            acc[size_t(info.v[k])] +
            Cross({tri.e1.x, tri.e1.y, tri.e1.z}, {tri.e2.x, tri.e2.y, tri.e2.z});
      }
    }
  }
  if (nbad) {
    for (size_t i = 0; i < bad.size(); ++i) {
      if (!bad[i]) continue;
      V3 n = Normalize(acc[i]);
      if (Length(n) == 0) n = {0, 0, 1};
      scene_.vertices[i].normal = {float(n.x), float(n.y), float(n.z), 0};
    }
    Warn("replaced " + std::to_string(nbad) +
         " zero or NaN vertex normal(s) by the geometric normal");
  }
  if (bad_tangents_)
    Warn("replaced " + std::to_string(bad_tangents_) + " zero or NaN vertex tangent(s)");
  if (nonunit_normals_)
    Warn("normalised " + std::to_string(nonunit_normals_) +
         " vertex normal(s) that were not of unit length");
  if (bad_uvs_)
    Warn("replaced " + std::to_string(bad_uvs_) + " NaN or infinite texture coordinate(s) by 0");
}

// ---- lights -----------------------------------------------------------------------------

void Loader::BuildLights() {
  int black_textured = 0;
  for (size_t t = 0; t < scene_.triangles.size(); ++t) {
    TriangleInfo& info = scene_.triangle_info[t];
    const Material& m = scene_.materials[size_t(info.material)];
    double lum = Luminance(m.emission.x, m.emission.y, m.emission.z);
    if (!(lum > 0)) continue;
    double scale = 1;
    if (m.tex[SL_TEX_EMISSIVE].texture >= 0) {
      scale = EmissiveTextureMean(m.tex[SL_TEX_EMISSIVE].texture);
      if (!(scale > 0)) {
        ++black_textured;
        continue;
      }
    }
    Light l{};
    l.type = SL_LIGHT_TRIANGLE;
    l.triangle = sl_int(t);
    l.two_sided = (m.flags & SL_MAT_DOUBLE_SIDED) ? 1 : 0;
    l.radiance = {m.emission.x, m.emission.y, m.emission.z, 0};
    l.area = info.area;
    l.power = float(lum * info.area * kPi * (l.two_sided ? 2 : 1) * scale);
    info.light = sl_int(scene_.lights.size());
    scene_.lights.push_back(l);
  }
  if (black_textured)
    Warn(std::to_string(black_textured) +
         " emissive triangle(s) have an all-black emissive texture: not lights");

  for (const Instance& inst : light_instances_) {
    const tinygltf::Node& node = model_.nodes[size_t(inst.node)];
    const tinygltf::Value* ext = FindExt(node.extensions, "KHR_lights_punctual");
    int li = ToIndex(Number(ext, "light", -1));
    if (li < 0 || size_t(li) >= model_.lights.size())
      Fail("node " + std::to_string(inst.node) + " refers to light " + std::to_string(li) +
           " which does not exist");
    const tinygltf::Light& src = model_.lights[size_t(li)];
    double c[3] = {1, 1, 1};
    for (size_t k = 0; k < 3 && k < src.color.size(); ++k)
      c[k] = Clamp(src.color[k], 0, kMaxRadiance, light_clamped_);
    const double I = Clamp(src.intensity, 0, kMaxRadiance, light_clamped_);
    Light l{};
    l.triangle = -1;
    l.radiance = {Clamp(c[0] * I, 0, kMaxRadiance, light_clamped_),
                  Clamp(c[1] * I, 0, kMaxRadiance, light_clamped_),
                  Clamp(c[2] * I, 0, kMaxRadiance, light_clamped_), 0};
    V3 p = TransformPoint(inst.world, {0, 0, 0});
    V3 d = Normalize(TransformVector(inst.world, {0, 0, -1}));
    l.position = {float(p.x), float(p.y), float(p.z), 1};
    l.direction = {float(d.x), float(d.y), float(d.z), 0};
    if (src.type == "point") {
      l.type = SL_LIGHT_POINT;
    } else if (src.type == "spot") {
      l.type = SL_LIGHT_SPOT;
      // Clamp maps NaN to the lower end; 0 < outer <= pi/2, 0 <= inner <= outer.
      const double outer = Clamp(src.spot.outerConeAngle, 1e-6, kPi / 2, light_clamped_);
      const double inner = Clamp(src.spot.innerConeAngle, 0.0, outer, light_clamped_);
      l.cos_inner = float(std::cos(inner));
      l.cos_outer = float(std::cos(outer));
    } else if (src.type == "directional") {
      l.type = SL_LIGHT_DIRECTIONAL;
    } else {
      Fail("light " + std::to_string(li) + " has unknown type '" + src.type + "'");
    }
    if ((l.type != SL_LIGHT_POINT) && Length(d) == 0)
      Fail("light " + std::to_string(li) + " on node " + std::to_string(inst.node) +
           " has no direction (singular transform)");
    if (Luminance(l.radiance.x, l.radiance.y, l.radiance.z) <= 0) continue;
    scene_.lights.push_back(l);
  }
  if (light_clamped_)
    Warn("clamped " + std::to_string(light_clamped_) +
         " out-of-range light value(s) (negative, NaN or huge colours and intensities, spot "
         "cone angles outside 0 <= inner <= outer <= pi/2)");

  if (options_.env_white) {
    Light l{};
    l.type = SL_LIGHT_ENVIRONMENT;
    l.triangle = -1;
    l.radiance = {1, 1, 1, 0};
    scene_.lights.push_back(l);
  }
  if (scene_.lights.empty())
    Fail("no emitter (no emissive material and no KHR_lights_punctual light); pass --env-white "
         "to light it with a uniform white environment");
  FinalizeLights(scene_);
}

// ---- camera -----------------------------------------------------------------------------

void Loader::BuildCamera() {
  Camera& cam = scene_.camera;
  const int want = options_.camera;
  const int ncams = int(camera_instances_.size());
  if (want < 0 || (want >= ncams && !(ncams == 0 && want == 0)))
    Fail("camera " + std::to_string(want) + " requested but the scene has " +
         std::to_string(ncams) + " camera(s)");
  double aspect = 1, yfov = 40.0 * kPi / 180.0;
  bool use_default = ncams == 0;
  if (ncams > 0) {
    const Instance& inst = camera_instances_[size_t(want)];
    const int ci = model_.nodes[size_t(inst.node)].camera;
    const tinygltf::Camera& src = model_.cameras[size_t(ci)];
    if (src.type == "orthographic") {
      Warn("camera " + std::to_string(ci) +
           " is orthographic (not supported): framing the scene's bounds from +Z (yfov 40 deg)");
      use_default = true;
    } else {
      yfov = src.perspective.yfov;
      if (!(yfov > 0) || !(yfov < kPi)) Fail("camera " + std::to_string(ci) + " has invalid yfov");
      if (src.perspective.aspectRatio > 0 && std::isfinite(src.perspective.aspectRatio))
        aspect = src.perspective.aspectRatio;
      V3 pos = TransformPoint(inst.world, {0, 0, 0});
      V3 fwd = Normalize(TransformVector(inst.world, {0, 0, -1}));
      V3 up0 = TransformVector(inst.world, {0, 1, 0});
      V3 up = Normalize(up0 - fwd * Dot(fwd, up0));
      if (Length(fwd) == 0 || Length(up) == 0)
        Fail("camera " + std::to_string(ci) + " has a singular transform");
      V3 right = Normalize(Cross(fwd, up));
      if (Det3(inst.world) < 0) right = right * -1.0;
      cam.position = {float(pos.x), float(pos.y), float(pos.z), 1};
      cam.forward = {float(fwd.x), float(fwd.y), float(fwd.z), 0};
      cam.up = {float(up.x), float(up.y), float(up.z), 0};
      cam.right = {float(right.x), float(right.y), float(right.z), 0};
    }
  }
  if (use_default) {
    if (ncams == 0) Warn("no camera: framing the scene's bounds from +Z (yfov 40 deg)");
    scene_.default_camera = true;
    const SceneGlobals& g = scene_.globals;
    double r = std::max(double(g.scene_radius), 1e-6);
    double d = 1.1 * r / std::sin(20.0 * kPi / 180.0);
    cam.position = {g.scene_center.x, g.scene_center.y, float(g.scene_center.z + d), 1};
    cam.forward = {0, 0, -1, 0};
    cam.up = {0, 1, 0, 0};
    cam.right = {1, 0, 0, 0};
    yfov = 40.0 * kPi / 180.0;
    aspect = 1;
  }
  // In double, so that an absurd aspect ratio is refused rather than overflowing an int.
  double w = options_.width, h = options_.height;
  if (w > 0 && h > 0) {
  } else if (w > 0) {
    h = std::max(1.0, std::round(w / aspect));
  } else if (h > 0) {
    w = std::max(1.0, std::round(h * aspect));
  } else {
    w = 512;
    h = std::max(1.0, std::round(512 / aspect));
  }
  constexpr double kMaxImageSize = 16384;
  if (!(w <= kMaxImageSize && h <= kMaxImageSize))
    Fail("the camera's aspect ratio " + NumText(aspect) + " gives a " + NumText(w) + "x" +
         NumText(h) +
         " image (over the 16384 limit); pass --width and --height");
  cam.width = int(w);
  cam.height = int(h);
  cam.tan_half_y = float(std::tan(0.5 * yfov));
  cam.tan_half_x = float(cam.tan_half_y * double(w) / double(h));
}

void Loader::ComputeFeatures() {
  unsigned f = 0;
  for (const Material& m : scene_.materials) {
    for (const TextureRef& t : m.tex)
      if (t.texture >= 0) f |= kFeatureTextures;
    if (m.tex[SL_TEX_NORMAL].texture >= 0) f |= kFeatureNormalMaps;
    if (m.transmission > 0) f |= kFeatureTransmission;
    if (m.flags & SL_MAT_VOLUME) f |= kFeatureVolume;
    if (m.clearcoat > 0) f |= kFeatureClearcoat;
    if (m.flags & SL_MAT_ALPHA_MASK) f |= kFeatureAlphaMask;
    if (m.specular.w != 1 || m.specular.x != 1 || m.specular.y != 1 || m.specular.z != 1)
      f |= kFeatureSpecular;
    if (m.metallic > 0 || m.tex[SL_TEX_METALLIC_ROUGHNESS].texture >= 0) f |= kFeatureMetal;
  }
  for (const Light& l : scene_.lights) {
    if (l.type == SL_LIGHT_POINT || l.type == SL_LIGHT_SPOT || l.type == SL_LIGHT_DIRECTIONAL)
      f |= kFeaturePunctualLights;
    if (l.type == SL_LIGHT_ENVIRONMENT) f |= kFeatureEnvironment;
  }
  scene_.features = f;
}

Scene Loader::Run() {
  Parse();
  return Convert();
}

Scene Loader::RunFromMemory(const unsigned char* data, size_t size, const std::string& base_dir) {
  ParseBytes(data, size, base_dir, !base_dir.empty());
  return Convert();
}

Scene Loader::Convert() {
  CheckAssetVersion();
  CheckExtensions();
  WalkNodes();
  ConvertMaterials();
  for (const Instance& inst : mesh_instances_) {
    const int mesh = model_.nodes[size_t(inst.node)].mesh;
    for (size_t p = 0; p < model_.meshes[size_t(mesh)].primitives.size(); ++p)
      AddPrimitive(inst, mesh, int(p));
  }
  if (points_lines_skipped_)
    Warn("skipped " + std::to_string(points_lines_skipped_) +
         " point/line primitive instance(s) (only triangles are rendered)");
  if (generated_tangent_prims_)
    Warn("generated tangents from UVs for " + std::to_string(generated_tangent_prims_) +
         " normal-mapped primitive instance(s) without TANGENT");
  BuildTriangles();
  scene_.globals.max_depth = 64;
  scene_.globals.rr_depth = 3;
  BuildLights();  // also sets the globals that depend on bounds (FinalizeLights)
  BuildCamera();
  ComputeFeatures();
  return std::move(scene_);
}

}  // namespace

namespace {
template <class F>
Scene Guarded(const std::string& name, F&& load) {
  try {
    return load();
  } catch (const SceneError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw SceneError(name + ": out of memory");
  } catch (const std::exception& e) {
    throw SceneError(OneLine(name + ": " + e.what()));
  }
}
}  // namespace

Scene LoadScene(const std::string& path, const LoadOptions& options) {
  return LoadSceneWithLimits(path, options, LoadLimits{});
}

Scene LoadSceneWithLimits(const std::string& path, const LoadOptions& options,
                          const LoadLimits& limits) {
  Loader loader(path, options, limits);
  return Guarded(path, [&] { return loader.Run(); });
}

Scene LoadSceneFromMemory(const std::string& name, const unsigned char* data, size_t size,
                          const LoadOptions& options, const std::string& base_dir,
                          const LoadLimits& limits) {
  Loader loader(name, options, limits);
  return Guarded(name, [&] { return loader.RunFromMemory(data, size, base_dir); });
}

}  // namespace selmlt
