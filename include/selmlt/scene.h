// The scene as the renderer holds it: flat arrays the device reads as they are, plus what
// a person needs to know about them (names, features, warnings).
#pragma once

#include <selmlt/device_types.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace selmlt {

// A scene the renderer refuses. The message is one line naming the file and the problem.
struct SceneError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Features a scene uses; each one becomes a kernel build option (SL_FEATURE_*), so a
// scene without, say, textures gets a program with the texture code compiled away.
enum Feature : unsigned {
  kFeatureTextures = 1u << 0,
  kFeatureNormalMaps = 1u << 1,
  kFeatureTransmission = 1u << 2,
  kFeatureVolume = 1u << 3,
  kFeatureClearcoat = 1u << 4,
  kFeaturePunctualLights = 1u << 5,
  kFeatureAlphaMask = 1u << 6,
  kFeatureEnvironment = 1u << 7,
  kFeatureSpecular = 1u << 8,   // KHR_materials_specular other than the defaults
  kFeatureMetal = 1u << 9,      // any metallic > 0
  kFeatureThinShades = 1u << 10,  // a thin-walled transmissive material smooth enough for delta transmission
  kFeatureEnvMap = 1u << 11,      // an environment map (--env); kFeatureEnvironment is set with it
  kFeatureAnisotropy = 1u << 12,  // KHR_materials_anisotropy with a strength > 0 (factor or texture)
  kFeatureSheen = 1u << 13,       // KHR_materials_sheen with a colour > 0 (factor or texture)
  kFeatureDispersion = 1u << 14,  // KHR_materials_dispersion on a transmissive volume (SL_MAT_DISPERSIVE)
};
std::string FeatureNames(unsigned features);    // "textures normal_maps ..." or "none"
std::string FeatureDefines(unsigned features);  // "-DSL_FEATURE_TEXTURES ..." for the build
struct Scene;
// Whether every material is Lambertian: no metal, transmission, clearcoat or sheen, and
// specularFactor 0 (no dielectric layer over the base). The BSDF is then base / pi.
bool EveryMaterialLambertian(const Scene& scene);
// The kernel build options of a scene: FeatureDefines, and -DSL_LAMBERTIAN_ONLY where
// EveryMaterialLambertian (kernels/bsdf/bsdf.h then skips the lobe machinery).
std::string KernelDefines(const Scene& scene);

struct ObjectInfo {
  std::string name;  // glTF node name (or mesh name, or "node<N>")
  std::string mesh;  // glTF mesh name
  int material = -1; // material of the primitive
};

// An equirectangular image (RGB, row 0 at +Y), for AddEnvironmentMap.
struct EnvImage {
  int width = 0, height = 0;
  std::vector<float> rgb;
};

// Reads an environment map (EXR, HDR or any format OpenImageIO reads). Throws ImageError,
// one line naming the file, when it cannot be read, is not twice as wide as high, or has
// a NaN, infinite or negative texel. (In src/image: the loader itself reads no image files,
// so its fuzz target needs no OpenImageIO.)
EnvImage ReadEnvironmentMap(const std::string& path);

struct LoadOptions {
  bool env_white = false;  // add a uniform white environment (and allow no emitter)
  int camera = 0;          // index among the glTF cameras reached by the scene's nodes
  int width = 0, height = 0;  // 0: from the camera's aspect ratio (default 512 wide)
  std::shared_ptr<const EnvImage> env_map;  // light the scene with this map (and allow no emitter)
  std::string env_name;    // where the map came from, for messages
  float env_strength = 1;  // the map's radiance scale
  float env_rotate = 0;    // its turn about +Y in degrees (right-handed: -Z towards -X)
};

struct Scene {
  std::string path;  // the file it came from

  // Triangles in load order (the BVH builder reorders them into bvh order).
  std::vector<Triangle> triangles;
  std::vector<TriangleInfo> triangle_info;
  std::vector<Vertex> vertices;
  std::vector<Material> materials;
  std::vector<std::string> material_names;
  std::vector<TextureInfo> textures;
  std::vector<sl_uint> texels;  // RGBA8, R in the low byte
  std::vector<Light> lights;     // TriangleInfo::light and Light::triangle refer to load order
  std::vector<float> env_map;    // the environment map's texels and cdfs (kernels/lights/environment.h)
  std::vector<ObjectInfo> objects;

  Camera camera{};
  SceneGlobals globals{};
  unsigned features = 0;

  float bounds_min[3] = {0, 0, 0}, bounds_max[3] = {0, 0, 0};
  std::vector<std::string> warnings;            // said once each on stderr by the app
  std::vector<std::string> unsupported_extensions;  // used but ignored (in warnings too)
  bool default_camera = false;                  // no glTF camera: framed from the bounds
};

// Loads a .gltf or .glb, validates and repairs it, and fills every array above with
// lights, camera and globals set up. Throws SceneError on anything it cannot render.
Scene LoadScene(const std::string& path, const LoadOptions& options);

// Adds the environment light of `image` x strength, turned by rotate_deg about +Y: the
// map and its sampling tables (scene.env_map), the globals that describe it, an
// SL_LIGHT_ENVIRONMENT light whose radiance is the map's mean (its power for light
// selection), and the features. Throws SceneError (naming `what`) for a black map. Call
// FinalizeLights after it.
void AddEnvironmentMap(Scene& scene, const EnvImage& image, float strength, float rotate_deg,
                       const std::string& what);

// Sets lights' selection probabilities in proportion to their power and the globals
// that depend on lights and bounds. Called by LoadScene; exposed for scene builders in
// tests.
void FinalizeLights(Scene& scene);

}  // namespace selmlt
