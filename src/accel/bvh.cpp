#include "accel/bvh.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cfloat>
#include <stdexcept>

namespace selmlt {

namespace {

// The tree as Embree's callbacks build it, in Embree's thread-local memory.
struct BuildNode {
  bool leaf = false;
  // inner
  BuildNode* child[2] = {nullptr, nullptr};
  RTCBounds bounds[2];
  // leaf
  unsigned first = 0, count = 0;  // range in the leaf-id list
};

struct LeafNode : BuildNode {
  unsigned ids[16];
};

void* CreateNode(RTCThreadLocalAllocator alloc, unsigned num_children, void*) {
  void* mem = rtcThreadLocalAlloc(alloc, sizeof(BuildNode), 16);
  return new (mem) BuildNode();
}

void SetChildren(void* node, void** children, unsigned n, void*) {
  auto* b = static_cast<BuildNode*>(node);
  for (unsigned i = 0; i < n && i < 2; ++i) b->child[i] = static_cast<BuildNode*>(children[i]);
}

void SetBounds(void* node, const RTCBounds** bounds, unsigned n, void*) {
  auto* b = static_cast<BuildNode*>(node);
  for (unsigned i = 0; i < n && i < 2; ++i) b->bounds[i] = *bounds[i];
}

void* CreateLeaf(RTCThreadLocalAllocator alloc, const RTCBuildPrimitive* prims, size_t n, void*) {
  void* mem = rtcThreadLocalAlloc(alloc, sizeof(LeafNode), 16);
  auto* leaf = new (mem) LeafNode();
  leaf->leaf = true;
  leaf->count = unsigned(std::min<size_t>(n, 16));
  for (unsigned i = 0; i < leaf->count; ++i) leaf->ids[i] = prims[i].primID;
  return leaf;
}

RTCBounds LeafBounds(const LeafNode* leaf, const std::vector<Triangle>& tris) {
  RTCBounds b{FLT_MAX, FLT_MAX, FLT_MAX, 0, -FLT_MAX, -FLT_MAX, -FLT_MAX, 0};
  for (unsigned i = 0; i < leaf->count; ++i) {
    const Triangle& t = tris[leaf->ids[i]];
    float p[3][3] = {{t.v0.x, t.v0.y, t.v0.z},
                     {t.v0.x + t.e1.x, t.v0.y + t.e1.y, t.v0.z + t.e1.z},
                     {t.v0.x + t.e2.x, t.v0.y + t.e2.y, t.v0.z + t.e2.z}};
    for (auto& v : p) {
      b.lower_x = std::min(b.lower_x, v[0]);
      b.lower_y = std::min(b.lower_y, v[1]);
      b.lower_z = std::min(b.lower_z, v[2]);
      b.upper_x = std::max(b.upper_x, v[0]);
      b.upper_y = std::max(b.upper_y, v[1]);
      b.upper_z = std::max(b.upper_z, v[2]);
    }
  }
  return b;
}

void SetBox(float* mn, float* mx, const RTCBounds& b) {
  mn[0] = b.lower_x;
  mn[1] = b.lower_y;
  mn[2] = b.lower_z;
  mx[0] = b.upper_x;
  mx[1] = b.upper_y;
  mx[2] = b.upper_z;
}

struct Flattener {
  Bvh& out;
  const std::vector<Triangle>& tris;

  // Writes child `c` of flat node `slot`: a leaf gets its triangle range appended to
  // the order, an inner node gets a new slot and is flattened recursively.
  void Child(int slot, int side, const BuildNode* c, const RTCBounds& box, int depth) {
    int index, count;
    if (c->leaf) {
      auto* leaf = static_cast<const LeafNode*>(c);
      index = int(out.order.size());
      count = int(leaf->count);
      for (unsigned i = 0; i < leaf->count; ++i) out.order.push_back(int(leaf->ids[i]));
      out.leaves++;
      out.depth = std::max(out.depth, depth + 1);
    } else {
      index = Inner(c, depth + 1);
      count = 0;
    }
    BvhNode& n = out.nodes[slot];
    if (side == 0) {
      SetBox(n.lmin, n.lmax, box);
      n.left = index;
      n.left_count = count;
    } else {
      SetBox(n.rmin, n.rmax, box);
      n.right = index;
      n.right_count = count;
    }
  }

