/* vmc-send: FACE frames -> an avatar app over the VMC protocol (OSC over UDP, liblo): each
 * FACE frame's expression weights under ARKit blendshape names (or a --map file's) and its head
 * pose (issue 11 item 3); every frame passes through unchanged so it can sit mid-pipe. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avatar/avatar.h"
#include "common/cli.h"
#include "common/face_model.h"
#include "common/opts.h"
#include "frame_schema.h"
#include "model/model.h"

typedef struct {
    const char *host, *model, *map;
    long port;
    double max_rate;
    int model_names, no_bundle, no_position, stats, realtime;
} options;

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--host", "H", CLI_STR, host, 0, 0, "receiver host name or address (default 127.0.0.1)"),
    OPT("--port", "P", CLI_LONG, port, 1, 65535,
        "receiver UDP port (default 39539, where VSeeFace, Warudo, VNyan\n"
        "and the EVMC4U / VMC4UE receivers listen)"),
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0,
        "face model whose expressions the FACE weights are (default\n"
        "$AVFACE_ROOT/data/face.model)"),
    OPT("--map", "FILE", CLI_STR, map, 0, 0,
        "rename or leave out shapes for other rigs: lines 'model_name\n"
        "target_name' or 'model_name -' ('#' comments); unlisted shapes keep\n"
        "their default name; shapes sharing a target are averaged"),
    OPT("--model-names", NULL, CLI_FLAG, model_names, 0, 0,
        "the model's own names (eyeBlink_L) instead of ARKit's (eyeBlinkLeft)"),
    OPT("--max-rate", "HZ", CLI_DOUBLE, max_rate, 0.001, 1e6,
        "send at most HZ frames a second of stream time (FACE timestamps);\n"
        "the others are not sent but still pass through (default: every frame)"),
    OPT("--realtime", NULL, CLI_FLAG, realtime, 0, 0,
        "replay at the stream's pace: hold each FACE frame until its time\n"
        "(after the first FACE frame's) has passed on a monotonic clock, for\n"
        "sending a recorded session (a file read at full speed would flood\n"
        "the receiver); live input needs no pacing"),
    OPT("--no-bundle", NULL, CLI_FLAG, no_bundle, 0, 0,
        "one UDP datagram per OSC message instead of one bundle per frame"),
    OPT("--no-position", NULL, CLI_FLAG, no_position, 0, 0,
        "send the head bone's position as 0 0 0 (rotation only), for\n"
        "receivers that apply bone positions"),
    OPT("--stats", NULL, CLI_FLAG, stats, 0, 0,
        "at the end, one line on stderr: FACE frames, sent, skipped by\n"
        "--max-rate, failed sends"),
    CLI_OPT_NO_ARGS("vmc-send reads frames on stdin"),
};
static const cli_cmd_t cmdline = {
    "vmc-send: send each FACE frame to an avatar app over the VMC protocol (OSC over UDP).\n"
    "Usage: vmc-send [options] < FRAMES > FRAMES\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Per FACE frame, one OSC bundle (immediate time tag) of /VMC/Ext/Blend/Val (s name, f\n"
    "weight) for each shape, /VMC/Ext/Blend/Apply, and /VMC/Ext/Bone/Pos (s \"Head\", f px py pz\n"
    "qx qy qz qw): the head pose in Unity's convention (left-handed, +x right, +y up, +z\n"
    "forward, metres), written in the avatar's frame so a turn to the performer's left turns\n"
    "the avatar to its left: our camera-frame pose (cm, +z towards the viewer; rotation w, x,\n"
    "y, z) gives position (-tx, ty, tz) / 100 and quaternion (x, -y, -z, w). The position is\n"
    "the head's place relative to the camera, not a neck offset: use --no-position for\n"
    "receivers that move the bone by it.\n"
    "Names: the model's _L/_R as ARKit's Left/Right; ARKit's single browInnerUp and cheekPuff\n"
    "get the mean of the model's two halves; ARKit's tongueOut has no shape in the model and is\n"
    "not sent (51 shapes for the ICT model's 53). UDP needs no connection: a receiver that is\n"
    "not running loses the messages but never stops the pipeline (a failed send is reported\n"
    "once on stderr and counted). Lookahead: none; each frame is passed on and flushed at once\n"
    "(after its send).\n"
    "At the end of a pipe send stdout to /dev/null.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.host = "127.0.0.1";
    o.port = AVATAR_VMC_DEFAULT_PORT;
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    return o;
}

/* The names the FACE weights are sent under, from the model (and --map). Exits on error. */
static avatar_map_t *load_map(const options *o, uint32_t *n_exp, const char **mpath)
{
    char err[512];
    ml_model_t *m = cli_face_model(o->model, mpath);
    *n_exp = ml_n_exp(m);
    const char **names = calloc(*n_exp ? *n_exp : 1, sizeof *names);
    if (!names)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (uint32_t i = 0; i < *n_exp; i++)
        names[i] = ml_expr_name(m, i);
    avatar_map_t *map = avatar_map_new(names, *n_exp, !o->model_names, err, sizeof err);
    free(names);
    ml_free(m);
    if (!map)
        cli_die(EXIT_RUNTIME, "face model '%s': %s", *mpath, err);
    if (o->map) {
        int rc = avatar_map_load(map, o->map, err, sizeof err);
        if (rc) {
            avatar_map_free(map);
            cli_die(rc == AVATAR_EFORMAT ? EXIT_USAGE : EXIT_RUNTIME, "--map: %s", err);
        }
    }
    return map;
}

