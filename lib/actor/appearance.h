/* How the synthetic actor looks: a material id per model vertex (skin, lips, teeth, tongue and
 * gums, eye white, iris, brows and hair, dark mouth interior) derived from the model's regions
 * and landmarks on the neutral mesh, for lib/render. One place decides it, so avsynth and
 * bin/render draw the same face. */
#ifndef AVFACE_APPEARANCE_H
#define AVFACE_APPEARANCE_H

#include <stdint.h>

#include "model/model.h"

/* neutral: 3 * n_vertices floats of this identity's neutral mesh. out: n_vertices material ids
 * (RENDER_MAT_*). Returns 0, or -1 if the model lacks landmarks. */
int actor_vertex_materials(const ml_model_t *m, const float *neutral, uint8_t *out);

#endif
