/* The scene as kernels see it: the device buffers of src/render/device_scene.cpp.
 *
 * OpenCL 1.2 kernels take buffers one by one, so every kernel that reads the scene takes
 * SL_SCENE_PARAMS and gathers them with SL_SCENE_INIT into one private SceneData. */
#ifndef SL_SCENE_H
#define SL_SCENE_H

typedef struct {
  __global const BvhNode* nodes;
  __global const Triangle* tris;
  __global const TriangleInfo* tri_info;
  __global const Vertex* verts;
  __global const Material* mats;
  __global const TextureInfo* tex_info;
  __global const uint* texels;
  __global const Light* lights;
  __global const float* light_cdf; /* num_lights + 1 entries, cdf[0] = 0, cdf[n] = 1 */
  __global const float* env;       /* the environment map and its cdfs (lights/environment.h) */
  __constant SceneGlobals* g;
  __constant Camera* cam;
} SceneData;

#define SL_SCENE_PARAMS                                                                  \
  __global const BvhNode *sl_nodes, __global const Triangle *sl_tris,                   \
      __global const TriangleInfo *sl_tri_info, __global const Vertex *sl_verts,        \
      __global const Material *sl_mats, __global const TextureInfo *sl_tex_info,        \
      __global const uint *sl_texels, __global const Light *sl_lights,                  \
      __global const float *sl_light_cdf, __global const float *sl_env,                 \
      __constant SceneGlobals *sl_globals,                                              \
      __constant Camera *sl_camera

#define SL_SCENE_INIT(s)        \
  SceneData s;                  \
  s.nodes = sl_nodes;           \
  s.tris = sl_tris;             \
  s.tri_info = sl_tri_info;     \
  s.verts = sl_verts;           \
  s.mats = sl_mats;             \
  s.tex_info = sl_tex_info;     \
  s.texels = sl_texels;         \
  s.lights = sl_lights;         \
  s.light_cdf = sl_light_cdf;   \
  s.env = sl_env;               \
  s.g = sl_globals;             \
  s.cam = sl_camera

#endif
