/* Texture lookups: bilinear RGBA8 with glTF wrap modes and KHR_texture_transform. */
#ifndef SL_TEXTURE_H
#define SL_TEXTURE_H

#ifdef SL_FEATURE_TEXTURES

inline float srgb_to_linear(float c) {
  return c <= 0.04045f ? c * (1.0f / 12.92f) : pow((c + 0.055f) * (1.0f / 1.055f), 2.4f);
}

inline int wrap_coord(int i, int n, int clamp_edge, int mirror) {
  if (clamp_edge) return clamp(i, 0, n - 1);
  if (mirror) {
    int period = 2 * n;
    int m = i % period;
    if (m < 0) m += period;
    return m < n ? m : period - 1 - m;
  }
  int m = i % n;
  return m < 0 ? m + n : m;
}

inline float4 texel_fetch(const SceneData* s, const __global TextureInfo* ti, int x, int y) {
  uint p = s->texels[ti->offset + y * ti->width + x];
  float4 c = (float4)((float)(p & 255u), (float)((p >> 8) & 255u), (float)((p >> 16) & 255u), (float)(p >> 24)) * (1.0f / 255.0f);
  if (ti->flags & SL_TEXF_SRGB) {
    c.x = srgb_to_linear(c.x);
    c.y = srgb_to_linear(c.y);
    c.z = srgb_to_linear(c.z);
  }
  return c;
}

/* The texture a material slot refers to at the surface's uv (uv01 = TEXCOORD_0, _1). */
inline float4 texture_lookup(const SceneData* s, const __global TextureRef* ref, float4 uv01) {
  const __global TextureInfo* ti = &s->tex_info[ref->texture];
  float2 uv = ref->texcoord == 1 ? (float2)(uv01.z, uv01.w) : (float2)(uv01.x, uv01.y);
  /* KHR_texture_transform: uv' = T * R * S * uv, with R rotating by -rotation. */
  uv *= (float2)(ref->uv_scale[0], ref->uv_scale[1]);
  if (ref->rotation != 0.0f) {
    float c = cos(ref->rotation), sn = sin(ref->rotation);
    uv = (float2)(c * uv.x + sn * uv.y, -sn * uv.x + c * uv.y);
  }
  uv += (float2)(ref->offset[0], ref->offset[1]);
  float fx = uv.x * (float)ti->width - 0.5f, fy = uv.y * (float)ti->height - 0.5f;
  int cu = ti->flags & SL_TEXF_CLAMP_U, cv = ti->flags & SL_TEXF_CLAMP_V;
  int mu = ti->flags & SL_TEXF_MIRROR_U, mv = ti->flags & SL_TEXF_MIRROR_V;
  if (!isfinite(fx) || !isfinite(fy)) return texel_fetch(s, ti, 0, 0);
  fx = clamp(fx, -1e7f, 1e7f);
  fy = clamp(fy, -1e7f, 1e7f);
  if (ti->flags & SL_TEXF_NEAREST) {
    int x = wrap_coord((int)floor(fx + 0.5f), ti->width, cu, mu);
    int y = wrap_coord((int)floor(fy + 0.5f), ti->height, cv, mv);
    return texel_fetch(s, ti, x, y);
  }
  float x0f = floor(fx), y0f = floor(fy);
  float ax = fx - x0f, ay = fy - y0f;
  int x0 = wrap_coord((int)x0f, ti->width, cu, mu), x1 = wrap_coord((int)x0f + 1, ti->width, cu, mu);
  int y0 = wrap_coord((int)y0f, ti->height, cv, mv), y1 = wrap_coord((int)y0f + 1, ti->height, cv, mv);
  float4 a = mix(texel_fetch(s, ti, x0, y0), texel_fetch(s, ti, x1, y0), ax);
  float4 b = mix(texel_fetch(s, ti, x0, y1), texel_fetch(s, ti, x1, y1), ax);
  return mix(a, b, ay);
}

#define SL_HAS_TEX(mat, slot) ((mat)->tex[slot].texture >= 0)
#endif

#endif
