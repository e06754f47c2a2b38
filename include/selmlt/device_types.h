/* Structs the device reads, declared once for C++ and OpenCL C.
 *
 * Every struct here is read by the kernels exactly as the host writes it, so its layout
 * must be the same on both sides. Rules that make that true on every OpenCL device:
 *  - members are 4-byte scalars (float, int, uint) or 16-byte sl_float4 / sl_int4;
 *  - every sl_float4 starts at a multiple of 16 bytes and every struct's size is a
 *    multiple of 16;
 *  - no bool, no pointers, no size_t.
 * tests/test_layout.cpp asks the device for sizeof/offsetof of every member and
 * compares with the host's. Change a struct here and both sides change together. */
#ifndef SELMLT_DEVICE_TYPES_H
#define SELMLT_DEVICE_TYPES_H

#ifdef __OPENCL_VERSION__
typedef float4 sl_float4;
typedef int4 sl_int4;
typedef uint sl_uint;
typedef int sl_int;
#define SL_INLINE inline
#else
#include <cstdint>
struct alignas(16) sl_float4 {
  float x, y, z, w;
};
struct alignas(16) sl_int4 {
  int32_t x, y, z, w;
};
typedef uint32_t sl_uint;
typedef int32_t sl_int;
#define SL_INLINE static inline
#endif

/* ---- geometry ---------------------------------------------------------------------- */

/* 4-wide BVH node: the boxes of up to four children, one float4 row per bound and axis
 * (lane i = child i), so that one node fetch tests four boxes with float4 arithmetic that
 * the compiler maps onto SIMD registers (PoCL does not vectorise a divergent traversal
 * loop across work items, so the width has to come from within one ray).
 *
 * The node buffer is a sequence of 16-byte units: the inner nodes (7 units each, the root
 * at offset 0), then the leaf blocks. child[i] >= 0: an inner node at unit offset
 * child[i]. child[i] < 0: a leaf whose block starts at unit ~child[i]: a header unit
 * (int4: first triangle in BVH order, count, 0, 0), then per group of four triangles
 * SL_BVH_LEAF_GROUP_UNITS units, v0.x v0.y v0.z e1.x .. e2.z as float4 rows across the
 * group's triangles (structure of arrays: four triangles tested with float4 arithmetic);
 * lanes past the count hold a zero triangle, which no ray hits (det = 0).
 * SL_BVH_EMPTY: an unused slot (its box is empty). When the whole tree is one leaf, the
 * root holds that leaf alone. src/accel/bvh.cpp writes the buffer. */
#define SL_BVH_WIDTH 4
#define SL_BVH_EMPTY (-2147483647 - 1)
#define SL_BVH_LEAF_GROUP_UNITS 9
typedef struct {
  sl_float4 min_x, min_y, min_z;
  sl_float4 max_x, max_y, max_z;
  sl_int4 child;
} BvhNode;

/* Intersection data of one triangle, in BVH leaf order: v0 and two edges (Moller-
 * Trumbore needs nothing else). w components are unused (0). */
typedef struct {
  sl_float4 v0;
  sl_float4 e1;
  sl_float4 e2;
} Triangle;

#define SL_TRI_HAS_NORMALS 1
#define SL_TRI_HAS_TANGENTS 2
#define SL_TRI_HAS_UV0 4
#define SL_TRI_HAS_UV1 8

/* Shading data of one triangle, same order as Triangle. */
typedef struct {
  sl_int v[3];      /* indices into the Vertex array */
  sl_int material;  /* index into Material */
  sl_int object;    /* scene object (glTF node x primitive) id, for the G-buffer */
  sl_int light;     /* index into Light when emissive, else -1 */
  sl_int flags;     /* SL_TRI_* */
  float area;       /* world-space area */
} TriangleInfo;

/* Shading attributes of one vertex (world space). */
typedef struct {
  sl_float4 normal;  /* xyz normal */
  sl_float4 tangent; /* xyz tangent, w = bitangent sign (+1 or -1) */
  sl_float4 uv;      /* xy = TEXCOORD_0, zw = TEXCOORD_1 */
} Vertex;

/* ---- materials and textures -------------------------------------------------------- */

