/* Included first by every program: the shared host/device structs and the kernel-side
 * building blocks, in dependency order. */
#ifndef SL_PRELUDE_H
#define SL_PRELUDE_H
#include "selmlt/device_types.h"
#include "common/math.h"
#include "sampling/dims.h"
#include "sampling/sampling.h"
#include "scene/scene.h"
#include "scene/texture.h"
#include "scene/traverse.h"
#include "bsdf/bsdf.h"
#include "scene/surface.h"
#include "lights/environment.h"
#include "lights/lights.h"
#include "camera/camera.h"
#endif
