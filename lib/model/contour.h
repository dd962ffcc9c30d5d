/* The jaw landmarks' contour substitutes (ml_contour, model.h): jaw landmark i slides along the
 * visible jaw contour to its substitute vertex as the head turns. The contour array holds the
 * n_right substitutes of landmarks 0-7 (landmark i -> entry i), then the n_left of landmarks
 * 9-16 (landmark i -> entry n_right + i - 9); the chin (8) and every other landmark have none.
 * One rule for the fit's jaw choice (lib/fit), its solve and facemark's simulated points. */
#ifndef AVFACE_MODEL_CONTOUR_H
#define AVFACE_MODEL_CONTOUR_H

#include <stdint.h>

/* The contour entry (0 .. n_right + n_left - 1) substituting for landmark i, or -1 when i has
 * none (not a jaw landmark, the chin, or past the substitutes its side has). */
static inline int ml_contour_substitute(int i, uint32_t n_right, uint32_t n_left)
{
    if (i >= 0 && i < 8)
        return (uint32_t)i < n_right ? i : -1;
    if (i > 8 && i <= 16)
        return (uint32_t)(i - 9) < n_left ? (int)(n_right + (uint32_t)(i - 9)) : -1;
    return -1;
}

#endif
