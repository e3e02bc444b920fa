/*
 * sr_trace.h - one primary ray through the scene, per the Render spec.
 */
#ifndef SR_TRACE_H
#define SR_TRACE_H

#include "sr_render.h"

/* Linear Q16.16 colour of the primary ray from the camera along dv (any
 * length, not 0; Q2.30 scale), unclamped. Counts rays in rc->rays. */
void sr_trace(sr_render_t *rc, const sr_vec3_t *dv, sr_vec3_t *colour);

#endif /* SR_TRACE_H */
