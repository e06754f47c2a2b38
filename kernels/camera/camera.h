/* The pinhole camera: rays through pixels (and, for light tracing, the way back). */
#ifndef SL_CAMERA_H
#define SL_CAMERA_H

/* Ray through image position (px + u.x, py + u.y), pixel (0,0) at the top left. */
inline float3 camera_direction(__constant Camera* c, float fx, float fy) {
  float sx = (2.0f * fx / (float)c->width - 1.0f) * c->tan_half_x;
  float sy = (1.0f - 2.0f * fy / (float)c->height) * c->tan_half_y;
  return normalize(f4to3(c->forward) + f4to3(c->right) * sx + f4to3(c->up) * sy);
}

#endif
