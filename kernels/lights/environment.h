/* The environment: radiance from every direction, either uniform (--env-white, the
 * globals' env_radiance) or an equirectangular map (--env, SL_FEATURE_ENV_MAP), and the
 * density with which next-event estimation and emission sample its directions.
 *
 * The map (src/scene/environment_map.cpp packs it into the scene's `env` buffer): W x H
 * RGB texels, row 0 at +Y; column u in [0, 1) is the azimuth phi = 2 pi u - pi about +Y,
 * phi = 0 (the image's middle) looking down -Z, phi = pi/2 towards +X; the map is turned
 * by --env-rotate about +Y. After the texels come the sampling tables: the cdf over rows
 * (H + 1 values) and one cdf over columns per row (W + 1 values each), of luminance x
 * sin(theta) at the texel centres. A direction is drawn as a row, a column and a uniform
 * point in that texel's (u, v) rectangle; its solid-angle density is then
 *   p(w) = P(row) P(column | row) W H / (2 pi^2 sin theta),
 * dw = 2 pi^2 sin theta du dv being the map's area element, and radiance is constant over
 * a texel, so the estimate L / p varies within a texel only by sin theta's ratio. */
#ifndef SL_ENVIRONMENT_H
#define SL_ENVIRONMENT_H

#ifdef SL_FEATURE_ENV_MAP
/* The map's (u, v) of world direction d (unit). */
inline float2 env_map_uv(const SceneData* s, float3 d) {
  float c = s->g->env_rot_cos, sn = s->g->env_rot_sin;
  float x = d.x * c - d.z * sn, z = d.x * sn + d.z * c; /* turned back into the map's frame */
  float u = 0.5f + atan2(x, -z) * (0.5f * SL_INV_PI);
  float v = acos(clamp(d.y, -1.0f, 1.0f)) * SL_INV_PI;
  return (float2)(u - floor(u), v);
}

inline int env_map_index(int n, float t) { return clamp((int)(t * (float)n), 0, n - 1); }

/* The first i with cdf[i + 1] > u among n bins (cdf[0] = 0, cdf[n] = 1). */
inline int env_cdf_find(__global const float* cdf, int n, float u) {
  int lo = 0, hi = n - 1;
  while (lo < hi) {
    int mid = (lo + hi) >> 1;
    if (u < cdf[mid + 1]) hi = mid;
    else lo = mid + 1;
  }
  return lo;
}
#endif

/* Radiance arriving from direction d (unit, pointing away from the scene). */
inline float3 env_radiance(const SceneData* s, float3 d) {
#ifdef SL_FEATURE_ENV_MAP
  const int W = s->g->env_width, H = s->g->env_height;
  float2 uv = env_map_uv(s, d);
  int i = env_map_index(H, uv.y) * W + env_map_index(W, uv.x);
  return (float3)(s->env[3 * i], s->env[3 * i + 1], s->env[3 * i + 2]);
#else
  return f4to3(s->g->env_radiance);
#endif
}

/* Solid-angle density with which env_sample draws d (the light's selection excluded). */
inline float env_pdf(const SceneData* s, float3 d) {
#ifdef SL_FEATURE_ENV_MAP
  const int W = s->g->env_width, H = s->g->env_height;
  float sin_t = sqrt(fmax(0.0f, 1.0f - d.y * d.y));
  if (!(sin_t > 0.0f)) return 0.0f;
  float2 uv = env_map_uv(s, d);
  int row = env_map_index(H, uv.y), col = env_map_index(W, uv.x);
  __global const float* rows = s->env + 3 * W * H;
  __global const float* cols = rows + (H + 1) + row * (W + 1);
  float p = (rows[row + 1] - rows[row]) * (cols[col + 1] - cols[col]);
  return p * (float)(W * H) / (2.0f * SL_PI * SL_PI * sin_t);
#else
  (void)s;
  (void)d;
  return SL_INV_4PI;
#endif
}

/* A direction towards the environment for u in [0, 1)^2, with its solid-angle density. */
inline float3 env_sample(const SceneData* s, float2 u, float* pdf) {
#ifdef SL_FEATURE_ENV_MAP
  const int W = s->g->env_width, H = s->g->env_height;
  __global const float* rows = s->env + 3 * W * H;
  int row = env_cdf_find(rows, H, u.x);
  float pr = rows[row + 1] - rows[row];
  float dv = pr > 0.0f ? clamp((u.x - rows[row]) / pr, 0.0f, 0.99999994f) : 0.5f;
  __global const float* cols = rows + (H + 1) + row * (W + 1);
  int col = env_cdf_find(cols, W, u.y);
  float pc = cols[col + 1] - cols[col];
  float du = pc > 0.0f ? clamp((u.y - cols[col]) / pc, 0.0f, 0.99999994f) : 0.5f;
  float theta = SL_PI * ((float)row + dv) / (float)H;
  float phi = 2.0f * SL_PI * ((float)col + du) / (float)W - SL_PI;
  float sin_t = sin(theta);
  float x = sin_t * sin(phi), z = -sin_t * cos(phi);
  float c = s->g->env_rot_cos, sn = s->g->env_rot_sin;
  float3 d = (float3)(x * c + z * sn, cos(theta), -x * sn + z * c);
  *pdf = sin_t > 0.0f ? pr * pc * (float)(W * H) / (2.0f * SL_PI * SL_PI * sin_t) : 0.0f;
  return d;
#else
  *pdf = SL_INV_4PI;
  return uniform_sphere(u);
#endif
}

#endif
