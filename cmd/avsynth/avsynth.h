/* avsynth internals: shared between its files (speech, markers, video, main). */
#ifndef AVSYNTH_H
#define AVSYNTH_H

#include <stddef.h>
#include <stdint.h>

#include "tts/tts.h"

/* The spoken performance: 16 kHz mono audio and its phone timeline (pauses as sil). */
typedef struct {
    float *audio;
    size_t n_audio;
    tts_phone_t *phones;
    size_t n_phones;
    double duration_s;
} performance_t;

typedef struct {
    const char *prompts_path; /* festival ( id "text" ) file */
    long first, count;        /* which prompts */
    const char *voice;
    double pause_min_s, pause_max_s;
    const char *audio_path;   /* a recorded utterance instead of TTS */
    const char *phones_path;  /* its alignment: "start_s end_s phone" lines */
    uint64_t seed;
    int verbose;
} speech_opts_t;

/* Build the performance. Returns 0 or -1 with err set. */
int speech_build(const speech_opts_t *o, performance_t *p, char *err, size_t errsz);
void performance_free(performance_t *p);

#include "model/model.h"

/* Ground truth at 100 Hz: frame k is t = k * 10 ms. */
typedef struct {
    size_t n_frames;
    uint32_t n_exp;
    float *rot;   /* 4 per frame, w x y z */
    float *trans; /* 3 per frame, cm */
    float *w;     /* n_exp per frame */
} truth_t;

int write_neutral_obj(const ml_model_t *m, const float *neutral, const char *path, char *err,
                      size_t errsz);

/* markers.c3d (mm, 100 Hz) + marker_map.txt: n markers on face vertices around the mouth and
 * cheeks, with Gaussian noise. */
int write_markers(const ml_model_t *m, const float *w_id, const float *neutral,
                  const truth_t *truth, int n, double noise_mm, uint64_t seed, const char *dir,
                  char *err, size_t errsz);

/* How the actor and the camera look, beyond the defaults (which set = 0 keeps exactly). */
enum { LOOK_LAMBERT, LOOK_SPECULAR, LOOK_FLAT };
typedef struct {
    int set;                /* 0: the default look; every other field ignored */
    int skin_set;
    float skin[3];          /* skin albedo, sRGB 0..1 (the hand takes it too) */
    double skin_texture;    /* 0..1: blotches and freckles on the skin (vertex colours) */
    int light_dir_set;
    float light_dir[3];     /* towards the light, camera coordinates */
    float light_color[3];   /* multiplier, 1 1 1 = white */
    double light_level;     /* ambient and diffuse scaled (1 = default) */
    int shading;            /* LOOK_* */
    double exposure_ev;     /* sensor gain in stops, in linear light */
    double noise_sigma;     /* Gaussian noise per channel, 8-bit levels */
    double blur_px;         /* Gaussian blur sigma in pixels (defocus, cheap optics) */
    int wall_set;
    float wall[3];          /* background wall colour, sRGB 0..1 */
} look_t;

#define VIDEO_MAX_RANGES 32
typedef struct {
    int render, width, height;
    double fps;
    int n_occ, occluder_box, light_set;
    double light[2];
    double depth_noise_mm, depth_holes;
    uint64_t seed;
    int verbose;
    double occ[VIDEO_MAX_RANGES][2];
    look_t look;
} video_opts_t;

/* camera.txt and video.txt always; color/ and depth/ images when o->render. */
int write_video(const ml_model_t *m, const float *w_id, const float *neutral, const truth_t *truth,
                const video_opts_t *o, const char *dir, char *err, size_t errsz);

/* Pose and weights at time t (s) by interpolating the 100 Hz truth (nlerp, linear). */
void truth_at(const truth_t *truth, double t, float rot[4], float trans[3], float *w);

#endif
