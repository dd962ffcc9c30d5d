/* aveval: evaluate FACE (or MOUTH, FIT) frames against avsynth ground truth or against a
 * reference stream (paper Sec. 6.1: Avd and Cor of the mouth vertices, Tables 1-3; the error
 * curve over time, Figs. 6 and 8). The metrics are lib/eval's. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/cli.h"
#include "common/opts.h"
#include "common/face_model.h"
#include "eval/eval.h"
#include "frame_schema.h"
#include "image/image.h"
#include "model/model.h"
#include "phone/phone.h"

enum { T_FACE, T_MOUTH, T_FIT };
enum { SEG_ALL, SEG_CLEAR, SEG_OCCLUDED, SEG_SILENT, SEG_EXTREME, N_SEG };
static const char *seg_names[N_SEG] = {"all", "clear", "occluded", "silent", "extreme"};

typedef struct {
    const char *truth, *recording, *reference, *model, *csv, *png;
    int type, ref_type, json;
    double yaw_deg, max_gap_ms;
} options;

static int parse_type(const char *opt, const char *v)
{
    if (!strcmp(v, "face"))
        return T_FACE;
    if (!strcmp(v, "mouth"))
        return T_MOUTH;
    if (!strcmp(v, "fit"))
        return T_FIT;
    cli_usage_error("%s wants face, mouth or fit, got '%s'", opt, v);
}

static void type_opt(void *o, const char *opt, const char *v)
{
    ((options *)o)->type = parse_type(opt, v);
}
static void ref_type_opt(void *o, const char *opt, const char *v)
{
    ((options *)o)->ref_type = parse_type(opt, v);
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--truth", "FILE", CLI_STR, truth, 0, 0,
        "avsynth's ground truth (FACE frames at 100 Hz, LABEL phones)"),
    OPT("--recording", "DIR", CLI_STR, recording, 0, 0,
        "the recording.txt with the occlusion ranges (default: the truth\n"
        "file's directory)"),
    OPT("--reference", "FILE", CLI_STR, reference, 0, 0,
        "instead of --truth: compare with another stream (e.g. audio-only\n"
        "vs visual-only on real clips without 3D truth)"),
    CLI_OPT_CALL("--type", "T", type_opt,
                 "frames of STREAM to evaluate: face (default), mouth or fit"),
    CLI_OPT_CALL("--ref-type", "T", ref_type_opt,
                 "frames of the --reference stream (default: --type)"),
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0,
        "face model (default $AVFACE_ROOT/data/face.model)"),
    OPT("--yaw-deg", "D", CLI_DOUBLE, yaw_deg, 0, 180,
        "extreme pose: |true head yaw| beyond D degrees (default 25)"),
    OPT("--max-gap-ms", "MS", CLI_DOUBLE, max_gap_ms, 0, 1e7,
        "a frame is evaluated when a truth/reference frame lies at most MS\n"
        "at or before it (default 50)"),
    OPT("--json", NULL, CLI_FLAG, json, 0, 0,
        "one JSON object per line per segment instead of the table"),
    OPT("--csv", "FILE", CLI_STR, csv, 0, 0,
        "per frame: t_us, occluded, silent, extreme, error (cm), lip opening\n"
        "true and estimated (cm), true yaw (deg)"),
    OPT("--png", "FILE", CLI_STR, png, 0, 0,
        "the error over time (blue; grid every 0.1 cm, or 0.5/1 cm for\n"
        "large errors), occluded spans shaded red, silent ones grey"),
};
static const cli_cmd_t cmdline = {
    "aveval: mouth accuracy of a tracked stream against ground truth (paper Sec. 6.1).\n"
    "Usage: aveval (--truth DIR/truth.frames | --reference STREAM2) [options] < STREAM\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Each evaluated frame at t is compared with the truth (reference) frame nearest in time at\n"
    "or before t. Both weight vectors give the face model's mouth vertices on the neutral\n"
    "identity (w_id = 0, no pose). Avd: mean over frames of the mean vertex distance (cm). Cor:\n"
    "mean over the mouth vertices and axes of the Pearson correlation of the estimated and\n"
    "true trajectories (trajectories whose true std is below 0.001 cm are skipped and counted;\n"
    "an estimate without variance counts r = 0; no usable trajectory gives n/a / null). Lip\n"
    "opening: the distance between the inner upper and lower lip vertices at the mouth centre\n"
    "(the midline pair that jawOpen opens most; ICT: model vertices 5533 and 5517), its\n"
    "Pearson r and mean absolute error. Segments: all; clear and occluded (recording.txt\n"
    "'occlude T0 T1' lines); silent (inside a truth LABEL of the silence phone sil); extreme\n"
    "(|true yaw| > --yaw-deg). With --reference, silent needs truth labels and is left out;\n"
    "extreme uses the reference pose (FACE, FIT). Exit 1 when nothing could be evaluated.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.yaw_deg = 25;
    o.max_gap_ms = 50;
    o.ref_type = -1;
    int pos[1];
    if (cli_opts_parse(&cmdline, argc, argv, &o, pos, 1))
        cli_usage_error("unexpected argument '%s' (the stream to evaluate comes on stdin)",
                        argv[pos[0]]);
    if (!o.truth == !o.reference)
        cli_usage_error("give exactly one of --truth FILE and --reference FILE");
    if (o.ref_type < 0)
        o.ref_type = o.type;
    return o;
}

static const char *type_name(int t) { return t == T_FACE ? "FACE" : t == T_MOUTH ? "MOUTH" : "FIT"; }
static uint16_t type_code(int t)
{
    return t == T_FACE ? FRAME_FACE : t == T_MOUTH ? FRAME_MOUTH : FRAME_FIT;
}

/* Frames of one type in time order: t, weights (n_exp each), pose when the type has one. */
typedef struct {
    size_t n, cap_t, cap_w, cap_q;
    int64_t *t;
    float *w, *q;
    int has_pose;
} track_t;

