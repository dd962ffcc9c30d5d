/* Unit quaternions (w, x, y, z) for head poses: p_cam = R(q) p_model + T (schemas/README.md). */
#ifndef AVFACE_QUAT_H
#define AVFACE_QUAT_H

/* o = a * b (apply b, then a). o may alias a or b. */
void quat_mul(const float a[4], const float b[4], float o[4]);
/* o = R(q) v for a unit q. o may alias v. */
void quat_rotate(const float q[4], const float v[3], float o[3]);
/* Normalised linear interpolation from a (u = 0) to b (u = 1) along the shorter arc. */
void quat_nlerp(const float a[4], const float b[4], float u, float o[4]);
/* R(q) as a row-major 3x3 matrix (p' = R p: p'[r] = R[3r] p[0] + R[3r+1] p[1] + R[3r+2] p[2])
 * for any q: it is normalised first, and a zero or non-finite norm gives the identity (a pose
 * read from a frame need not be unit). */
void quat_to_matrix(const float q[4], double R[9]);
/* Rotation by angle (radians) about a unit axis. */
void quat_from_axis_angle(const float axis[3], float angle, float o[4]);

#endif
