/*
 * sr_cluster.h - the triangle clusters: runs of the drawn triangles that
 * the renderer's loops skip whole when a ray misses the run's ball
 * (an acceleration structure only: it never changes the image).
 */
#ifndef SR_CLUSTER_H
#define SR_CLUSTER_H

#include <stdint.h>
#include "sr_scene.h"

/* Splits the n drawn triangles t[0..n) into at most SR_MAX_CLUSTERS runs,
 * in order, and writes each run's first and end index and its ball into
 * cl. Returns the number of runs (1..SR_MAX_CLUSTERS; 0 when n is 0). */
uint16_t sr_accel_build_clusters(sr_cluster_t *cl, const sr_triangle_t *t, uint16_t n);

#endif /* SR_CLUSTER_H */
