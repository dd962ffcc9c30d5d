/* avsynth: the synthetic speaking actor (issue 3): prompts -> speech with phone timings ->
 * coarticulated visemes + blinks, brows, idle expression, head motion -> ground-truth
 * expression weights and pose at 100 Hz, and from them everything a real capture session
 * gives: audio.wav, markers.c3d (paper Sec. 4.2's marker capture), the neutral scan, and on
 * request rendered RGB-D video at 30 fps with occluders, lighting change and depth noise. */
#include <errno.h>
#include <math.h>
#include <sndfile.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "actor/actor.h"
#include "avsynth.h"
#include "common/cli.h"
#include "common/opts.h"
#include "frame_schema.h"
#include "image/image.h"
#include "model/model.h"
#include "phone/phone.h"
#include "util/err.h"
#include "util/rng.h"

#define MAX_RANGES 32

typedef struct {
    speech_opts_t speech;
    const char *out, *model;
    unsigned long long seed, identity_seed;
    int identity_seed_set;
    double yaw, pitch, roll, distance;
    int silent_motion;
    int markers;
    double marker_noise_mm;
    int render, width, height;
    double fps;
    double occ[MAX_RANGES][2];
    int n_occ;
    int occluder_box;
    double light[2];
    int light_set;
    double depth_noise_mm, depth_holes;
    int coart, cm_seal;
    look_t look;
} options;

/* R,G,B or X,Y,Z: exactly three numbers in [lo, hi]. */
static void parse_triple(const char *opt, const char *v, float out[3], double lo, double hi)
{
    float t[3];
    if (cli_parse_float_list(opt, v, t, 3, lo, hi) != 3)
        cli_usage_error("%s wants three numbers a,b,c, got '%s'", opt, v);
    memcpy(out, t, sizeof t);
}

/* The longest time of a range option, in s (about 11 days: longer than any performance
 * --count allows, and printed with %.3f into recording.txt, read back to the microsecond). */
#define RANGE_MAX_S 1e6

/* T0:T1[,T0:T1...] ranges appended to r[*n..max) (cmd/common cli_ranges_parse). */
static void parse_ranges(const char *opt, const char *v, double r[][2], int *n, int max)
{
    char why[256], q[64];
    if (cli_ranges_parse(v, RANGE_MAX_S, max, r, n, why, sizeof why))
        cli_usage_error("%s wants %s in seconds, 0 <= T0 < T1 <= %.10g, got '%s': %s", opt,
                        max > 1 ? "T0:T1[,T0:T1...] ranges" : "T0:T1", RANGE_MAX_S,
                        err_quote(v, strlen(v), q, sizeof q), why);
}

/* One T0:T1 range into r. */
static void parse_range(const char *opt, const char *v, double r[2])
{
    double one[1][2];
    int n = 0;
    parse_ranges(opt, v, one, &n, 1);
    r[0] = one[0][0], r[1] = one[0][1];
}

/* The CLI_CALL options: values with a syntax or side effects of their own. */
static void opt_pause(void *p, const char *opt, const char *v)
{
    options *o = p;
    double r[2];
    parse_range(opt, v, r);
    o->speech.pause_min_s = r[0], o->speech.pause_max_s = r[1];
}

static void opt_size(void *p, const char *opt, const char *v)
{
    options *o = p;
    char why[256], q[64];
    (void)opt;
    if (cli_size_parse(v, 16, 4096, IMAGE_MAX_PIXELS, &o->width, &o->height, why, sizeof why))
        cli_usage_error("--size wants WxH between 16x16 and 4096x4096, got '%s': %s",
                        err_quote(v, strlen(v), q, sizeof q), why);
}

static void opt_occlude(void *p, const char *opt, const char *v)
{
    options *o = p;
    parse_ranges(opt, v, o->occ, &o->n_occ, MAX_RANGES);
}

static void opt_light_change(void *p, const char *opt, const char *v)
{
    options *o = p;
    parse_range(opt, v, o->light);
    o->light_set = 1;
}

static void opt_coart(void *p, const char *opt, const char *v)
{
    options *o = p;
    (void)opt;
    o->coart = actor_coart_from_name(v);
    if (o->coart < 0)
        cli_usage_error("--coart wants cohen-massaro or gestural, got '%s'", v);
}

