/* Small geometry helpers. */
#ifndef AVFACE_GEOM_H
#define AVFACE_GEOM_H

#include <stdint.h>

/* 1 if (x, y) is inside the polygon of n vertices (x0 y0 x1 y1 ...), even-odd rule. */
int geom_inside_polygon(const float *poly, int n, float x, float y);
/* Distance from (px, py) to the segment a-b. */
float geom_segment_distance(float px, float py, float ax, float ay, float bx, float by);

/* Farthest-point sampling (spreading markers evenly over a surface): sites[0] = cand[first],
 * then each next site the candidate whose squared 3D distance to the nearest site chosen so
 * far is largest (the first such in cand's order), until n sites or all nc candidates are
 * chosen. cand holds vertex indices into pts (x y z per vertex); dist is nc floats of the
 * caller's scratch. Returns the number of sites written (min(n, nc); 0 when first >= nc). */
uint32_t geom_farthest_points(const float *pts, const uint32_t *cand, uint32_t nc,
                              uint32_t first, uint32_t n, uint32_t *sites, float *dist);

#endif
