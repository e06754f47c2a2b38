// The glTF loader's accessors and triangles (gltf_loader_internal.h): accessor reads
// checked against their buffers, primitives flattened into world space with their normals,
// tangents and texture coordinates, and degenerate or non-finite triangles dropped.
#include "gltf_loader_internal.h"

namespace selmlt::gltf {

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
      if (RgbLuminance(e.x, e.y, e.z) > 0) ++degenerate_emitters;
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


}  // namespace selmlt::gltf
