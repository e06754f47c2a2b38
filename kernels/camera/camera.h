/* The pinhole camera: rays through pixels, and the way back for light tracing.
 *
 * The image plane sits at distance 1 along `forward` and spans A = 4 tan_half_x tan_half_y.
 * Primary rays are uniform on that plane over the whole image (one light path per pixel
 * sample pairs with it), so the direction pdf is 1 / (A cos^3 theta). The importance of
 * the whole-image measurement, We = 1 / (A cos^4 theta), times the camera-side cosine of
 * the geometry term is that same number: light tracing multiplies by camera_pdf_dir. */
#ifndef SL_CAMERA_H
#define SL_CAMERA_H

/* Ray through image position (px + u.x, py + u.y), pixel (0,0) at the top left. */
inline float3 camera_direction(__constant Camera* c, float fx, float fy) {
  float sx = (2.0f * fx / (float)c->width - 1.0f) * c->tan_half_x;
  float sy = (1.0f - 2.0f * fy / (float)c->height) * c->tan_half_y;
  return normalize(f4to3(c->forward) + f4to3(c->right) * sx + f4to3(c->up) * sy);
}

/* Solid-angle pdf of a primary ray making angle acos(cos_theta) with the view axis. */
inline float camera_pdf_dir(__constant Camera* c, float cos_theta) {
  if (!(cos_theta > 0.0f)) return 0.0f;
  float area = 4.0f * c->tan_half_x * c->tan_half_y;
  return 1.0f / (area * cos_theta * cos_theta * cos_theta);
}

/* Where the point p projects: pixel index (row-major), the cosine to the view axis and
 * the squared distance. False when p is behind the camera or outside the image. */
inline bool camera_project(__constant Camera* c, float3 p, int* pixel, float* cos_theta, float* dist2) {
  float3 v = p - f4to3(c->position);
  float z = dot(v, f4to3(c->forward));
  if (!(z > 0.0f)) return false;
  float sx = dot(v, f4to3(c->right)) / (z * c->tan_half_x);
  float sy = dot(v, f4to3(c->up)) / (z * c->tan_half_y);
  float fx = (sx + 1.0f) * 0.5f * (float)c->width;
  float fy = (1.0f - sy) * 0.5f * (float)c->height;
  if (!(fx >= 0.0f && fx < (float)c->width && fy >= 0.0f && fy < (float)c->height)) return false;
  int ix = min((int)fx, c->width - 1), iy = min((int)fy, c->height - 1);
  *pixel = iy * c->width + ix;
  *dist2 = dot(v, v);
  *cos_theta = z * rsqrt(*dist2);
  return true;
}

#endif