/* Weights and pose of a FACE / MOUTH / FIT frame; 0, or exit 1 naming where. */
static void take(const frame_t *f, int type, uint32_t n_exp, const char *where, track_t *tr)
{
    uint32_t n;
    const float *w, *q = NULL;
    frame_face_t fa;
    frame_mouth_t mo;
    frame_fit_t fi;
    if (type == T_FACE) {
        CLI_DECODE(face, f, &fa, where);
        n = fa.n_exp, w = fa.w_exp, q = fa.rotation;
    } else if (type == T_MOUTH) {
        CLI_DECODE(mouth, f, &mo, where);
        n = mo.n_exp, w = mo.w_mouth;
    } else {
        CLI_DECODE(fit, f, &fi, where);
        n = fi.n_exp, w = fi.w_exp, q = fi.rotation;
    }
    if (n != n_exp)
        cli_die(EXIT_RUNTIME, "%s: %s frame at %lld us has %u expression weights, the face "
                "model %u (give the model it was made with: -m)", where, type_name(type),
                (long long)f->t_us, n, n_exp);
    if (tr->n && f->t_us < tr->t[tr->n - 1])
        cli_die(EXIT_RUNTIME, "%s: %s frame at %lld us is older than the one before (%lld us): "
                "frames of a type must be in time order", where, type_name(type),
                (long long)f->t_us, (long long)tr->t[tr->n - 1]);
    tr->t = cli_grow(tr->t, &tr->cap_t, tr->n + 1, sizeof *tr->t, "frames");
    tr->w = cli_grow(tr->w, &tr->cap_w, (tr->n + 1) * n_exp, sizeof *tr->w, "weights");
    tr->t[tr->n] = f->t_us;
    memcpy(tr->w + tr->n * n_exp, w, n_exp * sizeof *w);
    tr->has_pose = q != NULL;
    if (q) {
        tr->q = cli_grow(tr->q, &tr->cap_q, (tr->n + 1) * 4, sizeof *tr->q, "poses");
        memcpy(tr->q + tr->n * 4, q, 4 * sizeof *q);
    }
    tr->n++;
    if (type == T_FACE)
        frame_face_release(&fa);
    else if (type == T_MOUTH)
        frame_mouth_release(&mo);
    else
        frame_fit_release(&fi);
}

