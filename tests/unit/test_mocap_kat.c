/* lib/mocap's Laplacian deformation (cotangent weights, Botsch & Sorkine 2008; paper Sec. 4.2)
 * depends on the scan's shape, not on how it is oriented: cotangent weights are angles, the
 * free region is a distance, and each coordinate of the displacement is solved with the same
 * scalar system. So deforming the scan rotated by R with the marker displacements rotated by
 * R must give R times the displacements of the unrotated scan (to solver precision). A
 * cotangent computed with one coordinate of an edge mirrored, or an axis-dependent weight,
 * breaks it. The existing test_mocap compares the linear response against CHOLMOD solves of
 * the same matrix, which a wrong matrix passes. Needs data/face.model (skips without it). */
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "mocap/mocap.h"
#include "mocap/mocap_internal.h"
#include "model/model.h"
#include "util/rng.h"

static void rot_x90(const double *p, double *q) /* (x, y, z) -> (x, -z, y) */
{
    double x = p[0], y = p[1], z = p[2];
    q[0] = x, q[1] = -z, q[2] = y;
}

static void test_deformation_rotation_equivariant(void)
{
    char path[1024], err[256];
    ml_model_t *m;
    if (ml_load(check_root_path("data/face.model", path, sizeof path), &m, err, sizeof err))
        SKIP("no face model: %s", err);
    uint32_t nv = ml_n_vertices(m), nl;
    const uint32_t *lm = ml_landmarks(m, &nl);
    CHECK(nl == 68);
    /* markers on the 20 mouth landmarks, the nose base and the chin */
    uint32_t sites[26], ns = 0;
    for (int i = 48; i < 68; i++)
        sites[ns++] = lm[i];
    for (int i = 31; i <= 35; i++)
        sites[ns++] = lm[i];
    sites[ns++] = lm[8];
    float *scan = malloc(sizeof *scan * 3 * nv), *scan_r = malloc(sizeof *scan_r * 3 * nv);
    double *r = malloc(sizeof *r * 3 * ns), *r_r = malloc(sizeof *r_r * 3 * ns);
    double *mw = malloc(sizeof *mw * ns);
    double *d = malloc(sizeof *d * 3 * nv), *d_r = malloc(sizeof *d_r * 3 * nv);
    CHECK(scan && scan_r && r && r_r && mw && d && d_r);
    float *w_id = calloc(ml_n_id(m), sizeof *w_id); /* the mean identity */
    CHECK(w_id && ml_eval(m, w_id, NULL, scan) == 0);
    free(w_id);
    for (uint32_t v = 0; v < nv; v++) {
        double p[3] = {scan[3 * v], scan[3 * v + 1], scan[3 * v + 2]}, q[3];
        rot_x90(p, q);
        for (int k = 0; k < 3; k++)
            scan_r[3 * v + k] = (float)q[k];
    }
    rng_t g;
    rng_seed(&g, 11);
    for (uint32_t j = 0; j < ns; j++) {
        for (int k = 0; k < 3; k++)
            r[3 * j + k] = rng_range(&g, -0.4, 0.4);
        rot_x90(r + 3 * j, r_r + 3 * j);
        mw[j] = 1;
    }
    mocap_opts_t o;
    mocap_opts_default(&o);
    mocap_t *s = mocap_new(m, scan, ns, sites, &o, err, sizeof err);
    mocap_t *s_r = mocap_new(m, scan_r, ns, sites, &o, err, sizeof err);
    CHECK(s && s_r);
    CHECK(mocap_region_size(s) == mocap_region_size(s_r));
    CHECK(mocap_region_size(s) > 100);
    CHECK(mocap_deform(s, r, mw, MOCAP_DEFORM_SOLVE, d) == 0);
    CHECK(mocap_deform(s_r, r_r, mw, MOCAP_DEFORM_SOLVE, d_r) == 0);
    double worst = 0, big = 0;
    for (uint32_t v = 0; v < nv; v++) {
        double q[3];
        rot_x90(d + 3 * v, q);
        for (int k = 0; k < 3; k++) {
            worst = fmax(worst, fabs(q[k] - d_r[3 * v + k]));
            big = fmax(big, fabs(d[3 * v + k]));
        }
    }
    printf("  deformation of the scan rotated 90 deg about x vs rotated deformation: max diff "
           "%.3g cm (largest displacement %.3f cm)\n", worst, big);
    CHECK(big > 0.1);
    CHECK(worst < 1e-5);
    /* the markers themselves move nearly as asked (lambda 10 against the Laplacian) */
    for (uint32_t j = 0; j < ns; j++)
        for (int k = 0; k < 3; k++)
            CHECK(fabs(d[3 * sites[j] + k] - r[3 * j + k]) < 0.25);
    mocap_free(s);
    mocap_free(s_r);
    free(scan), free(scan_r), free(r), free(r_r), free(mw), free(d), free(d_r);
    ml_free(m);
}

int main(void)
{
    RUN(test_deformation_rotation_equivariant);
    CHECK_EXIT();
}
