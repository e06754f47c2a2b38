// tinygltf's implementation compiled into the fuzz target (instead of Debian's
// libtinygltf.so), so that the sanitizers and the fuzzer's coverage see the parser too.
// The same header, so the same version as the renderer's.
#define TINYGLTF_IMPLEMENTATION
#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <tiny_gltf.h>
