#include "accel/bvh.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cfloat>
#include <climits>
#include <cstring>
#include <stdexcept>

namespace selmlt {

namespace {

// The tree as Embree's callbacks build it, in Embree's thread-local memory.
struct BuildNode {
  bool leaf = false;
  // inner: up to SL_BVH_WIDTH children
  unsigned num_children = 0;
  BuildNode* child[SL_BVH_WIDTH] = {};
  RTCBounds bounds[SL_BVH_WIDTH];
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
  b->num_children = std::min(n, unsigned(SL_BVH_WIDTH));
  for (unsigned i = 0; i < b->num_children; ++i) b->child[i] = static_cast<BuildNode*>(children[i]);
}

void SetBounds(void* node, const RTCBounds** bounds, unsigned n, void*) {
  auto* b = static_cast<BuildNode*>(node);
  for (unsigned i = 0; i < n && i < SL_BVH_WIDTH; ++i) b->bounds[i] = *bounds[i];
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

// Units (16 bytes) per inner node in the node buffer.
constexpr int kNodeUnits = int(sizeof(BvhNode) / sizeof(sl_float4));
static_assert(sizeof(BvhNode) % sizeof(sl_float4) == 0, "BvhNode is a whole number of units");

float& Lane(sl_float4& v, int i) { return i == 0 ? v.x : i == 1 ? v.y : i == 2 ? v.z : v.w; }
int32_t& Lane(sl_int4& v, int i) { return i == 0 ? v.x : i == 1 ? v.y : i == 2 ? v.z : v.w; }

// Lane i of node n: box b and encoded child.
void SetLane(BvhNode& n, int i, const RTCBounds& b, int32_t child) {
  Lane(n.min_x, i) = b.lower_x;
  Lane(n.min_y, i) = b.lower_y;
  Lane(n.min_z, i) = b.lower_z;
  Lane(n.max_x, i) = b.upper_x;
  Lane(n.max_y, i) = b.upper_y;
  Lane(n.max_z, i) = b.upper_z;
  Lane(n.child, i) = child;
}

// A node with every lane unused. The empty box (min > max) alone would not keep a ray
// out, since the slab test of an inverted box still overlaps for rays along an axis; the
// traversal skips SL_BVH_EMPTY lanes by their child code.
BvhNode EmptyNode() {
  BvhNode n{};
  RTCBounds e{FLT_MAX, FLT_MAX, FLT_MAX, 0, -FLT_MAX, -FLT_MAX, -FLT_MAX, 0};
  for (int i = 0; i < SL_BVH_WIDTH; ++i) SetLane(n, i, e, SL_BVH_EMPTY);
  return n;
}

// Appends a leaf's block to `units` (see BvhNode in device_types.h): one header unit
// (int4: first triangle in BVH order, count, 0, 0), then per group of four triangles nine
// units, the v0.x .. e2.z of the group's triangles as float4 rows (lane j = triangle 4g+j),
// so that the kernels test four triangles with float4 arithmetic and no transposition.
// Lanes past the count hold the zero triangle: det = 0 there, which the test rejects.
void AppendLeaf(std::vector<sl_float4>& units, unsigned first, const unsigned* ids, unsigned count,
                const std::vector<Triangle>& tris) {
  sl_int4 header{int32_t(first), int32_t(count), 0, 0};
  sl_float4 h;
  std::memcpy(&h, &header, sizeof h);
  units.push_back(h);
  for (unsigned g = 0; g < count; g += 4) {
    sl_float4 rows[9] = {};
    for (unsigned j = 0; j < 4 && g + j < count; ++j) {
      const Triangle& t = tris[ids[g + j]];
      const sl_float4* src[3] = {&t.v0, &t.e1, &t.e2};
      for (int v = 0; v < 3; ++v) {
        Lane(rows[3 * v + 0], int(j)) = src[v]->x;
        Lane(rows[3 * v + 1], int(j)) = src[v]->y;
        Lane(rows[3 * v + 2], int(j)) = src[v]->z;
      }
    }
    units.insert(units.end(), rows, rows + 9);
  }
}

struct Flattener {
  Bvh& out;
  const std::vector<Triangle>& tris;
  std::vector<BvhNode> inner;    // inner nodes; child codes provisional (see Finish)
  std::vector<sl_float4> leafs;  // leaf blocks

  // The provisional child code of `c`: an inner node's index in `inner`, or ~(offset of
  // its block in `leafs`) for a leaf, whose triangle range is appended to the order.
  // `pending`: how many siblings the traversal may have on its stack above this child.
  int32_t Child(const BuildNode* c, int depth, int pending) {
    if (c->leaf) {
      auto* leaf = static_cast<const LeafNode*>(c);
      size_t first = out.order.size();
      size_t offset = leafs.size();
      AppendLeaf(leafs, unsigned(first), leaf->ids, leaf->count, tris);
      for (unsigned i = 0; i < leaf->count; ++i) out.order.push_back(int(leaf->ids[i]));
      out.leaves++;
      out.depth = std::max(out.depth, depth + 1);
      out.stack_need = std::max(out.stack_need, pending);
      return ~int32_t(offset);
    }
    return Inner(c, depth + 1, pending);
  }

  int Inner(const BuildNode* b, int depth, int pending) {
    int slot = int(inner.size());
    inner.push_back(EmptyNode());
    out.depth = std::max(out.depth, depth);
    // Visiting one child leaves at most the other num_children - 1 on the stack.
    int below = pending + int(b->num_children) - 1;
    for (unsigned i = 0; i < b->num_children; ++i) {
      int32_t code = Child(b->child[i], depth, below);
      SetLane(inner[slot], int(i), b->bounds[i], code);  // inner may have moved
    }
    return slot;
  }

  // Lays out the buffer: the inner nodes (unit offset kNodeUnits x index), then the leaf
  // blocks, and rewrites the child codes as unit offsets.
  void Finish() {
    // Child codes are unit offsets (a leaf's as ~offset): the buffer must stay below 2^31 units.
    if (inner.size() * kNodeUnits + leafs.size() >= size_t(INT32_MAX))
      throw std::runtime_error("BVH: too many triangles for the node buffer");
    const int32_t leaf_base = int32_t(inner.size()) * kNodeUnits;
    std::vector<sl_float4> units(static_cast<size_t>(leaf_base));
    for (BvhNode& n : inner) {
      for (int i = 0; i < SL_BVH_WIDTH; ++i) {
        int32_t& c = Lane(n.child, i);
        if (c == SL_BVH_EMPTY) continue;
        c = c >= 0 ? c * kNodeUnits : ~(leaf_base + ~c);
      }
    }
    std::memcpy(units.data(), inner.data(), inner.size() * sizeof(BvhNode));
    units.insert(units.end(), leafs.begin(), leafs.end());
    out.inner_nodes = int(inner.size());
    out.nodes.assign((units.size() + kNodeUnits - 1) / kNodeUnits, BvhNode{});
    std::memcpy(out.nodes.data(), units.data(), units.size() * sizeof(sl_float4));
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
  args.maxBranchingFactor = SL_BVH_WIDTH;
  // The kernels' traversal stack holds SL_STACK_SIZE (96) entries, and a ray pushes at
  // most SL_BVH_WIDTH - 1 of them per level: 32 levels of 4 fit.
  args.maxDepth = 32;
  // The kernels test a leaf's triangles four at a time (one float4 group): a leaf of one
  // to four triangles costs one intersection in the SAH, as in Embree's own BVH4 over
  // Triangle4 leaves. Costing each triangle (block size 1) made leaves of 1.5 triangles
  // on average, so the groups ran mostly empty and the trees were deeper.
  args.sahBlockSize = 4;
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
  Flattener f{out, tris, {}, {}};
  if (root->leaf) {
    // A single leaf: the root holds it in lane 0, the other lanes empty.
    f.inner.push_back(EmptyNode());
    int32_t code = f.Child(root, 0, 0);
    SetLane(f.inner[0], 0, LeafBounds(static_cast<LeafNode*>(root), tris), code);
  } else {
    f.Inner(root, 1, 0);
  }
  f.Finish();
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