#define SL_TEX_BASE_COLOR 0
#define SL_TEX_METALLIC_ROUGHNESS 1
#define SL_TEX_NORMAL 2
#define SL_TEX_EMISSIVE 3
#define SL_TEX_TRANSMISSION 4
#define SL_TEX_CLEARCOAT 5
#define SL_TEX_CLEARCOAT_ROUGHNESS 6
#define SL_TEX_ANISOTROPY 7       /* rg: direction in tangent space, b: strength */
#define SL_TEX_SHEEN_COLOR 8
#define SL_TEX_SHEEN_ROUGHNESS 9  /* a */
#define SL_TEX_SLOTS 10

/* A material's use of one texture (glTF textureInfo plus KHR_texture_transform). */
typedef struct {
  sl_int texture;  /* index into TextureInfo, -1 = none */
  sl_int texcoord; /* 0 or 1 */
  float scale;     /* normalTexture.scale; 1 elsewhere */
  float rotation;  /* KHR_texture_transform */
  float offset[2];
  float uv_scale[2];
} TextureRef;

#define SL_MAT_DOUBLE_SIDED 1
#define SL_MAT_ALPHA_MASK 2
#define SL_MAT_THIN_WALLED 4 /* transmission without KHR_materials_volume */
#define SL_MAT_VOLUME 8      /* KHR_materials_volume with finite attenuation */
#define SL_MAT_DISPERSIVE 16 /* transmissive, not thin-walled, dispersion > 0: its ior depends on the wavelength */

/* Below this GGX alpha (roughness^2) a lobe is perfectly smooth: a delta lobe. The host
 * needs it too (selmlt info says which materials light tracing cannot see). */
#define SL_DELTA_ALPHA 1e-3f

/* True when every lobe of a material is a delta lobe (a mirror or smooth glass), from
 * its GGX alphas and lobe weights: light tracing cannot connect such a vertex to the
 * camera. The kernels' bsdf_all_delta and `selmlt info` both ask this. */
SL_INLINE int sl_all_delta_lobes(float alpha, float metallic, float transmission, float clearcoat, float cc_alpha) {
  if (alpha >= SL_DELTA_ALPHA) return 0;
  int diffuse = (1.0f - metallic) * (1.0f - transmission) > 0.0f;
  int rough_coat = clearcoat > 0.0f && cc_alpha >= SL_DELTA_ALPHA;
  return !diffuse && !rough_coat;
}

/* KHR_materials_anisotropy's GGX alpha along the anisotropy direction, mix(r^2, 1,
 * strength^2) for alpha = r^2 (across it: r^2). The kernels (scene/surface.h), `selmlt
 * info`'s delta test and the BSDF tests all ask this. */
SL_INLINE float sl_anisotropic_alpha(float alpha, float strength) {
  return alpha + (1.0f - alpha) * strength * strength;
}

typedef struct {
  sl_float4 base_color;     /* rgba factor (linear) */
  sl_float4 emission;       /* rgb = emissiveFactor * emissiveStrength, w unused */
  sl_float4 specular;       /* rgb = specularColorFactor, w = specularFactor */
  sl_float4 sigma_a;        /* rgb = absorption coefficient per metre (Beer-Lambert) */
  sl_float4 sheen;          /* rgb = sheenColorFactor, w = sheenRoughnessFactor */
  sl_float4 anisotropy;     /* x = anisotropyStrength, y, z = cos, sin of anisotropyRotation */
  float metallic;
  float roughness;          /* perceptual; alpha = roughness^2 */
  float ior;
  float transmission;
  float clearcoat;
  float clearcoat_roughness;
  float alpha_cutoff;
  sl_int flags;             /* SL_MAT_* */
  TextureRef tex[SL_TEX_SLOTS];
  float dispersion;         /* KHR_materials_dispersion: 20 / Abbe number; > 0 only with SL_MAT_DISPERSIVE */
  float pad[3];
} Material;

/* KHR_materials_dispersion's index of refraction at wavelength `nm` (nanometres): Cauchy's
 * A + B / lambda^2 through n_d = `ior` at 587.6 nm with Abbe number 20 / `dispersion`, as
 * the extension writes it (never below 1). */
