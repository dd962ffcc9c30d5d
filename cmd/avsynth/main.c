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
#include "frame_schema.h"
#include "model/model.h"
#include "phone/phone.h"
#include "util/rng.h"

static const char usage[] =
    "avsynth: a synthetic speaking actor with ground truth: speech, markers, RGB-D video.\n"
    "Usage: avsynth --out DIR [options]\n"
    "Speech:\n"
    "  --prompts FILE     festival-format prompts ( id \"text\" ) (default data/prompts.data)\n"
    "  --first N          skip the first N prompts (default 0)\n"
    "  --count N          prompts to speak (default 3)\n"
    "  --voice V          flite voice: kal kal16 awb rms slt (default slt), or espeak:NAME,\n"
    "                     an espeak-ng voice (espeak:en-us, espeak:en-gb+f3)\n"
    "  --pause MIN:MAX    pause between utterances in s (default 0.3:1.5); pauses over 0.8 s\n"
    "                     carry non-speech mouth motion (--no-silent-motion turns it off)\n"
    "  --audio F --phones A   a recorded utterance and its alignment (\"start end phone\")\n"
    "Actor:\n"
    "  --model FILE       face model (default data/face.model)\n"
    "  --seed S           motion, noise and identity seed (default 1)\n"
    "  --identity-seed S  identity only (default: --seed); weights ~ N(0, 0.7^2)\n"
    "  --yaw D --pitch D --roll D   head rotation amplitude in degrees (default 15 8 4)\n"
    "  --distance CM      head distance from the camera (default 70)\n"
    "  --coart M          how phones become mouth motion: cohen-massaro (dominance blending,\n"
    "                     the default) or gestural (Ohman vowel carrier + Lofqvist consonant\n"
    "                     gestures, look-ahead rounding, hard bilabial closure, a speaking\n"
    "                     style and pause motion of the seed's own; lib/actor/gesture.h)\n"
    "  --cm-seal          with cohen-massaro: lips sealed and pressed through p b m, lower lip\n"
    "                     at the upper teeth through f v (lib/actor/viseme.h viseme_seal)\n"
    "Markers:\n"
    "  --markers N        markers around the mouth and cheeks (95..110, default 100)\n"
    "  --marker-noise MM  Gaussian noise per coordinate (default 0.3)\n"
    "Video (only with --render):\n"
    "  --render           write color/*.png and depth/*.exr at --fps (default 30)\n"
    "  --size WxH         image size (default 640x480; Kinect-like intrinsics)\n"
    "  --occlude T0:T1[,T0:T1...]  a hand passes over the mouth in these time ranges (s)\n"
    "  --occluder hand|box          shape of the occluder (default hand)\n"
    "  --light-change T0:T1         the light swings and dims over this range\n"
    "  --depth-noise MM   depth noise sigma at 1 m, growing with distance^2 (default 1.5)\n"
    "  --depth-holes P    fraction of depth pixels dropped at random (default 0.01)\n"
    "Look (only with --render; the defaults are the standard look, byte for byte):\n"
    "  --skin R,G,B       skin albedo, sRGB 0..1, the hand too (default 0.87,0.67,0.57)\n"
    "  --skin-texture A   blotches and freckles on the skin, 0..1 (default 0)\n"
    "  --light-dir X,Y,Z  direction towards the light, camera coordinates (default 0.3,0.4,1)\n"
    "  --light-color R,G,B  light colour multiplier (default 1,1,1)\n"
    "  --light-level F    ambient and diffuse scaled by F, 0.05..3 (default 1)\n"
    "  --shading S        lambert (default), specular (Blinn-Phong highlight) or flat\n"
    "  --exposure EV      sensor gain in stops, -4..4 (default 0)\n"
    "  --camera-noise S   Gaussian colour noise in 8-bit levels, 0..40 (default 0)\n"
    "  --blur PX          Gaussian blur sigma in pixels, 0..10 (default 0)\n"
    "  --wall R,G,B       background wall colour, sRGB 0..1 (default 0.69,0.67,0.635)\n"
    "  -q, --quiet        no progress on stderr\n"
    "  -h, --help         this text\n"
    "Writes DIR/: audio.wav (16 kHz), truth.frames (FACE at 100 Hz + LABEL phones + END),\n"
    "markers.c3d, marker_map.txt, neutral.obj, identity.txt, camera.txt, video.txt,\n"
    "recording.txt (schemas/recording.md). Deterministic for a given seed. Offline: it\n"
    "plans the whole performance before writing.\n";

#define MAX_RANGES 32

