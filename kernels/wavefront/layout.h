/* Sizes of the wavefront renderer's per-path records, in float4s: read by the kernels
 * (wavefront/path_state.h) and by the host that allocates the buffers
 * (src/render/wavefront.cpp), so that both take them from one declaration. Plain
 * #defines: valid OpenCL C and C++. */
#ifndef SL_WF_LAYOUT_H
#define SL_WF_LAYOUT_H

#define SL_WF_SLOTS 8        /* a path's state (camera or light path) for PT and LT */
#define SL_WF_IBPT_SLOTS 19  /* the same with IBPT's MIS state (programs built with SL_WF_IBPT) */
#define SL_WF_MMLT_SLOTS 20  /* the IBPT state, then the proposal's contribution (SL_WF_MMLT) */
#define SL_WF_SHADOW_SLOTS 4 /* its pending shadow ray */

/* Wavefront MMLT's queue counters (kernels/wavefront/mmlt.cl): the next-path and shadow
 * queues come in two buffers each, one read in a pass (numbered by `cur`, 0 or 1) while
 * the other fills. */
#define SL_WF_COUNT_NEXT(cur) (2u * (cur)) /* camera paths of next-path queue cur; + 1: light paths */
#define SL_WF_COUNT_SHADOW(cur) (4u + (cur))
#define SL_WF_COUNT_DONE 6u /* proposals complete without a shadow ray */
#define SL_WF_MMLT_COUNTERS 7

#endif