typedef struct {
    size_t n, cap0, cap1;
    int64_t *t0, *t1;
} spans_t;

static void span_add(spans_t *s, int64_t a, int64_t b)
{
    s->t0 = cli_grow(s->t0, &s->cap0, s->n + 1, sizeof *s->t0, "spans");
    s->t1 = cli_grow(s->t1, &s->cap1, s->n + 1, sizeof *s->t1, "spans");
    s->t0[s->n] = a, s->t1[s->n] = b;
    s->n++;
}

static int in_spans(const spans_t *s, int64_t t)
{
    for (size_t k = 0; k < s->n; k++)
        if (t >= s->t0[k] && t < s->t1[k])
            return 1;
    return 0;
}

/* Read the truth or reference file: frames of type into tr, silence LABEL spans into sil. */
static void read_stream_file(const char *path, const char *what, int type, uint32_t n_exp,
                             track_t *tr, spans_t *sil)
{
    int fd = open(path, O_RDONLY);
    if (fd < 0)
        cli_die(EXIT_RUNTIME, "cannot open %s '%s': %s%s", what, path, strerror(errno),
                !strcmp(what, "truth") ? " (avsynth --out DIR writes DIR/truth.frames)" : "");
    frame_reader_t *r = cli_reader_open(fd, path);
    frame_t f;
    frame_init(&f);
    char where[600];
    snprintf(where, sizeof where, "%s '%s'", what, path);
    const char *sil_name = phoneset_name(PHONE_SIL);
    while (cli_read(r, &f)) {
        if (f.type == type_code(type)) {
            take(&f, type, n_exp, where, tr);
        } else if (f.type == FRAME_LABEL && sil) {
            frame_label_t l;
            CLI_DECODE(label, &f, &l, where);
            if (!strcmp(l.name, sil_name))
                span_add(sil, f.t_us, f.t_us + (int64_t)l.duration_us);
            frame_label_release(&l);
        }
    }
    frame_free(&f);
    cli_reader_close(r);
    close(fd);
    if (!tr->n)
        cli_die(EXIT_RUNTIME, "%s has no %s frames (--%s wants %s)", where, type_name(type),
                sil ? "truth" : "ref-type", sil ? "avsynth's truth.frames" : "its frame type");
}

/* Index of the frame with the largest t <= t_us, or -1. */
static long at_or_before(const track_t *tr, int64_t t_us)
{
    if (!tr->n || tr->t[0] > t_us)
        return -1;
    size_t lo = 0, hi = tr->n; /* t[lo] <= t_us < t[hi] */
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (tr->t[mid] <= t_us)
            lo = mid;
        else
            hi = mid;
    }
    return (long)lo;
}

typedef struct {
    int64_t t;
    uint8_t flags; /* bit per segment */
    double err, open_true, open_est, yaw;
} row_t;

static void json_num(const char *key, double v, int last)
{
    if (isfinite(v))
        printf("\"%s\":%.6g%s", key, v, last ? "" : ",");
    else
        printf("\"%s\":null%s", key, last ? "" : ",");
}

static void print_num(double v, int width, int prec)
{
    if (isfinite(v))
        printf(" %*.*f", width, prec, v);
    else
        printf(" %*s", width, "n/a");
}