static void opt_skin(void *p, const char *opt, const char *v)
{
    options *o = p;
    parse_triple(opt, v, o->look.skin, 0, 1);
    o->look.skin_set = o->look.set = 1;
}

static void opt_light_dir(void *p, const char *opt, const char *v)
{
    options *o = p;
    parse_triple(opt, v, o->look.light_dir, -100, 100);
    if (o->look.light_dir[0] == 0 && o->look.light_dir[1] == 0 && o->look.light_dir[2] == 0)
        cli_usage_error("--light-dir wants a non-zero direction, got '%s'", v);
    o->look.light_dir_set = o->look.set = 1;
}

static void opt_light_color(void *p, const char *opt, const char *v)
{
    options *o = p;
    parse_triple(opt, v, o->look.light_color, 0, 3);
    o->look.set = 1;
}

static void opt_wall(void *p, const char *opt, const char *v)
{
    options *o = p;
    parse_triple(opt, v, o->look.wall, 0, 1);
    o->look.wall_set = o->look.set = 1;
}

/* Any positional argument is refused where it stands, as the options before it are parsed. */
static void opt_arg(void *p, const char *opt, const char *v)
{
    (void)p, (void)opt;
    if (!strcmp(v, "-"))
        cli_usage_error("unknown option '%s'", v);
    cli_usage_error("unexpected argument '%s'", v);
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
#define OPT_SHOWN(...) CLI_OPT_SHOWN(options, __VA_ARGS__)
/* A look option: it also sets look.set (the look differs from the default). */
#define OPT_LOOK(...) CLI_OPT_GIVEN(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--out", "DIR", CLI_STR, out, 0, 0, NULL),
    CLI_OPT_TEXT(NULL, "Speech:"),
    OPT("--prompts", "FILE", CLI_STR, speech.prompts_path, 0, 0,
        "festival-format prompts ( id \"text\" ) (default data/prompts.data)"),
    OPT("--first", "N", CLI_LONG, speech.first, 0, 1000000, "skip the first N prompts (default 0)"),
    OPT("--count", "N", CLI_LONG, speech.count, 1, 100000, "prompts to speak (default 3)"),
    OPT("--voice", "V", CLI_STR, speech.voice, 0, 0,
        "flite voice: kal kal16 awb rms slt (default slt), or espeak:NAME,\n"
        "an espeak-ng voice (espeak:en-us, espeak:en-gb+f3)"),
    CLI_OPT_CALL("--pause", "MIN:MAX", opt_pause,
                 "pause between utterances in s (default 0.3:1.5); pauses over 0.8 s\n"
                 "carry non-speech mouth motion (--no-silent-motion turns it off)"),
    OPT("--no-silent-motion", NULL, CLI_SET, silent_motion, 0, 0, NULL),
    OPT_SHOWN("--audio", "F", CLI_STR, speech.audio_path, 0, 0, "--audio F --phones A   ",
              "a recorded utterance and its alignment (\"start end phone\")"),
    OPT("--phones", "A", CLI_STR, speech.phones_path, 0, 0, NULL),
    CLI_OPT_TEXT(NULL, "Actor:"),
    OPT("--model", "FILE", CLI_STR, model, 0, 0, "face model (default data/face.model)"),
    OPT("--seed", "S", CLI_ULLONG, seed, 0, 0x1p62, "motion, noise and identity seed (default 1)"),
    CLI_OPT_GIVEN(options, "--identity-seed", "S", CLI_ULLONG, identity_seed, 0, 0x1p62,
                  identity_seed_set, "identity only (default: --seed); weights ~ N(0, 0.7^2)"),
    OPT_SHOWN("--yaw", "D", CLI_DOUBLE, yaw, 0, 90, "--yaw D --pitch D --roll D   ",
              "head rotation amplitude in degrees (default 15 8 4)"),
    OPT("--pitch", "D", CLI_DOUBLE, pitch, 0, 60, NULL),
    OPT("--roll", "D", CLI_DOUBLE, roll, 0, 45, NULL),
    OPT("--distance", "CM", CLI_DOUBLE, distance, 40, 300,
        "head distance from the camera (default 70)"),
    CLI_OPT_CALL("--coart", "M", opt_coart,
                 "how phones become mouth motion: cohen-massaro (dominance blending,\n"
                 "the default) or gestural (Ohman vowel carrier + Lofqvist consonant\n"
                 "gestures, look-ahead rounding, hard bilabial closure, a speaking\n"
                 "style and pause motion of the seed's own; lib/actor/gesture.h)"),
    OPT("--cm-seal", NULL, CLI_FLAG, cm_seal, 0, 0,
        "with cohen-massaro: lips sealed and pressed through p b m, lower lip\n"
        "at the upper teeth through f v (lib/actor/viseme.h viseme_seal)"),
    CLI_OPT_TEXT(NULL, "Markers:"),
    OPT("--markers", "N", CLI_INT, markers, 95, 110,
        "markers around the mouth and cheeks (95..110, default 100)"),
    OPT("--marker-noise", "MM", CLI_DOUBLE, marker_noise_mm, 0, 10,
        "Gaussian noise per coordinate (default 0.3)"),
    CLI_OPT_TEXT(NULL, "Video (only with --render):"),
    OPT("--render", NULL, CLI_FLAG, render, 0, 0,
        "write color/*.png and depth/*.exr at --fps (default 30)"),
    OPT("--fps", "F", CLI_DOUBLE, fps, 1, 120, NULL),
    CLI_OPT_CALL("--size", "WxH", opt_size, "image size (default 640x480; Kinect-like intrinsics)"),
    CLI_OPT_CALL_SHOWN("--occlude", "T0:T1[,T0:T1...]", opt_occlude,
                       "--occlude T0:T1[,T0:T1...]  ",
                       "a hand passes over the mouth in these time ranges (s)"),
    {.name = "--occluder", .arg = "hand|box", .type = CLI_CHOICE,
     .offset = offsetof(options, occluder_box), .choices = "hand|box",
     .shown = "--occluder hand|box          ", .help = "shape of the occluder (default hand)"},
    CLI_OPT_CALL_SHOWN("--light-change", "T0:T1", opt_light_change,
                       "--light-change T0:T1         ", "the light swings and dims over this range"),
    OPT("--depth-noise", "MM", CLI_DOUBLE, depth_noise_mm, 0, 50,
        "depth noise sigma at 1 m, growing with distance^2 (default 1.5)"),
    OPT("--depth-holes", "P", CLI_DOUBLE, depth_holes, 0, 0.9,
        "fraction of depth pixels dropped at random (default 0.01)"),
    CLI_OPT_TEXT(NULL, "Look (only with --render; the defaults are the standard look, byte for byte):"),
    CLI_OPT_CALL("--skin", "R,G,B", opt_skin,
                 "skin albedo, sRGB 0..1, the hand too (default 0.87,0.67,0.57)"),
    OPT_LOOK("--skin-texture", "A", CLI_DOUBLE, look.skin_texture, 0, 1, look.set,
             "blotches and freckles on the skin, 0..1 (default 0)"),
    CLI_OPT_CALL("--light-dir", "X,Y,Z", opt_light_dir,
                 "direction towards the light, camera coordinates (default 0.3,0.4,1)"),
    CLI_OPT_CALL_SHOWN("--light-color", "R,G,B", opt_light_color, "--light-color R,G,B  ",
                       "light colour multiplier (default 1,1,1)"),
    OPT_LOOK("--light-level", "F", CLI_DOUBLE, look.light_level, 0.05, 3, look.set,
             "ambient and diffuse scaled by F, 0.05..3 (default 1)"),
    {.name = "--shading", .arg = "S", .type = CLI_CHOICE, .offset = offsetof(options, look.shading),
     .choices = "lambert|specular|flat", .given = 1 + offsetof(options, look.set),
     .help = "lambert (default), specular (Blinn-Phong highlight) or flat"},
    OPT_LOOK("--exposure", "EV", CLI_DOUBLE, look.exposure_ev, -4, 4, look.set,
             "sensor gain in stops, -4..4 (default 0)"),
    OPT_LOOK("--camera-noise", "S", CLI_DOUBLE, look.noise_sigma, 0, 40, look.set,
             "Gaussian colour noise in 8-bit levels, 0..40 (default 0)"),
    OPT_LOOK("--blur", "PX", CLI_DOUBLE, look.blur_px, 0, 10, look.set,
             "Gaussian blur sigma in pixels, 0..10 (default 0)"),
    CLI_OPT_CALL("--wall", "R,G,B", opt_wall,
                 "background wall colour, sRGB 0..1 (default 0.69,0.67,0.635)"),
    OPT("-q, --quiet", NULL, CLI_SET, speech.verbose, 0, 0, "no progress on stderr"),
    CLI_OPT_ARGS(opt_arg),
};
static const cli_cmd_t cmdline = {
    "avsynth: a synthetic speaking actor with ground truth: speech, markers, RGB-D video.\n"
    "Usage: avsynth --out DIR [options]\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Writes DIR/: audio.wav (16 kHz), truth.frames (FACE at 100 Hz + LABEL phones + END),\n"
    "markers.c3d, marker_map.txt, neutral.obj, identity.txt, camera.txt, video.txt,\n"
    "recording.txt (schemas/recording.md). Deterministic for a given seed. Offline: it\n"
    "plans the whole performance before writing.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.speech = (speech_opts_t){cli_root_path("data/prompts.data"), 0, 3, "slt", 0.3, 1.5, NULL,
                               NULL, 1, 1};
    o.model = cli_root_path("data/face.model");
    o.seed = 1;
    o.yaw = 15, o.pitch = 8, o.roll = 4, o.distance = 70;
    o.silent_motion = 1;
    o.markers = 100;
    o.marker_noise_mm = 0.3;
    o.width = 640, o.height = 480, o.fps = 30;
    o.depth_noise_mm = 1.5, o.depth_holes = 0.01;
    o.coart = ACTOR_COART_COHEN_MASSARO;
    o.look.light_color[0] = o.look.light_color[1] = o.look.light_color[2] = 1;
    o.look.light_level = 1;
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    if (!o.out)
        cli_usage_error("--out DIR is required");
    if (!!o.speech.audio_path != !!o.speech.phones_path)
        cli_usage_error("--audio and --phones go together");
    if (o.cm_seal && o.coart != ACTOR_COART_COHEN_MASSARO)
        cli_usage_error("--cm-seal is for --coart cohen-massaro (gestural seals its bilabials already)");
    if (!o.identity_seed_set)
        o.identity_seed = o.seed;
    o.speech.seed = o.seed;
    return o;
}

