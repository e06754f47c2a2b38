// glTF 2.0 (.gltf / .glb) to the renderer's flat scene arrays.
//
// tinygltf parses the file (its implementation lives in Debian's libtinygltf.so, so it is
// not compiled here); the loader validates what tinygltf accepts without checking (accessor
// ranges, indices, node graphs, camera parameters), flattens the node hierarchy into world
// space, converts materials, textures, lights and the camera, and repairs what can be
// repaired with one warning per kind of repair. This file: the file and GLB checks, the
// parse, the asset version and extensions, the node walk, and the entry points; the other
// sections are in gltf_materials.cpp, gltf_geometry.cpp and gltf_lights_camera.cpp
// (gltf_loader_internal.h).
#include "gltf_loader_internal.h"

#include <filesystem>
#include <fstream>

namespace selmlt {
namespace gltf {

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

void Loader::ComputeFeatures() {
  unsigned f = 0;
  for (const Material& m : scene_.materials) {
    for (const TextureRef& t : m.tex)
      if (t.texture >= 0) f |= kFeatureTextures;
    if (m.tex[SL_TEX_NORMAL].texture >= 0) f |= kFeatureNormalMaps;
    if (m.transmission > 0) f |= kFeatureTransmission;
    if (m.flags & SL_MAT_VOLUME) f |= kFeatureVolume;
    // Shadow rays of PT cross such walls (kernels/integrators/shadow_query.h); a texture can
    // only lower the roughness factor, so the factor decides whether any texel is smooth.
    if ((m.flags & SL_MAT_THIN_WALLED) && m.transmission > 0 && m.roughness * m.roughness < SL_DELTA_ALPHA)
      f |= kFeatureThinShades;
    if (m.clearcoat > 0) f |= kFeatureClearcoat;
    // Textures scale the factors, so a zero factor leaves the lobe off everywhere.
    if (m.anisotropy.x > 0) f |= kFeatureAnisotropy;
    if (m.sheen.x > 0 || m.sheen.y > 0 || m.sheen.z > 0) f |= kFeatureSheen;
    if (m.flags & SL_MAT_DISPERSIVE) f |= kFeatureDispersion;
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
  if (!scene_.env_map.empty()) f |= kFeatureEnvMap;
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


}  // namespace gltf

using gltf::Loader;
using gltf::OneLine;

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