SL_INLINE float sl_dispersion_ior(float ior, float dispersion, float nm) {
  float n = ior + (ior - 1.0f) * (dispersion / 20.0f) * (523655.0f / (nm * nm) - 1.5168f);
  return n > 1.0f ? n : 1.0f;
}

#define SL_TEXF_SRGB 1
#define SL_TEXF_CLAMP_U 2
#define SL_TEXF_CLAMP_V 4
#define SL_TEXF_MIRROR_U 8
#define SL_TEXF_MIRROR_V 16
#define SL_TEXF_NEAREST 32

/* One texture image inside the shared texel array (RGBA8 packed in a uint, R low). */
typedef struct {
  sl_int offset; /* first texel */
  sl_int width;
  sl_int height;
  sl_int flags;  /* SL_TEXF_* */
} TextureInfo;

/* ---- lights ------------------------------------------------------------------------ */

#define SL_LIGHT_TRIANGLE 0
#define SL_LIGHT_POINT 1
#define SL_LIGHT_SPOT 2
#define SL_LIGHT_DIRECTIONAL 3
#define SL_LIGHT_ENVIRONMENT 4 /* radiance from every direction: uniform (--env-white) or a map (--env) */

typedef struct {
  sl_int type;
  sl_int triangle;     /* SL_LIGHT_TRIANGLE: index in BVH order */
  sl_int two_sided;    /* SL_LIGHT_TRIANGLE: emits from both faces */
  float pdf_select;    /* probability that light selection picks this light */
  sl_float4 position;  /* point/spot: world position */
  sl_float4 direction; /* spot/directional: direction the light travels (unit) */
  sl_float4 radiance;  /* triangle/env: radiance; point/spot: intensity (W/sr);
                          directional: irradiance (W/m^2) */
  float cos_inner;     /* spot cone */
  float cos_outer;
  float area;          /* triangle area */
  float power;         /* luminance power used for selection */
} Light;

/* ---- camera and scene -------------------------------------------------------------- */

/* Pinhole camera. A pixel (px, py) with py = 0 at the top maps to the direction
 * forward + (2 (px+u)/W - 1) tan_half_x right + (1 - 2 (py+v)/H) tan_half_y up. */
typedef struct {
  sl_float4 position;
  sl_float4 right;   /* unit */
  sl_float4 up;      /* unit */
  sl_float4 forward; /* unit */
  float tan_half_x;
  float tan_half_y;
  sl_int width;
  sl_int height;
} Camera;

typedef struct {
  sl_int num_triangles;
  sl_int num_lights;
  sl_int num_materials;
  sl_int max_depth;      /* scattering events, pbrt-v4 maxdepth (1 = direct light only) */
  sl_float4 env_radiance; /* radiance of rays that leave the scene without a map (--env-white); with one, its mean */
  sl_float4 scene_center; /* bounding sphere, for directional and environment lights */
  float scene_radius;
  float ray_epsilon;     /* offset along the geometric normal, scaled to the scene */
  sl_int env_light;      /* index of the environment Light, or -1 */
  sl_int rr_depth;       /* Russian roulette starts after this many bounces */
  sl_int env_width;      /* the environment map (--env, kernels/lights/environment.h): texels */
  sl_int env_height;     /*   across and down; 0 without a map (then env_radiance everywhere) */
  float env_rot_cos;     /* its turn about +Y (--env-rotate) */
  float env_rot_sin;
} SceneGlobals;

/* ---- film -------------------------------------------------------------------------- */

#define SL_GB_DELTA_CAMERA_VERTEX 1 /* the first hit is a delta (mirror/smooth glass) surface */
#define SL_GB_MISS 2                /* the camera ray left the scene */

/* First-hit G-buffer texel, written by the first camera pass. */
typedef struct {
  sl_int object;   /* -1 for a miss */
  sl_int material; /* -1 for a miss */
  float depth;     /* distance along the camera ray */
  sl_int flags;    /* SL_GB_* */
  sl_float4 normal; /* shading normal, xyz */
} GBufferTexel;

/* ---- sample source ----------------------------------------------------------------- */

/* Streams of the sample source: each path-construction decision draws from one stream at
 * a stable dimension index, so that an MMLT chain's primary-sample-space vector can feed
 * the same code. Dimension layout: kernels/sampling/dims.h. */
