/* Multiple importance sampling over the three strategies of instant bidirectional path
 * tracing (IBPT): for a path x0 (camera) x1 ... xk (on a light),
 *   implicit  the camera sub-path x0..xk hits the light,     P_I = prod_{i=1..k} c_i
 *   explicit  the camera sub-path x0..x(k-1) + light sample, P_E = prod_{i=1..k-1} c_i * L
 *   light     the light sub-path xk..x1 connected to x0,     P_L = L * e * prod_{i=1..k-2} r_i
 * where c_i is the area density with which the camera side samples x_i (the camera's
 * pdf for x1, the BSDF at x(i-1) after that), r_i the density with which the light side
 * samples x_i from x(i+1) (the BSDF at x(i+1), given the direction to x(i+2)), L the
 * light vertex density (light_pdf_vertex) and e the emission density at x(k-1)
 * (light_emit_density). At k = 1 the explicit strategy is the light strategy, so there
 * are two. Weights use the power heuristic, as ratios to the strategy at hand.
 *
 * Neither side stores its path. Each carries one running ratio (SmallVCM's idea, with
 * three strategies only): the camera side
 *   a_j = prod_{i=1..j-2} r_i / prod_{i=1..j} c_i,
 * the light side, at y_m = x(k-m),
 *   b_m = prod_{i=1..m-2} r'_i / prod_{i=1..m} f_i
 * with f the light side's own densities (f_1 = e, f_i the BSDF at y(i-1)) and r' the
 * camera side's densities of the same vertices; r_i of x_i needs x(i+2)'s direction, so
 * each side finishes the factor of the vertex two back when it samples the next one.
 *
 * A vertex that scattered through a delta lobe contributes a pseudo pdf of 1 on both
 * sides (its delta factor appears in every strategy that can sample the path and cancels);
 * a strategy that would have to connect at it (explicit at x(k-1), light at x1) has pdf 0.
 * Russian roulette is left out of the pdfs: the weights still sum to 1.
 * Area densities use the geometric normal's cosine on both sides.
 *
 * Every factor is evaluated between vertex positions, on both sides: directions are
 * x(i+1) - x(i) normalised, and the forward pdf of a sampled direction is evaluated again
 * between the positions once the next vertex is known. The rays themselves start off the
 * surface by the ray epsilon, so their directions differ from those by O(eps / segment
 * length); if each side used its own rays, the two would disagree on the same factor and
 * the weights of short segments (a path through a thin glass pane) would not sum to 1. */
#ifndef SL_MIS_H
#define SL_MIS_H

#define SL_STRATEGY_IMPLICIT 0
#define SL_STRATEGY_EXPLICIT 1
#define SL_STRATEGY_LIGHT 2

/* Power-heuristic weight of a strategy, given the pdf ratios of the two others to it. */
inline float mis_weight(float r1, float r2) {
  float d = 1.0f + r1 * r1 + r2 * r2;
  return isfinite(d) ? 1.0f / d : 0.0f; /* a ratio of +inf (or NaN) means weight 0 */
}

/* The previous scattering vertex as the MIS ratios re-evaluate it, between vertex
 * positions: its BSDF, shading frame and the direction back towards the vertex before it.
 * Carried by both sub-path states (CameraPath, LightPath). */
typedef struct {
  BsdfParams bsdf;
  Frame frame;
  float3 wo;
} MisScatterVertex;

/* Solid-angle pdf that the BSDF `b` (frame f) samples wi given wo, both world space;
 * the pseudo pdf 1 for a vertex that scattered through a delta lobe. */
inline float mis_pdf_between(const BsdfParams* b, const Frame* f, bool delta, float3 wo, float3 wi) {
  return delta ? 1.0f : bsdf_pdf(b, to_local(f, wo), to_local(f, wi));
}

/* Area density at a receiver of a solid-angle density at the sender. */
inline float pdf_area(float pdf_w, float cos_receiver, float dist2) { return pdf_w * cos_receiver / dist2; }

/* Density of the light sub-path's vertex y1 when the path comes back to the light vertex
 * y0 from it: the camera side's c_k of the light vertex, per unit of the light's own
 * measure (area of a triangle, solid angle of the environment). 0 where a camera path
 * cannot hit the light (punctual and directional lights). */
inline float light_vertex_receiver_factor(int type, float cos_light, float dist2) {
  if (type == SL_LIGHT_TRIANGLE) return cos_light / dist2;
  if (type == SL_LIGHT_ENVIRONMENT) return 1.0f;
  return 0.0f;
}

/* ---- recording for the MIS test (kernels/tests/mis_probe.cl) ---------------------------
 * With SL_MIS_PROBE each contribution's strategy, weight and path (camera order, x1..xk:
 * triangle, barycentrics, delta flag) is written out, so that a test can recompute the
 * three pdfs from the whole path and check the running ratios. */
#ifdef SL_MIS_PROBE
#define SL_PROBE_VERTS 10
#define SL_PROBE_EVENTS 24
#define SL_PROBE_EVENT_SIZE (1 + SL_PROBE_VERTS)
typedef struct {
  __global float4* out;
  int count;
} MisProbe;

/* verts[0..k-1] = x1..xk, or reversed (verts[0] = xk) when `reversed`. */
inline void mis_probe_event(MisProbe* p, int strategy, int k, float w, int light, const float4* verts, bool reversed) {
  if (!p->out || p->count >= SL_PROBE_EVENTS || k > SL_PROBE_VERTS) return;
  __global float4* e = p->out + p->count * SL_PROBE_EVENT_SIZE;
  e[0] = (float4)((float)strategy, (float)k, w, (float)light);
  for (int i = 0; i < k; ++i) e[1 + i] = verts[reversed ? k - 1 - i : i];
  p->count++;
}
inline float4 mis_probe_vertex(int tri, float b1, float b2, bool delta) {
  return (float4)((float)tri, b1, b2, delta ? 1.0f : 0.0f);
}
#define SL_PROBE_ARG , MisProbe* probe
#define SL_PROBE_PASS , probe
#else
#define SL_PROBE_ARG
#define SL_PROBE_PASS
#endif

#endif
