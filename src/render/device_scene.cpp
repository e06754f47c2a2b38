#include "render/device_scene.h"

#include "cl/device_calls.h"

namespace selmlt {

namespace {
// A read-only buffer holding `v`; an empty array still gets a small buffer so that every
// kernel argument is valid.
template <class T>
cl::Buffer Upload(DeviceContext& dc, const std::vector<T>& v, size_t* bytes, const char* what) {
  size_t size = std::max<size_t>(v.size() * sizeof(T), 16);
  cl::Buffer b = AllocateBuffer(dc, CL_MEM_READ_ONLY, size, std::string("the scene's ") + what, nullptr);
  try {
    if (!v.empty()) dc.queue.enqueueWriteBuffer(b, CL_TRUE, 0, v.size() * sizeof(T), v.data());
  } catch (const cl::Error& e) {
    throw ClFailure(std::string("uploading the scene's ") + what + " (" + std::to_string(size >> 10) + " KiB)", e);
  }
  *bytes += size;
  return b;
}
}  // namespace

std::vector<float> LightCdf(const Scene& scene) {
  std::vector<float> cdf(scene.lights.size() + 1, 0.f);
  double acc = 0;
  for (size_t i = 0; i < scene.lights.size(); ++i) {
    acc += scene.lights[i].pdf_select;
    cdf[i + 1] = float(acc);
  }
  if (!scene.lights.empty()) cdf.back() = 1.0f;
  return cdf;
}

DeviceScene UploadScene(DeviceContext& dc, const Scene& scene, const Bvh& bvh) {
  DeviceScene d;
  d.nodes = Upload(dc, bvh.nodes, &d.bytes, "BVH nodes");
  d.tris = Upload(dc, scene.triangles, &d.bytes, "triangles");
  d.tri_info = Upload(dc, scene.triangle_info, &d.bytes, "triangle data");
  d.verts = Upload(dc, scene.vertices, &d.bytes, "vertices");
  d.mats = Upload(dc, scene.materials, &d.bytes, "materials");
  d.tex_info = Upload(dc, scene.textures, &d.bytes, "texture table");
  d.texels = Upload(dc, scene.texels, &d.bytes, "texels");
  d.lights = Upload(dc, scene.lights, &d.bytes, "lights");
  d.light_cdf = Upload(dc, LightCdf(scene), &d.bytes, "light cdf");
  d.env = Upload(dc, scene.env_map, &d.bytes, "environment map");
  d.globals = Upload(dc, std::vector<SceneGlobals>{scene.globals}, &d.bytes, "globals");
  d.camera = Upload(dc, std::vector<Camera>{scene.camera}, &d.bytes, "camera");
  return d;
}

int DeviceScene::SetArgs(cl::Kernel& k, int i) const {
  for (const cl::Buffer* b : {&nodes, &tris, &tri_info, &verts, &mats, &tex_info, &texels, &lights, &light_cdf,
                              &env, &globals, &camera})
    k.setArg(i++, *b);
  return i;
}

}  // namespace selmlt
