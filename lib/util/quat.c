#include "quat.h"

#include <math.h>

void quat_mul(const float a[4], const float b[4], float o[4])
{
    float w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    float x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    float y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    float z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
    o[0] = w, o[1] = x, o[2] = y, o[3] = z;
}

void quat_rotate(const float q[4], const float v[3], float o[3])
{
    /* v' = v + w t + u x t with t = 2 u x v, u = (x, y, z): two cross products, no matrix. */
    float w = q[0], ux = q[1], uy = q[2], uz = q[3];
    float tx = 2 * (uy * v[2] - uz * v[1]), ty = 2 * (uz * v[0] - ux * v[2]),
          tz = 2 * (ux * v[1] - uy * v[0]);
    float o0 = v[0] + w * tx + (uy * tz - uz * ty);
    float o1 = v[1] + w * ty + (uz * tx - ux * tz);
    float o2 = v[2] + w * tz + (ux * ty - uy * tx);
    o[0] = o0, o[1] = o1, o[2] = o2;
}

void quat_to_matrix(const float q[4], double R[9])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    double n = sqrt(w * w + x * x + y * y + z * z);
    if (!(n > 0)) {
        w = 1;
        x = y = z = 0;
        n = 1;
    }
    w /= n, x /= n, y /= n, z /= n;
    R[0] = 1 - 2 * (y * y + z * z), R[1] = 2 * (x * y - w * z), R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z), R[4] = 1 - 2 * (x * x + z * z), R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y), R[7] = 2 * (y * z + w * x), R[8] = 1 - 2 * (x * x + y * y);
}

void quat_nlerp(const float a[4], const float b[4], float u, float out[4])
{
    float d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    float s = d < 0 ? -1.0f : 1.0f, n = 0, o[4];
    for (int i = 0; i < 4; i++) {
        o[i] = (1 - u) * a[i] + u * s * b[i];
        n += o[i] * o[i];
    }
    n = sqrtf(n);
    for (int i = 0; i < 4; i++) /* opposite inputs at u = 0.5: fall back to identity */
        out[i] = n > 0 ? o[i] / n : (i == 0);
}

void quat_from_axis_angle(const float axis[3], float angle, float o[4])
{
    float s = sinf(angle / 2);
    o[0] = cosf(angle / 2);
    o[1] = axis[0] * s, o[2] = axis[1] * s, o[3] = axis[2] * s;
}
