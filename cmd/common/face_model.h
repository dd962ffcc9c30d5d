/* The face model for programs: one lookup and one error message for every program that takes
 * -m / --model (default data/face.model, found by cli_root_path). */
#ifndef AVFACE_CLI_FACE_MODEL_H
#define AVFACE_CLI_FACE_MODEL_H

#include "frame_schema.h"
#include "model/model.h"

/* Load the face model at path (NULL: the default data/face.model). On failure exits 1 with
 * "PROG: <reason> (pass the model with -m)". *used, when not NULL, gets the path loaded (a
 * string that lives as long as the program). The caller frees the model with ml_free. */
ml_model_t *cli_face_model(const char *path, const char **used);

/* A frame's expression weights against the model's: when n != n_exp, exits 1 with
 * "PROG: input frame INDEX: TYPE frame has N expression weights, the face model 'MPATH' N_EXP
 * (give the model it was made with: -m)"; else returns. */
void cli_check_n_exp(const char *type, long index, uint32_t n, uint32_t n_exp,
                     const char *mpath);

/* Decode FACE frame f (input frame INDEX on stdin) into *face with CLI_DECODE's refusal, and
 * refuse it with cli_check_n_exp's when its weights are not the model's n_exp (released
 * first). The caller releases *face (frame_face_release). */
void cli_decode_face(const frame_t *f, long index, uint32_t n_exp, const char *mpath,
                     frame_face_t *face);

#endif