static void write_wav(const char *path, const float *x, size_t n)
{
    SF_INFO info = {.samplerate = 16000, .channels = 1, .format = SF_FORMAT_WAV | SF_FORMAT_PCM_16};
    SNDFILE *sf = sf_open(path, SFM_WRITE, &info);
    if (!sf)
        cli_die(EXIT_RUNTIME, "cannot write '%s': %s", path, sf_strerror(NULL));
    if (sf_writef_float(sf, x, (sf_count_t)n) != (sf_count_t)n)
        cli_die(EXIT_RUNTIME, "cannot write '%s': %s", path, sf_strerror(sf));
    sf_close(sf);
}

static FILE *open_out(const char *dir, const char *name, char *path, size_t pathsz)
{
    snprintf(path, pathsz, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (!f)
        cli_die(EXIT_RUNTIME, "cannot write '%s': %s", path, strerror(errno));
    return f;
}

/* DIR/truth.frames: FACE every 10 ms, LABEL per phone at its start, END. */
static void write_truth(const char *dir, const performance_t *perf, const truth_t *truth)
{
    char err[512], path[4096];
    snprintf(path, sizeof path, "%s/truth.frames", dir);
    FILE *tf = fopen(path, "w");
    if (!tf)
        cli_die(EXIT_RUNTIME, "cannot write '%s': %s", path, strerror(errno));
    frame_writer_t *w = cli_writer_open(fileno(tf));
    size_t next_phone = 0;
    for (size_t k = 0; k < truth->n_frames; k++) {
        int64_t t_us = (int64_t)k * 10000;
        while (next_phone < perf->n_phones &&
               (int64_t)llround(perf->phones[next_phone].start_s * 1e6) <= t_us) {
            const tts_phone_t *p = &perf->phones[next_phone++];
            const char *pn = phoneset_name(p->phone);
            frame_label_t l = {(uint32_t)llround((p->end_s - p->start_s) * 1e6), 0,
                               (uint32_t)strlen(pn), (char *)pn};
            cli_check_write(w, frame_label_write(w, llround(p->start_s * 1e6), &l, err, sizeof err), path);
        }
        frame_face_t f = {{0}, {0}, truth->n_exp, truth->w + (size_t)truth->n_exp * k};
        memcpy(f.rotation, truth->rot + 4 * k, sizeof f.rotation);
        memcpy(f.translation, truth->trans + 3 * k, sizeof f.translation);
        cli_check_write(w, frame_face_write(w, t_us, &f, err, sizeof err), path);
    }
    frame_end_t end = {frame_writer_count(w)};
    cli_check_write(w, frame_end_write(w, (int64_t)truth->n_frames * 10000, &end, err, sizeof err), path);
    if (cli_writer_close_rc(w) || fclose(tf))
        cli_die(EXIT_RUNTIME, "cannot write '%s'", path);
}

/* DIR/recording.txt (schemas/recording.md): the performance's settings; only what differs
 * from the defaults for the newer keys, so a default recording.txt is as it always was. */
static void write_recording_txt(const options *o, const performance_t *perf, size_t n_frames)
{
    char path[4096];
    FILE *f = open_out(o->out, "recording.txt", path, sizeof path);
    fprintf(f, "# avsynth recording (schemas/recording.md)\nseed %llu\nidentity_seed %llu\n"
               "voice %s\nprompts %s\nfirst %ld\ncount %ld\nduration_s %.3f\nframes_100hz %zu\n"
               "model %s\nyaw_deg %g\npitch_deg %g\nroll_deg %g\ndistance_cm %g\nmarkers %d\n"
               "rendered %d\n",
            (unsigned long long)o->seed, (unsigned long long)o->identity_seed,
            o->speech.audio_path ? "recorded" : o->speech.voice,
            o->speech.audio_path ? o->speech.audio_path : o->speech.prompts_path, o->speech.first,
            o->speech.count, perf->duration_s, n_frames, o->model, o->yaw, o->pitch, o->roll,
            o->distance, o->markers, o->render);
    for (int i = 0; i < o->n_occ; i++)
        fprintf(f, "occlude %.3f %.3f %s\n", o->occ[i][0], o->occ[i][1], o->occluder_box ? "box" : "hand");
    if (o->light_set)
        fprintf(f, "light_change %.3f %.3f\n", o->light[0], o->light[1]);
    /* only what differs from the defaults, so a default recording.txt is as it always was */
    if (o->coart != ACTOR_COART_COHEN_MASSARO)
        fprintf(f, "coart gestural\n");
    if (o->cm_seal)
        fprintf(f, "cm_seal 1\n");
    if (o->look.set) {
        const look_t *k = &o->look;
        static const char *const shading[] = {"lambert", "specular", "flat"};
        fprintf(f, "look_shading %s\nlook_light_level %g\nlook_light_color %g %g %g\n"
                   "look_exposure_ev %g\nlook_camera_noise %g\nlook_blur_px %g\n"
                   "look_skin_texture %g\n",
                shading[k->shading], k->light_level, k->light_color[0], k->light_color[1],
                k->light_color[2], k->exposure_ev, k->noise_sigma, k->blur_px, k->skin_texture);
        if (k->skin_set)
            fprintf(f, "look_skin %g %g %g\n", k->skin[0], k->skin[1], k->skin[2]);
        if (k->light_dir_set)
            fprintf(f, "look_light_dir %g %g %g\n", k->light_dir[0], k->light_dir[1], k->light_dir[2]);
        if (k->wall_set)
            fprintf(f, "look_wall %g %g %g\n", k->wall[0], k->wall[1], k->wall[2]);
    }
    fclose(f);
}

int main(int argc, char **argv)
{
    cli_init("avsynth");
    options o = parse_cmdline(argc, argv);
    char err[512], path[4096];
    if (mkdir(o.out, 0777) && errno != EEXIST)
        cli_die(EXIT_RUNTIME, "cannot create '%s': %s", o.out, strerror(errno));

    ml_model_t *m;
    if (ml_load(o.model, &m, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (build it with: make data/face.model)", err);
    uint32_t n_exp = ml_n_exp(m), n_id = ml_n_id(m), nv = ml_n_vertices(m);

    /* The identity: seeded normal weights, a little narrower than the model's spread so that
     * synthetic people stay plausible. */
    float *w_id = calloc(n_id ? n_id : 1, sizeof *w_id);
    rng_t idr;
    rng_seed(&idr, o.identity_seed * 7919 + 17);
    for (uint32_t i = 0; i < n_id; i++)
        w_id[i] = (float)(0.7 * rng_normal(&idr));
    float *neutral = malloc(sizeof(float) * 3 * nv);
    if (!w_id || !neutral || ml_eval(m, w_id, NULL, neutral))
        cli_die(EXIT_RUNTIME, "out of memory evaluating the model");

    performance_t perf;
    if (speech_build(&o.speech, &perf, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    snprintf(path, sizeof path, "%s/audio.wav", o.out);
    write_wav(path, perf.audio, perf.n_audio);

    /* Pivot: the centre of the rigid (skull) vertices, so the head turns about itself. */
    actor_opts_t ao;
    actor_default_opts(&ao);
    ao.seed = o.seed;
    ao.yaw_deg = o.yaw, ao.pitch_deg = o.pitch, ao.roll_deg = o.roll;
    ao.distance_cm = o.distance;
    ao.silent_motion = o.silent_motion;
    ao.coart = o.coart;
    ao.cm_seal = o.cm_seal;
    uint32_t nr;
    const uint32_t *rigid = ml_rigid_vertices(m, &nr);
    for (uint32_t i = 0; i < nr; i++)
        for (int k = 0; k < 3; k++)
            ao.pivot[k] += neutral[3 * rigid[i] + k] / (float)nr;
    const char **names = malloc(sizeof(char *) * n_exp);
    for (uint32_t i = 0; i < n_exp; i++)
        names[i] = ml_expr_name(m, i);
    actor_t *actor = actor_new(names, (int)n_exp, &ao);

    /* Ground truth at 100 Hz. */
    size_t n_frames = (size_t)floor(perf.duration_s * 100.0);
    truth_t truth = {n_frames, n_exp, malloc(sizeof(float) * 4 * n_frames),
                     malloc(sizeof(float) * 3 * n_frames), malloc(sizeof(float) * n_exp * n_frames)};
    if (!actor || !names || !truth.rot || !truth.trans || !truth.w)
        cli_die(EXIT_RUNTIME, "out of memory for %zu frames", n_frames);
    for (size_t k = 0; k < n_frames; k++)
        actor_step(actor, perf.phones, perf.n_phones, (double)k / 100.0, truth.rot + 4 * k,
                   truth.trans + 3 * k, truth.w + (size_t)n_exp * k);

    write_truth(o.out, &perf, &truth);

    /* Identity and neutral scan. */
    FILE *f = open_out(o.out, "identity.txt", path, sizeof path);
    fprintf(f, "# identity weights w_id (%u), identity seed %llu\n", n_id,
            (unsigned long long)o.identity_seed);
    for (uint32_t i = 0; i < n_id; i++)
        fprintf(f, "%.9g\n", (double)w_id[i]);
    fclose(f);
    snprintf(path, sizeof path, "%s/neutral.obj", o.out);
    if (write_neutral_obj(m, neutral, path, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);

    /* Markers. */
    if (write_markers(m, w_id, neutral, &truth, o.markers, o.marker_noise_mm, o.seed, o.out, err,
                      sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);

    /* Video. */
    video_opts_t vo = {o.render, o.width, o.height, o.fps, o.n_occ, o.occluder_box, o.light_set,
                       {o.light[0], o.light[1]}, o.depth_noise_mm, o.depth_holes, o.seed,
                       o.speech.verbose, {{0}}, o.look};
    memcpy(vo.occ, o.occ, sizeof vo.occ);
    if (write_video(m, w_id, neutral, &truth, &vo, o.out, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);

    write_recording_txt(&o, &perf, n_frames);

    free(truth.rot), free(truth.trans), free(truth.w);
    actor_free(actor);
    free(names);
    performance_free(&perf);
    free(neutral);
    free(w_id);
    ml_free(m);
    return EXIT_OK;
}
