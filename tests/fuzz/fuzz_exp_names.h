/* The face model's 53 expression names in the model's order (data/face.model: ICT FaceKit's
 * blendshapes, ARKit-named), for fuzz targets that need a model's names without loading the
 * 24 MB model (fuzz_avatar_map, fuzz_fit_files). test_model checks the order is the model's. */
#ifndef AVFACE_FUZZ_EXP_NAMES_H
#define AVFACE_FUZZ_EXP_NAMES_H

#include <stdint.h>

static const char *const fuzz_exp_names[] = {
    "browDown_L",       "browDown_R",       "browInnerUp_L",    "browInnerUp_R",
    "browOuterUp_L",    "browOuterUp_R",    "cheekPuff_L",      "cheekPuff_R",
    "cheekSquint_L",    "cheekSquint_R",    "eyeBlink_L",       "eyeBlink_R",
    "eyeLookDown_L",    "eyeLookDown_R",    "eyeLookIn_L",      "eyeLookIn_R",
    "eyeLookOut_L",     "eyeLookOut_R",     "eyeLookUp_L",      "eyeLookUp_R",
    "eyeSquint_L",      "eyeSquint_R",      "eyeWide_L",        "eyeWide_R",
    "jawForward",       "jawLeft",          "jawOpen",          "jawRight",
    "mouthClose",       "mouthDimple_L",    "mouthDimple_R",    "mouthFrown_L",
    "mouthFrown_R",     "mouthFunnel",      "mouthLeft",        "mouthLowerDown_L",
    "mouthLowerDown_R", "mouthPress_L",     "mouthPress_R",     "mouthPucker",
    "mouthRight",       "mouthRollLower",   "mouthRollUpper",   "mouthShrugLower",
    "mouthShrugUpper",  "mouthSmile_L",     "mouthSmile_R",     "mouthStretch_L",
    "mouthStretch_R",   "mouthUpperUp_L",   "mouthUpperUp_R",   "noseSneer_L",
    "noseSneer_R"};
#define N_EXP ((uint32_t)(sizeof fuzz_exp_names / sizeof fuzz_exp_names[0]))

#endif