  int Inner(const BuildNode* b, int depth) {
    int slot = int(out.nodes.size());
    out.nodes.push_back(BvhNode{});
    out.depth = std::max(out.depth, depth);
    for (int side = 0; side < 2; ++side) Child(slot, side, b->child[side], b->bounds[side], depth);
    return slot;
  }
};

}  // namespace

Bvh BuildBvh(const std::vector<Triangle>& tris, int max_leaf_size) {
  if (tris.empty()) throw std::runtime_error("BVH over no triangles");
  max_leaf_size = std::clamp(max_leaf_size, 1, 16);
  RTCDevice device = rtcNewDevice(nullptr);
  if (!device) throw std::runtime_error("Embree device creation failed");
  std::vector<RTCBuildPrimitive> prims(tris.size());
  for (size_t i = 0; i < tris.size(); ++i) {
    const Triangle& t = tris[i];
    float x[3] = {t.v0.x, t.v0.x + t.e1.x, t.v0.x + t.e2.x};
    float y[3] = {t.v0.y, t.v0.y + t.e1.y, t.v0.y + t.e2.y};
    float z[3] = {t.v0.z, t.v0.z + t.e1.z, t.v0.z + t.e2.z};
    RTCBuildPrimitive& p = prims[i];
    p.lower_x = std::min({x[0], x[1], x[2]});
    p.lower_y = std::min({y[0], y[1], y[2]});
    p.lower_z = std::min({z[0], z[1], z[2]});
    p.upper_x = std::max({x[0], x[1], x[2]});
    p.upper_y = std::max({y[0], y[1], y[2]});
    p.upper_z = std::max({z[0], z[1], z[2]});
    p.geomID = 0;
    p.primID = unsigned(i);
  }
  RTCBVH bvh = rtcNewBVH(device);
  RTCBuildArguments args = rtcDefaultBuildArguments();
  args.byteSize = sizeof(args);
  args.buildFlags = RTC_BUILD_FLAG_NONE;
  args.buildQuality = RTC_BUILD_QUALITY_HIGH;
  args.maxBranchingFactor = 2;
  args.maxDepth = 48;  // the kernels' traversal stack holds 64 entries
  args.sahBlockSize = 1;
  args.minLeafSize = 1;
  args.maxLeafSize = unsigned(max_leaf_size);
  args.traversalCost = 1.0f;
  args.intersectionCost = 1.0f;
  args.bvh = bvh;
  args.primitives = prims.data();
  args.primitiveCount = prims.size();
  args.primitiveArrayCapacity = prims.size();  // no spatial splits: each triangle once
  args.createNode = CreateNode;
  args.setNodeChildren = SetChildren;
  args.setNodeBounds = SetBounds;
  args.createLeaf = CreateLeaf;
  args.splitPrimitive = nullptr;
  args.buildProgress = nullptr;
  args.userPtr = nullptr;
  auto* root = static_cast<BuildNode*>(rtcBuildBVH(&args));
  if (!root) {
    rtcReleaseBVH(bvh);
    rtcReleaseDevice(device);
    throw std::runtime_error("Embree BVH build failed");
  }

  Bvh out;
  out.order.reserve(tris.size());
  Flattener f{out, tris};
  if (root->leaf) {
    // A single leaf: the root's two children are the same leaf. Testing its triangles
    // twice changes nothing (a hit must be strictly closer to replace the first), and
    // the traversal needs no special case for an empty child.
    out.nodes.push_back(BvhNode{});
    f.Child(0, 0, root, LeafBounds(static_cast<LeafNode*>(root), tris), 0);
    BvhNode& n = out.nodes[0];
    std::copy(n.lmin, n.lmin + 3, n.rmin);
    std::copy(n.lmax, n.lmax + 3, n.rmax);
    n.right = n.left;
    n.right_count = n.left_count;
  } else {
    f.Inner(root, 1);
  }
  rtcReleaseBVH(bvh);
  rtcReleaseDevice(device);
  if (out.order.size() != tris.size()) throw std::runtime_error("BVH lost triangles");
  return out;
}

void ApplyBvhOrder(Scene& scene, const Bvh& bvh) {
  size_t n = bvh.order.size();
  std::vector<Triangle> tris(n);
  std::vector<TriangleInfo> info(n);
  std::vector<int> new_index(n);
  for (size_t i = 0; i < n; ++i) {
    tris[i] = scene.triangles[bvh.order[i]];
    info[i] = scene.triangle_info[bvh.order[i]];
    new_index[bvh.order[i]] = int(i);
  }
  scene.triangles.swap(tris);
  scene.triangle_info.swap(info);
  for (Light& l : scene.lights)
    if (l.type == SL_LIGHT_TRIANGLE) l.triangle = new_index[l.triangle];
}

}  // namespace selmlt
