/* Stable dimension indices of every random decision, per stream.
 *
 * The path code asks the sample source for (stream, dimension); the same decision gets
 * the same index whatever the method, so an MMLT chain's primary-sample-space vector
 * (which stores the same streams) drives the same code. Per-vertex decisions use a
 * fixed stride so that the index does not depend on what earlier vertices did. */
#ifndef SL_DIMS_H
#define SL_DIMS_H

/* SL_STREAM_CAMERA: the camera sub-path. */
#define SL_DIM_PIXEL 0        /* 2: position inside the pixel (MMLT: on the whole film) */
#define SL_DIM_CAMERA_VERTEX 2 /* first per-vertex dimension */
#define SL_CAMERA_STRIDE 4     /* per vertex: lobe, direction (2), russian roulette */
#define SL_DIM_LOBE 0
#define SL_DIM_DIRECTION 1
#define SL_DIM_RR 3

/* SL_STREAM_LIGHT: the light sub-path. */
#define SL_DIM_LIGHT_SELECT 0  /* 1: which light */
#define SL_DIM_LIGHT_POS 1     /* 2: point on the light */
#define SL_DIM_LIGHT_DIR 3     /* 2: direction of emission */
#define SL_DIM_LIGHT_VERTEX 5  /* first per-vertex dimension, stride as the camera's */
#define SL_LIGHT_STRIDE 4

/* SL_STREAM_CONNECT: connections (next-event estimation, strategy choice). */
#define SL_CONNECT_STRIDE 4    /* per vertex: light select, point on light (2), spare */
#define SL_DIM_NEE_SELECT 0
#define SL_DIM_NEE_POS 1
#define SL_DIM_STRATEGY 3      /* vertex 0's spare: MMLT's choice of strategy (integrators/mmlt_path.h) */
#define SL_DIM_WAVELENGTH 3    /* vertex 1's spare: the sample's wavelength (integrators/dispersion.h) */

inline int camera_dim(int vertex, int offset) { return SL_DIM_CAMERA_VERTEX + vertex * SL_CAMERA_STRIDE + offset; }
inline int light_dim(int vertex, int offset) { return SL_DIM_LIGHT_VERTEX + vertex * SL_LIGHT_STRIDE + offset; }
inline int connect_dim(int vertex, int offset) { return vertex * SL_CONNECT_STRIDE + offset; }
inline int wavelength_dim(void) { return connect_dim(1, SL_DIM_WAVELENGTH); }

/* The path vertex a decision belongs to: -1 for where the path starts (the film position,
 * the point and direction of emission), else the vertex of its per-vertex block. */
inline int sl_decision_vertex(int stream, int dim) {
  if (stream == SL_STREAM_CAMERA) return dim < SL_DIM_CAMERA_VERTEX ? -1 : (dim - SL_DIM_CAMERA_VERTEX) / SL_CAMERA_STRIDE;
  if (stream == SL_STREAM_LIGHT) return dim < SL_DIM_LIGHT_VERTEX ? -1 : (dim - SL_DIM_LIGHT_VERTEX) / SL_LIGHT_STRIDE;
  return dim / SL_CONNECT_STRIDE;
}

/* The first dimension of the 2D decision (sample_2d) that `dim` belongs to, or `dim` itself
 * for a 1D decision: a low-discrepancy source (source_sobol.h) stratifies each 2D
 * decision as one pattern, so it must know the pairs. Host tests include this too. */
inline int sl_decision_dim(int stream, int dim) {
  if (stream == SL_STREAM_CAMERA) {
    if (dim < SL_DIM_CAMERA_VERTEX) return SL_DIM_PIXEL;
    return (dim - SL_DIM_CAMERA_VERTEX) % SL_CAMERA_STRIDE == SL_DIM_DIRECTION + 1 ? dim - 1 : dim;
  }
  if (stream == SL_STREAM_LIGHT) {
    if (dim == SL_DIM_LIGHT_POS + 1 || dim == SL_DIM_LIGHT_DIR + 1) return dim - 1;
    if (dim < SL_DIM_LIGHT_VERTEX) return dim;
    return (dim - SL_DIM_LIGHT_VERTEX) % SL_LIGHT_STRIDE == SL_DIM_DIRECTION + 1 ? dim - 1 : dim;
  }
  return dim % SL_CONNECT_STRIDE == SL_DIM_NEE_POS + 1 ? dim - 1 : dim;
}

#endif