typedef struct {
    speech_opts_t speech;
    const char *out, *model;
    uint64_t seed, identity_seed;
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

static void parse_ranges(const char *opt, const char *v, double r[][2], int *n, int max)
{
    char *copy = strdup(v), *save = NULL;
    for (char *tok = strtok_r(copy, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        double a, b;
        char extra;
        if (sscanf(tok, "%lf:%lf%c", &a, &b, &extra) != 2 || !(b > a) || a < 0)
            cli_usage_error("%s wants T0:T1 ranges in seconds with T1 > T0 >= 0, got '%s'", opt, tok);
        if (*n == max)
            cli_usage_error("%s: at most %d ranges", opt, max);
        r[*n][0] = a, r[*n][1] = b;
        (*n)++;
    }
    free(copy);
}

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
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
#define OPT(name) (!strcmp(a, name) && v && ++i)
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            fputs(usage, stdout);
            exit(EXIT_OK);
        } else if (OPT("--out")) o.out = v;
        else if (OPT("--prompts")) o.speech.prompts_path = v;
        else if (OPT("--first")) o.speech.first = cli_parse_long(a, v, 0, 1000000);
        else if (OPT("--count")) o.speech.count = cli_parse_long(a, v, 1, 100000);
        else if (OPT("--voice")) o.speech.voice = v;
        else if (OPT("--pause")) {
            double r[1][2]; int n = 0;
            parse_ranges(a, v, r, &n, 1);
            o.speech.pause_min_s = r[0][0], o.speech.pause_max_s = r[0][1];
        }
        else if (OPT("--audio")) o.speech.audio_path = v;
        else if (OPT("--phones")) o.speech.phones_path = v;
        else if (OPT("--model")) o.model = v;
        else if (OPT("--seed")) o.seed = (uint64_t)cli_parse_long(a, v, 0, 1L << 62);
        else if (OPT("--identity-seed")) o.identity_seed = (uint64_t)cli_parse_long(a, v, 0, 1L << 62), o.identity_seed_set = 1;
        else if (OPT("--yaw")) o.yaw = cli_parse_double(a, v, 0, 90);
        else if (OPT("--pitch")) o.pitch = cli_parse_double(a, v, 0, 60);
        else if (OPT("--roll")) o.roll = cli_parse_double(a, v, 0, 45);
        else if (OPT("--distance")) o.distance = cli_parse_double(a, v, 40, 300);
        else if (!strcmp(a, "--no-silent-motion")) o.silent_motion = 0;
        else if (!strcmp(a, "--cm-seal")) o.cm_seal = 1;
        else if (OPT("--markers")) o.markers = (int)cli_parse_long(a, v, 95, 110);
        else if (OPT("--marker-noise")) o.marker_noise_mm = cli_parse_double(a, v, 0, 10);
        else if (!strcmp(a, "--render")) o.render = 1;
        else if (OPT("--size")) {
            if (sscanf(v, "%dx%d", &o.width, &o.height) != 2 || o.width < 16 || o.height < 16 ||
                o.width > 4096 || o.height > 4096)
                cli_usage_error("--size wants WxH between 16x16 and 4096x4096, got '%s'", v);
        }
        else if (OPT("--fps")) o.fps = cli_parse_double(a, v, 1, 120);
        else if (OPT("--occlude")) parse_ranges(a, v, o.occ, &o.n_occ, MAX_RANGES);
        else if (OPT("--occluder")) {
            if (!strcmp(v, "box")) o.occluder_box = 1;
            else if (strcmp(v, "hand")) cli_usage_error("--occluder wants hand or box, got '%s'", v);
        }
        else if (OPT("--light-change")) {
            double r[1][2]; int n = 0;
            parse_ranges(a, v, r, &n, 1);
            o.light[0] = r[0][0], o.light[1] = r[0][1], o.light_set = 1;
        }
        else if (OPT("--coart")) {
            o.coart = actor_coart_from_name(v);
            if (o.coart < 0)
                cli_usage_error("--coart wants cohen-massaro or gestural, got '%s'", v);
        }
        else if (OPT("--skin")) parse_triple(a, v, o.look.skin, 0, 1), o.look.skin_set = o.look.set = 1;
        else if (OPT("--skin-texture")) o.look.skin_texture = cli_parse_double(a, v, 0, 1), o.look.set = 1;
        else if (OPT("--light-dir")) {
            parse_triple(a, v, o.look.light_dir, -100, 100);
            if (o.look.light_dir[0] == 0 && o.look.light_dir[1] == 0 && o.look.light_dir[2] == 0)
                cli_usage_error("--light-dir wants a non-zero direction, got '%s'", v);
            o.look.light_dir_set = o.look.set = 1;
        }
        else if (OPT("--light-color")) parse_triple(a, v, o.look.light_color, 0, 3), o.look.set = 1;
        else if (OPT("--light-level")) o.look.light_level = cli_parse_double(a, v, 0.05, 3), o.look.set = 1;
        else if (OPT("--shading")) {
            if (!strcmp(v, "lambert")) o.look.shading = LOOK_LAMBERT;
            else if (!strcmp(v, "specular")) o.look.shading = LOOK_SPECULAR;
            else if (!strcmp(v, "flat")) o.look.shading = LOOK_FLAT;
            else cli_usage_error("--shading wants lambert, specular or flat, got '%s'", v);
            o.look.set = 1;
        }
        else if (OPT("--exposure")) o.look.exposure_ev = cli_parse_double(a, v, -4, 4), o.look.set = 1;
        else if (OPT("--camera-noise")) o.look.noise_sigma = cli_parse_double(a, v, 0, 40), o.look.set = 1;
        else if (OPT("--blur")) o.look.blur_px = cli_parse_double(a, v, 0, 10), o.look.set = 1;
        else if (OPT("--wall")) parse_triple(a, v, o.look.wall, 0, 1), o.look.wall_set = o.look.set = 1;
        else if (OPT("--depth-noise")) o.depth_noise_mm = cli_parse_double(a, v, 0, 50);
        else if (OPT("--depth-holes")) o.depth_holes = cli_parse_double(a, v, 0, 0.9);
        else if (!strcmp(a, "-q") || !strcmp(a, "--quiet")) o.speech.verbose = 0;
        else if (a[0] == '-')
            cli_bad_option(a, "--out --prompts --first --count --voice --pause --audio --phones "
                              "--model --seed --identity-seed --yaw --pitch --roll --distance "
                              "--markers --marker-noise --size --fps --occlude --occluder "
                              "--light-change --depth-noise --depth-holes --coart --cm-seal --skin --skin-texture "
                              "--light-dir --light-color --light-level --shading --exposure "
                              "--camera-noise --blur --wall");
        else
            cli_usage_error("unexpected argument '%s'", a);
#undef OPT
    }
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
    if (frame_writer_close(w) || fclose(tf))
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
