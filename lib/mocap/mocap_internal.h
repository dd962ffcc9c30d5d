/* lib/mocap internals exposed for tests/unit/test_mocap.c and its --eval benchmark mode; not
 * part of the public contract. */
#ifndef AVFACE_MOCAP_INTERNAL_H
#define AVFACE_MOCAP_INTERNAL_H

#include "mocap/mocap.h"

/* Free (deformed) vertices of the Laplacian region. */
uint32_t mocap_region_size(const mocap_t *s);

enum {
    MOCAP_DEFORM_RESPONSE = 0, /* the precomputed linear response + Woodbury (what frames use) */
    MOCAP_DEFORM_SOLVE = 1,    /* cholmod_solve with the set-up factor (every mw = 1 only) */
    MOCAP_DEFORM_REFACTOR = 2, /* build and factor A for lambda_j = lambda mw_j, then solve */
};

/* Laplacian deformation of the scan for marker displacements r (3 per marker, model
 * coordinates, cm) with per-marker constraint weights mw (nm values in [0, 1]; 0 = not
 * constrained): d (3 * n_vertices doubles) gets the displacement, 0 outside the region.
 * 0, MOCAP_EARG (SOLVE with some mw != 1), MOCAP_ENOMEM or MOCAP_ESOLVE. */
int mocap_deform(mocap_t *s, const double *r, const double *mw, int method, double *d);

#endif