#define SL_STREAM_CAMERA 0
#define SL_STREAM_LIGHT 1
#define SL_STREAM_CONNECT 2
#define SL_NUM_STREAMS 3

/* 32-bit integer hash with good avalanche (Wellons' "lowbias32"). The counter-based
 * generator is built from it; the host uses the same function in tests. */
SL_INLINE sl_uint sl_hash_u32(sl_uint x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

/* Key of one path: seed, path index (pixel or light-path id) and sample index. */
SL_INLINE sl_uint sl_path_key(sl_uint seed, sl_uint path, sl_uint sample) {
  return sl_hash_u32(sl_hash_u32(sl_hash_u32(seed ^ 0x9e3779b9U) ^ path) ^ (sample * 0x85ebca6bU));
}

/* The uniform number in [0,1) of (path key, stream, dimension). 24 bits, so the
 * float conversion is exact and never rounds up to 1. */
SL_INLINE float sl_hash_uniform(sl_uint key, sl_int stream, sl_int dim) {
  sl_uint h = sl_hash_u32(key ^ sl_hash_u32(((sl_uint)stream << 24) ^ (sl_uint)dim ^ 0x68e31da4U));
  return (float)(h >> 8) * (1.0f / 16777216.0f);
}

/* ---- MMLT chains (kernels/mmlt.cl, src/render/mmlt.cpp) ---------------------------- */

/* One primary-sample-space coordinate of a chain, mutated lazily (kernels/sampling/
 * source_pss.h): `value` is current as of iteration `last_mod`; `backup` and
 * `backup_mod` hold what it was before this iteration touched it, for rejection. */
typedef struct {
  float value;
  sl_uint last_mod;
  float backup;
  sl_uint backup_mod;
} PssCoord;

/* Layout of a chain's coordinates: SL_NUM_STREAMS streams of `stride` coordinates each,
 * stride = 4 length + 6 for a chain of paths with `length` segments (sampling/dims.h:
 * the camera stream, the longest, reads up to dimension 4 length + 1). Coordinate i of a
 * chain is PssCoord coord_offset + i x coord_step: step 1 keeps a chain's coordinates
 * together (one chain's reads share cache lines); step n interleaves the n chains of one
 * length (coordinate i of neighbouring work items side by side: what a GPU's coalesced
 * loads want). src/render/mmlt_chains.cpp chooses; bench/RESULTS.md has the measurement. */
SL_INLINE sl_int sl_pss_stride(sl_int length) { return 4 * length + 6; }

/* Paths of up to this many segments are direct light (an emitter seen, or camera ->
 * surface -> emitter), as every method tags it: MMLT's chains of those lengths splat into
 * the direct layer, and --mmlt-light indirect starts one length above. */
#define SL_DIRECT_MAX_LENGTH 2

/* One Markov chain of the population. The host seeds `length`, `coord_offset`,
 * `bootstrap_index` and `key`; the kernels own the rest. */
typedef struct {
  sl_float4 current;       /* contribution of the current state (rgb), w = its target value */
  sl_int pixel;            /* pixel of the current state */
  sl_int length;           /* path segments of every state of this chain (its depth) */
  sl_int coord_offset;     /* first PssCoord of this chain */
  sl_int coord_step;       /* PssCoords from one of its coordinates to the next (below) */
  float large_sum;         /* sum of the targets of its large-step proposals: independent */
  float large_sum2;        /*   samples, so they refine b (and their squares its error) */
  sl_uint key;             /* seed of this chain's mutation numbers */
  sl_uint iteration;       /* accepted mutations: the clock of the lazy coordinates */
  sl_uint last_large;      /* iteration of the last accepted large step */
  sl_uint last_large_proposal; /* its proposal number (keys its numbers) */
  float pending;           /* weight of the current state not yet splatted (lazy splatting) */
  sl_uint large_proposed;
  sl_uint large_accepted;
  sl_uint small_proposed;
  sl_uint small_accepted;
  sl_uint rejection_run;   /* rejections in a row now */
  sl_uint max_rejection_run;
  sl_uint bootstrap_index; /* the bootstrap path the chain started from (replayed) */
  sl_uint pad[2];
} MmltChain;

#endif