static void write_png(const char *path, const row_t *rows, size_t n, const spans_t *occ,
                      const spans_t *sil)
{
    const int W = 1000, H = 300;
    uint8_t *rgb = malloc((size_t)W * H * 3);
    int64_t *t = malloc(n * sizeof *t);
    double *v = malloc(n * sizeof *v);
    if (!rgb || !t || !v)
        cli_die(EXIT_RUNTIME, "out of memory for the plot");
    double vmax = 0;
    for (size_t i = 0; i < n; i++) {
        t[i] = rows[i].t, v[i] = rows[i].err;
        if (isfinite(v[i]) && v[i] > vmax)
            vmax = v[i];
    }
    double step = vmax > 5 ? 1.0 : vmax > 1 ? 0.5 : 0.1;
    double v_hi = step * ceil(vmax * 1.1 / step);
    if (!(v_hi > 0))
        v_hi = step;
    int64_t t_lo = rows[0].t, t_hi = rows[n - 1].t > t_lo ? rows[n - 1].t : t_lo + 1;
    size_t ns = sil->n + occ->n;
    eval_span_t *sp = malloc((ns + 1) * sizeof *sp);
    if (!sp)
        cli_die(EXIT_RUNTIME, "out of memory for the plot");
    for (size_t k = 0; k < sil->n; k++) /* silent first: occlusion shading goes over it */
        sp[k] = (eval_span_t){sil->t0[k], sil->t1[k], {225, 225, 225}};
    for (size_t k = 0; k < occ->n; k++)
        sp[sil->n + k] = (eval_span_t){occ->t0[k], occ->t1[k], {255, 200, 200}};
    static const uint8_t blue[3] = {20, 60, 200};
    char err[256];
    if (eval_plot_frame(rgb, W, H, t_lo, t_hi, v_hi, step, sp, ns) ||
        eval_plot_curve(rgb, W, H, t_lo, t_hi, v_hi, t, v, n, blue))
        cli_die(EXIT_RUNTIME, "cannot draw the plot");
    if (image_png_write_rgb(path, W, H, rgb, err, sizeof err))
        cli_die(EXIT_RUNTIME, "--png: %s", err);
    free(rgb), free(t), free(v), free(sp);
}

/* The occlusion spans of recording.txt (--recording DIR, else beside the truth file): 1 when
 * read, 0 when there is none to read (a warning when the truth's directory lacks one). */
static int read_occlusion_spans(const options *o, spans_t *occ)
{
    char rpath[4096], err[512];
    if (o->recording) {
        snprintf(rpath, sizeof rpath, "%s/recording.txt", o->recording);
    } else if (o->truth) {
        const char *slash = strrchr(o->truth, '/');
        int len = slash ? (int)(slash - o->truth) : 1;
        snprintf(rpath, sizeof rpath, "%.*s/recording.txt", len, slash ? o->truth : ".");
    } else {
        return 0;
    }
    int rc = eval_read_occlusions(rpath, &occ->t0, &occ->t1, &occ->n, err, sizeof err);
    if (rc == EVAL_EIO && !o->recording) {
        cli_warn("no '%s': no occluded segment (give --recording DIR)", rpath);
        return 0;
    }
    if (rc)
        cli_die(EXIT_RUNTIME, "--recording: %s", err);
    return 1;
}

/* What the frames are compared on: the mouth vertices of the neutral identity. */
typedef struct {
    ml_subset_t *sub;
    uint32_t n_mouth, lip_u, lip_l, NE;
    const uint32_t *mouth;
} mouth_t;

/* Which segments a frame belongs to, and the ranges that decide it. */
typedef struct {
    spans_t sil, occ;
    int have_sil, have_occ, have_pose;
} segments_t;

/* Compare each frame of est with the ref frame at or before it (within --max-gap-ms) into
 * rows[] and the segments' accumulators, one --csv line each; returns the rows filled. */
