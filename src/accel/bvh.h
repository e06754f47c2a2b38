// BVH construction: Embree's rtcBuildBVH (SAH, high quality) builds the tree, which is
// flattened into the four-children-per-node layout the kernels traverse (BvhNode).
#pragma once

#include <selmlt/scene.h>

#include <vector>

namespace selmlt {

// Entries of the kernels' traversal stack (SL_STACK_SIZE in kernels/scene/traverse.h).
constexpr int kBvhStackSize = 96;

struct Bvh {
  // The node buffer the kernels read, in BvhNode-sized slots: the inner nodes (root
  // first), then the leaf blocks; child codes are offsets in 16-byte units (see BvhNode
  // in device_types.h). Uploaded as it is.
  std::vector<BvhNode> nodes;
  int inner_nodes = 0;         // inner nodes at the start of `nodes`
  std::vector<int> order;      // order[i] = load-order index of the i-th triangle in BVH order
  int depth = 0;               // longest root-to-leaf path, in nodes
  int leaves = 0;
  int stack_need = 0;          // most entries a traversal can have on its stack
};

// Builds over the scene's triangles (load order). max_leaf_size: triangles per leaf.
Bvh BuildBvh(const std::vector<Triangle>& triangles, int max_leaf_size = 4);

// Puts the scene's triangles, their shading data and the lights' triangle indices into
// BVH order, so that leaf ranges index them directly.
void ApplyBvhOrder(Scene& scene, const Bvh& bvh);

}  // namespace selmlt
