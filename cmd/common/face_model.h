/* The face model for programs: one lookup and one error message for every program that takes
 * -m / --model (default data/face.model, found by cli_root_path). */
#ifndef AVFACE_CLI_FACE_MODEL_H
#define AVFACE_CLI_FACE_MODEL_H

#include "model/model.h"

/* Load the face model at path (NULL: the default data/face.model). On failure exits 1 with
 * "PROG: <reason> (pass the model with -m)". *used, when not NULL, gets the path loaded (a
 * string that lives as long as the program). The caller frees the model with ml_free. */
ml_model_t *cli_face_model(const char *path, const char **used);

#endif