static size_t compare_tracks(const options *o, const mouth_t *mo, const track_t *est,
                             const track_t *ref, const segments_t *sg, eval_acc_t *acc[N_SEG],
                             row_t *rows, FILE *csv, size_t *unmatched)
{
    const uint32_t NE = mo->NE, n_mouth = mo->n_mouth;
    float *pe = malloc(3 * (size_t)n_mouth * sizeof *pe);
    float *pt = malloc(3 * (size_t)n_mouth * sizeof *pt);
    if (!pe || !pt)
        cli_die(EXIT_RUNTIME, "out of memory");
    size_t n_rows = 0;
    const int64_t gap = (int64_t)(o->max_gap_ms * 1000.0);
    if (csv)
        fprintf(csv, "t_us,occluded,silent,extreme,err_cm,open_true_cm,open_est_cm,yaw_deg\n");
    for (size_t i = 0; i < est->n; i++) {
        long k = at_or_before(ref, est->t[i]);
        if (k < 0 || est->t[i] - ref->t[k] > gap) {
            ++*unmatched;
            continue;
        }
        ml_subset_eval(mo->sub, est->w + i * NE, pe);
        ml_subset_eval(mo->sub, ref->w + (size_t)k * NE, pt);
        double oe = eval_mean_distance(pe + 3 * mo->lip_u, pe + 3 * mo->lip_l, 1);
        double ot = eval_mean_distance(pt + 3 * mo->lip_u, pt + 3 * mo->lip_l, 1);
        row_t r = {est->t[i], 1u << SEG_ALL, eval_mean_distance(pe, pt, n_mouth), ot, oe, NAN};
        int occluded = sg->have_occ && in_spans(&sg->occ, r.t);
        r.flags |= 1u << (occluded ? SEG_OCCLUDED : SEG_CLEAR);
        if (sg->have_sil && in_spans(&sg->sil, r.t))
            r.flags |= 1u << SEG_SILENT;
        if (sg->have_pose) {
            r.yaw = eval_yaw_deg(ref->q + (size_t)k * 4);
            if (fabs(r.yaw) > o->yaw_deg)
                r.flags |= 1u << SEG_EXTREME;
        }
        for (int s = 0; s < N_SEG; s++)
            if (r.flags & (1u << s))
                eval_acc_add(acc[s], pe, pt, oe, ot);
        rows[n_rows++] = r;
        if (csv)
            fprintf(csv, "%lld,%d,%d,%d,%.6f,%.6f,%.6f,%.3f\n", (long long)r.t,
                    !!(r.flags & (1u << SEG_OCCLUDED)), !!(r.flags & (1u << SEG_SILENT)),
                    !!(r.flags & (1u << SEG_EXTREME)), r.err, ot, oe, r.yaw);
    }
    free(pe), free(pt);
    return n_rows;
}

/* The table (or --json lines) of the segments there are data for. */
static void print_results(const options *o, const mouth_t *mo, const segments_t *sg,
                          eval_acc_t *acc[N_SEG], size_t n_est, size_t n_ref, size_t n_rows,
                          size_t unmatched)
{
    const char *against = o->truth ? "truth" : "reference";
    if (!o->json) {
        printf("aveval: %zu %s frames against %zu %s %s frames: %zu evaluated, %zu without one "
               "within %g ms before\n", n_est, type_name(o->type), n_ref, against,
               type_name(o->truth ? T_FACE : o->ref_type), n_rows, unmatched, o->max_gap_ms);
        printf("%-9s %7s %9s %7s %11s %7s %10s\n", "segment", "frames", "Avd_cm", "Cor",
               "traj_used", "open_r", "open_mae");
    }
    for (int s = 0; s < N_SEG; s++) {
        if ((s == SEG_SILENT && !sg->have_sil) || (s == SEG_EXTREME && !sg->have_pose) ||
            ((s == SEG_OCCLUDED || s == SEG_CLEAR) && !sg->have_occ))
            continue;
        eval_result_t r;
        eval_acc_result(acc[s], &r);
        if (o->json) {
            printf("{\"segment\":\"%s\",\"type\":\"%s\",\"against\":\"%s\",\"frames\":%zu,",
                   seg_names[s], type_name(o->type), against, r.frames);
            json_num("avd_cm", r.avd_cm, 0);
            json_num("cor", r.cor, 0);
            printf("\"cor_trajectories\":%zu,\"cor_skipped\":%zu,", r.cor_used, r.cor_skipped);
            json_num("open_cor", r.open_cor, 0);
            json_num("open_mae_cm", r.open_mae_cm, 0);
            json_num("open_true_mean_cm", r.open_true_mean_cm, 0);
            json_num("open_est_mean_cm", r.open_est_mean_cm, 1);
            printf("}\n");
        } else {
            printf("%-9s %7zu", seg_names[s], r.frames);
            print_num(r.avd_cm, 9, 4);
            print_num(r.cor, 7, 3);
            printf(" %5zu/%-5zu", r.cor_used, r.cor_used + r.cor_skipped);
            print_num(r.open_cor, 7, 3);
            print_num(r.open_mae_cm, 10, 4);
            printf("\n");
        }
    }
    if (!o->json)
        printf("Cor over trajectories with true std >= %g cm (the others skipped); lip opening "
               "= model vertices %u - %u.%s%s\n", EVAL_MIN_STD_CM, mo->mouth[mo->lip_u],
               mo->mouth[mo->lip_l],
               sg->have_occ ? "" : " No occlusion ranges: clear/occluded left out.",
               sg->have_pose ? "" : " No pose: extreme left out.");
}

