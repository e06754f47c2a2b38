/* Every member of every struct the device reads (include/selmlt/device_types.h), as an
 * X-macro list that both the host test and the probe kernel expand. */
#ifndef SL_LAYOUT_FIELDS_H
#define SL_LAYOUT_FIELDS_H
#define SL_LAYOUT_FIELDS(X)                                                                    \
  X(BvhNode, min_x) X(BvhNode, min_y) X(BvhNode, min_z) X(BvhNode, max_x) X(BvhNode, max_y)    \
  X(BvhNode, max_z) X(BvhNode, child)                                                          \
  X(Triangle, v0) X(Triangle, e1) X(Triangle, e2)                                              \
  X(TriangleInfo, v) X(TriangleInfo, material) X(TriangleInfo, object) X(TriangleInfo, light)  \
  X(TriangleInfo, flags) X(TriangleInfo, area)                                                 \
  X(Vertex, normal) X(Vertex, tangent) X(Vertex, uv)                                           \
  X(TextureRef, texture) X(TextureRef, texcoord) X(TextureRef, scale) X(TextureRef, rotation)  \
  X(TextureRef, offset) X(TextureRef, uv_scale)                                                \
  X(Material, base_color) X(Material, emission) X(Material, specular) X(Material, sigma_a)     \
  X(Material, sheen) X(Material, anisotropy)                                                   \
  X(Material, metallic) X(Material, roughness) X(Material, ior) X(Material, transmission)      \
  X(Material, clearcoat) X(Material, clearcoat_roughness) X(Material, alpha_cutoff)            \
  X(Material, flags) X(Material, tex) X(Material, dispersion)                                  \
  X(TextureInfo, offset) X(TextureInfo, width) X(TextureInfo, height) X(TextureInfo, flags)    \
  X(Light, type) X(Light, triangle) X(Light, two_sided) X(Light, pdf_select) X(Light, position) \
  X(Light, direction) X(Light, radiance) X(Light, cos_inner) X(Light, cos_outer) X(Light, area) \
  X(Light, power)                                                                              \
  X(Camera, position) X(Camera, right) X(Camera, up) X(Camera, forward) X(Camera, tan_half_x)  \
  X(Camera, tan_half_y) X(Camera, width) X(Camera, height)                                     \
  X(SceneGlobals, num_triangles) X(SceneGlobals, num_lights) X(SceneGlobals, num_materials)    \
  X(SceneGlobals, max_depth) X(SceneGlobals, env_radiance) X(SceneGlobals, scene_center)       \
  X(SceneGlobals, scene_radius) X(SceneGlobals, ray_epsilon) X(SceneGlobals, env_light)        \
  X(SceneGlobals, rr_depth) X(SceneGlobals, env_width) X(SceneGlobals, env_height)             \
  X(SceneGlobals, env_rot_cos) X(SceneGlobals, env_rot_sin)                                    \
  X(GBufferTexel, object) X(GBufferTexel, material) X(GBufferTexel, depth)                     \
  X(GBufferTexel, flags) X(GBufferTexel, normal)                                              \
  X(PssCoord, value) X(PssCoord, last_mod) X(PssCoord, backup) X(PssCoord, backup_mod)         \
  X(MmltChain, current) X(MmltChain, pixel) X(MmltChain, length) X(MmltChain, coord_offset) X(MmltChain, coord_step)    \
  X(MmltChain, large_sum) X(MmltChain, large_sum2) X(MmltChain, key) X(MmltChain, iteration) X(MmltChain, last_large) X(MmltChain, last_large_proposal) \
  X(MmltChain, pending) X(MmltChain, large_proposed) X(MmltChain, large_accepted)              \
  X(MmltChain, small_proposed) X(MmltChain, small_accepted) X(MmltChain, rejection_run)        \
  X(MmltChain, max_rejection_run) X(MmltChain, bootstrap_index) X(MmltChain, pad)
#define SL_LAYOUT_STRUCTS(X) \
  X(BvhNode) X(Triangle) X(TriangleInfo) X(Vertex) X(TextureRef) X(Material) X(TextureInfo) X(Light) X(Camera) \
  X(SceneGlobals) X(GBufferTexel) X(PssCoord) X(MmltChain)
#endif
