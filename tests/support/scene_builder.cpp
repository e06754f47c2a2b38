#include "scene_builder.h"

#include <cmath>

namespace selmlt::test {

namespace {

sl_float4 F4(float x, float y, float z, float w = 0) { return sl_float4{x, y, z, w}; }

Material Lambert(float albedo, float emission) {
  Material m{};
  m.base_color = F4(albedo, albedo, albedo, 1);
  m.emission = F4(emission, emission, emission);
  m.specular = F4(1, 1, 1, 0);  // specularFactor 0: pure Lambert
  m.roughness = 1;
  m.ior = 1.5f;
  m.alpha_cutoff = 0.5f;
  m.flags = SL_MAT_DOUBLE_SIDED;
  for (auto& t : m.tex) {
    t.texture = -1;
    t.uv_scale[0] = t.uv_scale[1] = 1;
    t.scale = 1;
  }
  return m;
}

void AddTriangle(Scene& s, const float* a, const float* b, const float* c, int material, bool emissive) {
  Triangle t{};
  t.v0 = F4(a[0], a[1], a[2]);
  t.e1 = F4(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
  t.e2 = F4(c[0] - a[0], c[1] - a[1], c[2] - a[2]);
  float cx = t.e1.y * t.e2.z - t.e1.z * t.e2.y, cy = t.e1.z * t.e2.x - t.e1.x * t.e2.z,
        cz = t.e1.x * t.e2.y - t.e1.y * t.e2.x;
  TriangleInfo info{};
  int base = int(s.vertices.size());
  for (int i = 0; i < 3; ++i) {
    Vertex v{};
    s.vertices.push_back(v);
    info.v[i] = base + i;
  }
  info.material = material;
  info.object = 0;
  info.light = -1;
  info.flags = 0;
  info.area = 0.5f * std::sqrt(cx * cx + cy * cy + cz * cz);
  if (emissive) {
    Light l{};
    l.type = SL_LIGHT_TRIANGLE;
    l.triangle = int(s.triangles.size());
    l.two_sided = 0;
    l.radiance = s.materials[material].emission;
    l.area = info.area;
    info.light = int(s.lights.size());
    s.lights.push_back(l);
  }
  s.triangles.push_back(t);
  s.triangle_info.push_back(info);
}

void SetCamera(Scene& s, float px, float py, float pz, float fx, float fy, float fz, float tan_half, int w, int h) {
  Camera& c = s.camera;
  c.position = F4(px, py, pz);
  c.forward = F4(fx, fy, fz);
  // Up is +Y unless looking along it.
  float ux = 0, uy = 1, uz = 0;
  if (std::fabs(fy) > 0.9f) {
    uy = 0;
    uz = 1;
  }
  float rx = fy * uz - fz * uy, ry = fz * ux - fx * uz, rz = fx * uy - fy * ux;
  float rl = std::sqrt(rx * rx + ry * ry + rz * rz);
  c.right = F4(rx / rl, ry / rl, rz / rl);
  c.up = F4(ry / rl * fz - rz / rl * fy, rz / rl * fx - rx / rl * fz, rx / rl * fy - ry / rl * fx);
  c.tan_half_y = tan_half;
  c.tan_half_x = tan_half * float(w) / float(h);
  c.width = w;
  c.height = h;
}

void Finish(Scene& s, float lo, float hi) {
  for (int a = 0; a < 3; ++a) {
    s.bounds_min[a] = lo;
    s.bounds_max[a] = hi;
  }
  s.objects.push_back({"object", "mesh", 0});
  for (size_t i = 0; i < s.materials.size(); ++i) s.material_names.push_back("m" + std::to_string(i));
  s.features = kFeatureSpecular;
  FinalizeLights(s);
}

}  // namespace

Scene MakeFurnaceBox(float albedo, float emission, int width, int height) {
  Scene s;
  s.path = "<furnace box>";
  s.materials.push_back(Lambert(albedo, emission));
  // Each face as two triangles wound counter-clockwise seen from inside (front faces in).
  const float P[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                         {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};
  const int F[6][4] = {{0, 1, 2, 3}, {5, 4, 7, 6}, {4, 0, 3, 7}, {1, 5, 6, 2}, {4, 5, 1, 0}, {3, 2, 6, 7}};
  for (auto& f : F) {
    AddTriangle(s, P[f[0]], P[f[1]], P[f[2]], 0, emission > 0);
    AddTriangle(s, P[f[0]], P[f[2]], P[f[3]], 0, emission > 0);
  }
  SetCamera(s, 0.1f, 0.05f, 0.2f, 0.3f, 0.2f, -0.932738f, 1.0f, width, height);
  Finish(s, -1, 1);
  return s;
}

Scene MakeEnvironmentSphere(float albedo, int width, int height, int rings) {
  Scene s;
  s.path = "<environment sphere>";
  s.materials.push_back(Lambert(albedo, 0));
  int segs = 2 * rings;
  auto P = [&](int i, int j, float* out) {
    float th = float(M_PI) * i / rings, ph = 2 * float(M_PI) * j / segs;
    out[0] = std::sin(th) * std::cos(ph);
    out[1] = std::cos(th);
    out[2] = std::sin(th) * std::sin(ph);
  };
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segs; ++j) {
      float a[3], b[3], c[3], d[3];
      P(i, j, a);
      P(i + 1, j, b);
      P(i + 1, j + 1, c);
      P(i, j + 1, d);
      // Outward counter-clockwise.
      if (i > 0) AddTriangle(s, a, d, c, 0, false);
      if (i < rings - 1) AddTriangle(s, a, c, b, 0, false);
    }
  Light env{};
  env.type = SL_LIGHT_ENVIRONMENT;
  env.triangle = -1;
  env.radiance = F4(1, 1, 1);
  s.lights.push_back(env);
  s.globals.env_radiance = F4(1, 1, 1);
  SetCamera(s, 0, 0, 4, 0, 0, -1, 0.3f, width, height);
  Finish(s, -1, 1);
  s.features |= kFeatureEnvironment;
  return s;
}

Scene MakeDispersionSlab(float dispersion, int width, int height, DispersionSlab* geometry) {
  DispersionSlab& g = *geometry;
  const float st = std::sin(g.theta), ct = std::cos(g.theta);
  // The lateral shift of a ray along -Z through the slab: t sin(i) (1 - cos(i) / sqrt(n^2 - sin^2(i))).
  g.edge_x = -g.thickness * st * (1 - ct / std::sqrt(g.ior * g.ior - st * st));
  Scene s;
  s.path = "<dispersion slab>";
  s.materials.push_back(Lambert(0, 1));  // the emitter
  Material glass = Lambert(1, 0);
  glass.transmission = 1;
  glass.roughness = 0;
  glass.specular = F4(1, 1, 1, 1);
  glass.ior = g.ior;
  glass.flags = 0;
  glass.dispersion = dispersion;
  if (dispersion > 0) glass.flags |= SL_MAT_DISPERSIVE;
  s.materials.push_back(glass);
  // Face axes u (in the XZ plane) and v = +Y, u x v = n; half extents 2 along each.
  const float n[3] = {st, 0, ct}, u[3] = {ct, 0, -st};
  for (int face = 0; face < 2; ++face) {
    float c[3] = {0, 0, g.front_z};
    if (face == 1)
      for (int k = 0; k < 3; ++k) c[k] -= g.thickness * n[k];
    float q[4][3];
    for (int i = 0; i < 4; ++i) {
      const float a = (i == 1 || i == 2) ? 2.0f : -2.0f, b = i >= 2 ? 2.0f : -2.0f;
      for (int k = 0; k < 3; ++k) q[i][k] = c[k] + a * u[k] + (k == 1 ? b : 0.0f);
    }
    // Outward: +n for the front face, -n for the back one.
    if (face == 0) {
      AddTriangle(s, q[0], q[1], q[2], 1, false);
      AddTriangle(s, q[0], q[2], q[3], 1, false);
    } else {
      AddTriangle(s, q[0], q[2], q[1], 1, false);
      AddTriangle(s, q[0], q[3], q[2], 1, false);
    }
  }
  const float e[4][3] = {{-6, -3, g.emitter_z}, {g.edge_x, -3, g.emitter_z}, {g.edge_x, 3, g.emitter_z},
                         {-6, 3, g.emitter_z}};
  AddTriangle(s, e[0], e[1], e[2], 0, true);
  AddTriangle(s, e[0], e[2], e[3], 0, true);
  SetCamera(s, 0, 0, 0, 0, 0, -1, g.tan_half_x * float(height) / float(width), width, height);
  Finish(s, -8, 2);
  s.bounds_min[2] = g.emitter_z - 1;
  s.features |= kFeatureTransmission | (dispersion > 0 ? kFeatureDispersion : 0u);
  return s;
}

void MakeGlassDispersive(Scene& s, float dispersion) {
  for (Material& m : s.materials)
    if (m.transmission > 0 && !(m.flags & SL_MAT_THIN_WALLED)) {
      m.dispersion = dispersion;
      m.flags |= SL_MAT_DISPERSIVE;
      s.features |= kFeatureDispersion;
    }
}

Scene MakeOpenPlane(float albedo, bool facing_x, int width, int height) {
  Scene s;
  s.path = "<open plane>";
  s.materials.push_back(Lambert(albedo, 0));
  // Corners counter-clockwise seen from the side the normal points to.
  const float Y[4][3] = {{-1, 0, -1}, {-1, 0, 1}, {1, 0, 1}, {1, 0, -1}};
  const float X[4][3] = {{0, -1, -1}, {0, 1, -1}, {0, 1, 1}, {0, -1, 1}};
  const auto& P = facing_x ? X : Y;
  AddTriangle(s, P[0], P[1], P[2], 0, false);
  AddTriangle(s, P[0], P[2], P[3], 0, false);
  if (facing_x)
    SetCamera(s, 3, 0, 0, -1, 0, 0, 0.3f, width, height);
  else
    SetCamera(s, 0, 3, 0, 0, -1, 0, 0.3f, width, height);
  Finish(s, -1, 1);
  return s;
}

void AddThinGlassLantern(Scene& s, const float center[3], float half, const float tint[3], float ior, float intensity,
                         float emission) {
  Material glass = Lambert(1, 0);
  glass.base_color = F4(tint[0], tint[1], tint[2], 1);
  glass.specular = F4(1, 1, 1, 1);
  glass.roughness = 0;
  glass.transmission = 1;
  glass.ior = ior;
  glass.flags = SL_MAT_DOUBLE_SIDED | SL_MAT_THIN_WALLED;
  const int glass_id = int(s.materials.size());
  s.materials.push_back(glass);
  s.material_names.push_back("lantern-glass");
  const float c0 = center[0], c1 = center[1], c2 = center[2], h = half;
  const float P[8][3] = {{c0 - h, c1 - h, c2 - h}, {c0 + h, c1 - h, c2 - h}, {c0 + h, c1 + h, c2 - h},
                         {c0 - h, c1 + h, c2 - h}, {c0 - h, c1 - h, c2 + h}, {c0 + h, c1 - h, c2 + h},
                         {c0 + h, c1 + h, c2 + h}, {c0 - h, c1 + h, c2 + h}};
  // Counter-clockwise seen from outside: outward front faces, as glTF solids have.
  const int F[6][4] = {{3, 2, 1, 0}, {4, 5, 6, 7}, {0, 4, 7, 3}, {2, 6, 5, 1}, {0, 1, 5, 4}, {7, 6, 2, 3}};
  for (auto& f : F) {
    AddTriangle(s, P[f[0]], P[f[1]], P[f[2]], glass_id, false);
    AddTriangle(s, P[f[0]], P[f[2]], P[f[3]], glass_id, false);
  }
  if (emission > 0) {
    const int lamp_id = int(s.materials.size());
    Material lamp = Lambert(0, emission);
    lamp.flags = 0;  // one-sided: its front faces down
    s.materials.push_back(lamp);
    s.material_names.push_back("lantern-lamp");
    const float y = c1 + 0.8f * h, a = 0.5f * h;
    const float Q[4][3] = {{c0 - a, y, c2 - a}, {c0 + a, y, c2 - a}, {c0 + a, y, c2 + a}, {c0 - a, y, c2 + a}};
    AddTriangle(s, Q[0], Q[1], Q[2], lamp_id, true);
    AddTriangle(s, Q[0], Q[2], Q[3], lamp_id, true);
  }
  if (intensity > 0) {
    Light point{};
    point.type = SL_LIGHT_POINT;
    point.triangle = -1;
    point.position = F4(c0, c1, c2, 1);
    point.radiance = F4(intensity, intensity, intensity);
    s.lights.push_back(point);
    s.features |= kFeaturePunctualLights;
  }
  s.features |= kFeatureTransmission | kFeatureThinShades;
  FinalizeLights(s);
}

}  // namespace selmlt::test
