// The scene in device memory: one buffer per array of selmlt::Scene, in the order the
// kernels' SL_SCENE_PARAMS take them (kernels/scene/scene.h).
#pragma once

#include "accel/bvh.h"
#include "cl/device.h"

#include <selmlt/scene.h>

namespace selmlt {

struct DeviceScene {
  cl::Buffer nodes, tris, tri_info, verts, mats, tex_info, texels, lights, light_cdf, env, globals, camera;
  size_t bytes = 0;

  // Sets the scene's buffers as kernel arguments first .. first+11; returns the next index.
  int SetArgs(cl::Kernel& k, int first = 0) const;
};

// Uploads a scene that is already in BVH order.
DeviceScene UploadScene(DeviceContext& dc, const Scene& scene, const Bvh& bvh);

// The light-selection cdf of the lights' pdf_select (num_lights + 1 entries).
std::vector<float> LightCdf(const Scene& scene);

}  // namespace selmlt
