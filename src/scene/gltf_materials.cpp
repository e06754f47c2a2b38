// The glTF loader's textures and materials (gltf_loader_internal.h): textures decoded
// once per (image, colour space), their mean emitted luminance for light selection, and
// metallic-roughness materials with their KHR extensions, out-of-range values clamped.
#include "gltf_loader_internal.h"

namespace selmlt::gltf {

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
    sum += RgbLuminance(lut[v & 255], lut[(v >> 8) & 255], lut[(v >> 16) & 255]);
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
  m.sheen = {0, 0, 0, 0};
  m.anisotropy = {0, 1, 0, 0};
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
  const tinygltf::Value* an = FindExt(src.extensions, "KHR_materials_anisotropy");
  if (an) {
    const double rot = Number(an, "anisotropyRotation", 0);
    const bool finite = std::isfinite(rot);
    if (!finite) ++clamped;
    m.anisotropy = {Clamp(Number(an, "anisotropyStrength", 0), 0, 1, clamped), float(std::cos(finite ? rot : 0)),
                    float(std::sin(finite ? rot : 0)), 0};
  }
  const tinygltf::Value* sh = FindExt(src.extensions, "KHR_materials_sheen");
  if (sh) {
    double scol[3] = {0, 0, 0};
    NumberArray(sh, "sheenColorFactor", scol, 3);
    m.sheen = {Clamp(scol[0], 0, 1, clamped), Clamp(scol[1], 0, 1, clamped), Clamp(scol[2], 0, 1, clamped),
               Clamp(Number(sh, "sheenRoughnessFactor", 0), 0, 1, clamped)};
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
  // The extension disperses light inside a volume (it builds on KHR_materials_volume): a
  // thin wall, or a material without transmission, keeps one ior for every wavelength.
  if (const auto* di = FindExt(src.extensions, "KHR_materials_dispersion")) {
    const float d = Clamp(Number(di, "dispersion", 0), 0, 20, clamped);
    if (d > 0 && m.transmission > 0 && !thin) {
      m.dispersion = d;
      m.flags |= SL_MAT_DISPERSIVE;
    } else if (d > 0) {
      ++dispersion_ignored_;
    }
  }

  const std::string what = "material '" + src.name + "'";
  SetTexRef(ViewOf(pbr.baseColorTexture), SL_TEX_BASE_COLOR, true, m, what);
  SetTexRef(ViewOf(pbr.metallicRoughnessTexture), SL_TEX_METALLIC_ROUGHNESS, false, m, what);
  SetTexRef(ViewOf(src.normalTexture), SL_TEX_NORMAL, false, m, what);
  SetTexRef(ViewOf(src.emissiveTexture), SL_TEX_EMISSIVE, true, m, what);
  SetTexRef(ViewOf(tr, "transmissionTexture"), SL_TEX_TRANSMISSION, false, m, what);
  SetTexRef(ViewOf(cc, "clearcoatTexture"), SL_TEX_CLEARCOAT, false, m, what);
  SetTexRef(ViewOf(cc, "clearcoatRoughnessTexture"), SL_TEX_CLEARCOAT_ROUGHNESS, false, m, what);
  SetTexRef(ViewOf(an, "anisotropyTexture"), SL_TEX_ANISOTROPY, false, m, what);
  SetTexRef(ViewOf(sh, "sheenColorTexture"), SL_TEX_SHEEN_COLOR, true, m, what);
  SetTexRef(ViewOf(sh, "sheenRoughnessTexture"), SL_TEX_SHEEN_ROUGHNESS, false, m, what);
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
  if (dispersion_ignored_)
    Warn(std::to_string(dispersion_ignored_) +
         " material(s) with KHR_materials_dispersion but no transmission through a volume "
         "(KHR_materials_volume, thicknessFactor > 0): no dispersion there");
}


}  // namespace selmlt::gltf
