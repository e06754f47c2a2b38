// Small double-precision vector and matrix helpers for the glTF loader (private).
#pragma once

#include <cmath>

namespace selmlt::gltf {

struct V3 {
  double x = 0, y = 0, z = 0;
};
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator*(V3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline double Dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 Cross(V3 a, V3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double Length(V3 a) { return std::sqrt(Dot(a, a)); }
inline bool Finite(V3 a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }
// Unit vector, or {0,0,0} when a has no usable direction.
inline V3 Normalize(V3 a) {
  double l = Length(a);
  if (!(l > 1e-30) || !std::isfinite(l)) return {};
  return a * (1.0 / l);
}

// Column-major 4x4 (glTF order): m[col * 4 + row].
struct M4 {
  double m[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  double& at(int row, int col) { return m[col * 4 + row]; }
  double at(int row, int col) const { return m[col * 4 + row]; }
};

inline M4 Mul(const M4& a, const M4& b) {
  M4 r;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a.at(i, k) * b.at(k, j);
      r.at(i, j) = s;
    }
  return r;
}

inline V3 TransformPoint(const M4& a, V3 p) {
  return {a.at(0, 0) * p.x + a.at(0, 1) * p.y + a.at(0, 2) * p.z + a.at(0, 3),
          a.at(1, 0) * p.x + a.at(1, 1) * p.y + a.at(1, 2) * p.z + a.at(1, 3),
          a.at(2, 0) * p.x + a.at(2, 1) * p.y + a.at(2, 2) * p.z + a.at(2, 3)};
}
inline V3 TransformVector(const M4& a, V3 v) {
  return {a.at(0, 0) * v.x + a.at(0, 1) * v.y + a.at(0, 2) * v.z,
          a.at(1, 0) * v.x + a.at(1, 1) * v.y + a.at(1, 2) * v.z,
          a.at(2, 0) * v.x + a.at(2, 1) * v.y + a.at(2, 2) * v.z};
}

// Determinant of the upper 3x3.
inline double Det3(const M4& a) {
  return a.at(0, 0) * (a.at(1, 1) * a.at(2, 2) - a.at(1, 2) * a.at(2, 1)) -
         a.at(0, 1) * (a.at(1, 0) * a.at(2, 2) - a.at(1, 2) * a.at(2, 0)) +
         a.at(0, 2) * (a.at(1, 0) * a.at(2, 1) - a.at(1, 1) * a.at(2, 0));
}

// Normal matrix: the cofactor matrix of the upper 3x3 (inverse transpose times det);
// scale does not matter since normals are renormalised, and it exists even for
// singular matrices. Multiplied by sign(det) so that it equals the inverse transpose
// up to a positive factor.
struct N3 {
  double m[3][3];
};
inline N3 NormalMatrix(const M4& a) {
  N3 c;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      int i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      c.m[i][j] = a.at(i1, j1) * a.at(i2, j2) - a.at(i1, j2) * a.at(i2, j1);
    }
  if (Det3(a) < 0)
    for (auto& row : c.m)
      for (double& v : row) v = -v;
  return c;
}
inline V3 Apply(const N3& c, V3 v) {
  return {c.m[0][0] * v.x + c.m[0][1] * v.y + c.m[0][2] * v.z,
          c.m[1][0] * v.x + c.m[1][1] * v.y + c.m[1][2] * v.z,
          c.m[2][0] * v.x + c.m[2][1] * v.y + c.m[2][2] * v.z};
}

}  // namespace selmlt::gltf
