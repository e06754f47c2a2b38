// Loading a scene from bytes in memory, and the limits past which a scene is refused as
// absurd (private to the renderer and its tests; the fuzz target uses smaller limits so
// that it finds bugs rather than the memory limit).
#pragma once

#include <selmlt/scene.h>

#include <cstddef>
#include <string>

namespace selmlt {

// Sizes past which a scene is refused with a SceneError before anything that large is
// allocated. The defaults fit a 24 GiB machine with room to spare.
struct LoadLimits {
  size_t max_file_bytes = (size_t(1) << 32) - 1;  // glTF binary's own limit (32-bit lengths)
  size_t max_accessor_count = size_t(1) << 28;    // elements in one accessor
  size_t max_vertices = size_t(1) << 27;          // after instancing, all meshes
  size_t max_triangles = size_t(1) << 27;         // after instancing, all meshes
  size_t max_node_instances = size_t(1) << 22;    // nodes reached through the node graph
  int max_texture_size = 16384;                   // width and height of one image
  size_t max_texels = (size_t(1) << 31) - 1;      // all textures together
};

// Loads a .gltf (JSON) or .glb (chosen by the magic bytes) held in memory. `name` stands
// for the file in messages. External URIs (buffers, images) are read relative to
// `base_dir`; with an empty `base_dir` no file is read and such URIs are errors.
Scene LoadSceneFromMemory(const std::string& name, const unsigned char* data, size_t size,
                          const LoadOptions& options, const std::string& base_dir = "",
                          const LoadLimits& limits = LoadLimits{});

// LoadScene with explicit limits.
Scene LoadSceneWithLimits(const std::string& path, const LoadOptions& options,
                          const LoadLimits& limits);

}  // namespace selmlt
