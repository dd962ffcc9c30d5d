/* Small 2D geometry helpers. */
#ifndef AVFACE_GEOM_H
#define AVFACE_GEOM_H

/* 1 if (x, y) is inside the polygon of n vertices (x0 y0 x1 y1 ...), even-odd rule. */
int geom_inside_polygon(const float *poly, int n, float x, float y);
/* Distance from (px, py) to the segment a-b. */
float geom_segment_distance(float px, float py, float ax, float ay, float bx, float by);

#endif