int main(int argc, char **argv)
{
    cli_init("aveval");
    options o = parse_cmdline(argc, argv);
    char err[512];
    const char *mpath;
    ml_model_t *m = cli_face_model(o.model, &mpath);
    mouth_t mo = {0};
    mo.NE = ml_n_exp(m);
    mo.mouth = ml_mouth_vertices(m, &mo.n_mouth);
    if (eval_lip_pair(m, &mo.lip_u, &mo.lip_l, err, sizeof err))
        cli_die(EXIT_RUNTIME, "face model '%s': %s", mpath, err);
    if (!(mo.sub = ml_subset_new(m, mo.mouth, mo.n_mouth, NULL, err, sizeof err)))
        cli_die(EXIT_RUNTIME, "%s", err);
    FILE *csv = NULL;
    if (o.csv && !(csv = fopen(o.csv, "w")))
        cli_die(EXIT_RUNTIME, "--csv: cannot write '%s': %s", o.csv, strerror(errno));

    /* Truth or reference, and the segments' time ranges. */
    track_t ref = {0};
    segments_t sg = {0};
    if (o.truth) {
        read_stream_file(o.truth, "truth", T_FACE, mo.NE, &ref, &sg.sil);
        sg.have_sil = 1;
    } else {
        read_stream_file(o.reference, "reference", o.ref_type, mo.NE, &ref, NULL);
    }
    sg.have_occ = read_occlusion_spans(&o, &sg.occ);
    sg.have_pose = ref.has_pose;

    /* The stream. */
    track_t est = {0};
    frame_reader_t *rd = cli_reader_open(0, "stdin");
    frame_t f;
    frame_init(&f);
    while (cli_read(rd, &f))
        if (f.type == type_code(o.type))
            take(&f, o.type, mo.NE, "stdin", &est);
    frame_free(&f);
    cli_reader_close(rd);
    if (!est.n)
        cli_die(EXIT_RUNTIME, "no %s frames on stdin (--type face|mouth|fit chooses which)",
                type_name(o.type));

    eval_acc_t *acc[N_SEG];
    for (int s = 0; s < N_SEG; s++)
        if (!(acc[s] = eval_acc_new(mo.n_mouth)))
            cli_die(EXIT_RUNTIME, "out of memory");
    row_t *rows = malloc(est.n * sizeof *rows);
    if (!rows)
        cli_die(EXIT_RUNTIME, "out of memory");
    size_t unmatched = 0;
    size_t n_rows = compare_tracks(&o, &mo, &est, &ref, &sg, acc, rows, csv, &unmatched);
    if (csv && fclose(csv))
        cli_die(EXIT_RUNTIME, "--csv: cannot write '%s': %s", o.csv, strerror(errno));
    if (!n_rows)
        cli_die(EXIT_RUNTIME, "none of the %zu %s frames has a %s frame at most %g ms before "
                "it (same clock? --max-gap-ms)", est.n, type_name(o.type),
                o.truth ? "truth" : "reference", o.max_gap_ms);
    if (o.png)
        write_png(o.png, rows, n_rows, &sg.occ, &sg.sil);
    print_results(&o, &mo, &sg, acc, est.n, ref.n, n_rows, unmatched);
    for (int s = 0; s < N_SEG; s++)
        eval_acc_free(acc[s]);
    free(rows);
    free(ref.t), free(ref.w), free(ref.q), free(est.t), free(est.w), free(est.q);
    free(sg.sil.t0), free(sg.sil.t1), free(sg.occ.t0), free(sg.occ.t1);
    ml_subset_free(mo.sub);
    ml_free(m);
    return EXIT_OK;
}