int main(int argc, char **argv)
{
    cli_init("vmc-send");
    options o = parse_cmdline(argc, argv);
    char err[512];
    avatar_vmc_t *vmc = NULL;
    int rc = avatar_vmc_open(o.host, (int)o.port, !o.no_bundle, &vmc, err, sizeof err);
    if (rc)
        cli_die(rc == AVATAR_EARG ? EXIT_USAGE : EXIT_RUNTIME, "%s (check --host)", err);
    uint32_t n_exp;
    const char *mpath;
    avatar_map_t *map = load_map(&o, &n_exp, &mpath);
    uint32_t n_tgt = avatar_map_n_targets(map);
    const char **tnames = calloc(n_tgt + 1, sizeof *tnames);
    float *values = calloc(n_tgt + 1, sizeof *values);
    if (!tnames || !values)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (uint32_t k = 0; k < n_tgt; k++)
        tnames[k] = avatar_map_target(map, k);

    frame_reader_t *rd = cli_reader_open(0, "stdin");
    frame_writer_t *wr = cli_writer_open(1);
    frame_t f;
    frame_init(&f);
    int64_t t_first = 0;
    long n_in = 0, n_face = 0, n_sent = 0, n_skipped = 0, n_failed = 0;
    /* --max-rate on stream time: a frame is sent once its time reaches `due`; due then
     * advances one period, so a 60 Hz stream at --max-rate 25 sends 25 a second on average.
     * After a gap longer than a period the schedule restarts from the frame sent. The 1 ms
     * slack keeps a 30 Hz stream (33333 us steps) whole at --max-rate 30. */
    const double period_us = o.max_rate > 0 ? 1e6 / o.max_rate : 0;
    double due = 0;
    int have_due = 0;
    while (cli_read(rd, &f)) {
        n_in++;
        if (f.type == FRAME_FACE) {
            frame_face_t face;
            cli_decode_face(&f, n_in - 1, n_exp, mpath, &face);
            if (o.realtime) {
                if (!n_face)
                    t_first = f.t_us;
                cli_pace_until(f.t_us > t_first ? f.t_us - t_first : 0);
            }
            n_face++;
            int send = 1;
            if (period_us > 0) {
                double t = (double)f.t_us;
                if (have_due && t + 1000.0 < due) {
                    send = 0;
                } else {
                    due = have_due && t - due < period_us ? due + period_us : t + period_us;
                    have_due = 1;
                }
            }
            if (send) {
                float pos[3], quat[4];
                avatar_map_apply(map, face.w_exp, values);
                avatar_pose_to_vmc(face.rotation, face.translation, pos, quat);
                if (o.no_position)
                    pos[0] = pos[1] = pos[2] = 0;
                if (avatar_vmc_send(vmc, tnames, values, n_tgt, pos, quat, err, sizeof err)) {
                    if (!n_failed)
                        cli_warn("%s (UDP: the frames keep flowing; is the receiver running "
                                 "on %s port %ld?)", err, o.host, o.port);
                    n_failed++;
                } else {
                    n_sent++;
                }
            } else {
                n_skipped++;
            }
            frame_face_release(&face);
        }
        cli_check_write(wr, frame_write_frame(wr, &f), "frame");
        cli_flush(wr);
    }
    cli_close_writer(wr);
    if (o.stats)
        fprintf(stderr, "vmc-send: %ld FACE frames, %ld sent to %s:%ld, %ld skipped by "
                "--max-rate, %ld failed sends\n", n_face, n_sent, avatar_vmc_address(vmc), o.port,
                n_skipped, n_failed);
    cli_reader_close(rd);
    frame_free(&f);
    free(tnames);
    free(values);
    avatar_map_free(map);
    avatar_vmc_free(vmc);
    return EXIT_OK;
}
