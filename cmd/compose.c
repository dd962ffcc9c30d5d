/* compose: FIT + MOUTH -> FACE (paper Sec. 5.4): the mouth region from the regressed mouth
 * vector w^M, the rest of the face from the visual fit's w^exp, w = B+ M B w^M + B+ (I-M) B w^exp
 * (lib/compose); the MOUTH of each FIT matched by time through lib/frame/sync. */
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/cli.h"
#include "common/face_model.h"
#include "common/opts.h"
#include "compose/compose.h"
#include "frame/sync.h"
#include "frame_schema.h"
#include "model/model.h"

typedef struct {
    const char *model, *region, *domain;
    double prior;
    double max_wait_ms;
    int drop, stats;
} options;

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0,
        "face model (default $AVFACE_ROOT/data/face.model)"),
    OPT("--mouth-region", "NAME", CLI_STR, region, 0, 0,
        "the vertices (the mask M) whose shape comes from the mouth\n"
        "vector: a model region, or auto (default): the model's mouth\n"
        "region plus the skin the mouth and jaw shapes move most (lips,\n"
        "chin). ICT's own mouth region (--mouth-region mouth) holds the\n"
        "teeth, gums, socket and the lips' inner rim only: the chin then\n"
        "lies outside M and jawOpen 0.8 in w^M gives mouthFrown 1.0\n"
        "and mouthShrugLower 1.0"),
    OPT("--prior", "L", CLI_DOUBLE, prior, 0, 1e3,
        "weight (relative to B^T B's mean eigenvalue) pulling w towards\n"
        "the mouth/jaw shapes of w^M and the other shapes of w^exp, for\n"
        "the directions the geometry barely fixes (default 0.01; 0 = the\n"
        "paper's B+ exactly; lib/compose/compose.h)"),
    OPT("--domain", "NAME", CLI_STR, domain, 0, 0,
        "fit the weights on this region's vertices only (default: all\n"
        "vertices, the paper's B+), e.g. face (the skin)"),
    OPT("--max-wait-ms", "MS", CLI_DOUBLE, max_wait_ms, 0, 1e6,
        "how long (stream time) a FIT waits for its MOUTH (default 100:\n"
        "lipregress's own --max-wait-ms; raise both together)"),
    OPT("--drop-input", NULL, CLI_FLAG, drop, 0, 0, "do not pass the FIT and MOUTH frames on"),
    OPT("--stats", NULL, CLI_FLAG, stats, 0, 0,
        "at the end, one line on stderr: FIT, FACE, with and without MOUTH"),
    CLI_OPT_NO_ARGS("compose reads frames on stdin"),
};
static const cli_cmd_t cmdline = {
    "compose: combine the visual fit and the regressed mouth into the final face (Sec. 5.4).\n"
    "Usage: compose [options] < FRAMES > FRAMES\n",
    opt_table, CLI_NOPTS(opt_table), 24,
    "Each FIT frame gives one FACE frame at its time with its pose and w = clamp(B+ M B w^M +\n"
    "B+ (I - M) B w^exp, 0, 1): B the model's expression basis (neutral identity), M the\n"
    "region's 0/1 vertex mask, B+ its pseudo-inverse; both 53 x 53 products are formed once at\n"
    "start. w^M is the MOUTH frame matched by lib/frame/sync: the newest at or before the FIT's\n"
    "time and after the previous FIT's (lipregress writes one per FIT with its t_us, a few\n"
    "frames later in the stream). A FIT without such a MOUTH (a stream without audio or\n"
    "lipregress) gives w = w^exp (counted in --stats). Lookahead: a FIT waits until its MOUTH\n"
    "(a MOUTH of its time, or a later one), an END, or the frame after a FIT more than\n"
    "--max-wait-ms later has arrived (lipregress writes a FIT's MOUTH at the latest right\n"
    "after passing on such a FIT, so this is the least wait that never misses one); its FACE\n"
    "then follows. A session whose first FIT found no MOUTH that way has no lipregress\n"
    "upstream: its FITs wait no more (FACE at once) until a MOUTH arrives. Every other frame\n"
    "passes through at once, in order; END after the last FACE frames.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.region = COMPOSE_REGION_AUTO;
    o.prior = 0.01;
    o.max_wait_ms = 100;
    cli_opts_parse(&cmdline, argc, argv, &o, NULL, 0);
    return o;
}

/* FIT frames waiting for their MOUTH, oldest first (copies of the stream's frames). */
typedef struct {
    frame_t *q;
    size_t head, n, cap;
} fit_queue_t;

static void queue_push(fit_queue_t *fq, const frame_t *f)
{
    if (fq->head + fq->n == fq->cap) {
        if (fq->head) { /* slide the live frames down, keeping every slot's buffer */
            for (size_t k = 0; k < fq->n; k++) {
                frame_t t = fq->q[k];
                fq->q[k] = fq->q[fq->head + k];
                fq->q[fq->head + k] = t;
            }
            fq->head = 0;
        } else {
            size_t old = fq->cap;
            fq->q = cli_grow(fq->q, &fq->cap, fq->cap + 1, sizeof *fq->q, "FIT queue");
            for (size_t k = old; k < fq->cap; k++)
                frame_init(&fq->q[k]);
        }
    }
    frame_t *s = &fq->q[fq->head + fq->n];
    if (frame_reserve(s, f->len))
        cli_die(EXIT_RUNTIME, "out of memory");
    memcpy(s->payload, f->payload, f->len);
    s->type = f->type, s->t_us = f->t_us, s->len = f->len;
    fq->n++;
}

typedef struct {
    const options *o;
    const compose_t *comp;
    frame_sync_t *sync;
    frame_writer_t *wr;
    fit_queue_t fits;
    int64_t prev_fit_t; /* the last FIT given a FACE (a MOUTH must be newer than it) */
    int have_prev;
    int seen_mouth; /* a MOUTH arrived in this session */
    int mouthless;  /* a FIT timed out before any MOUTH: nothing upstream makes them */
    float *w;
    long n_fit, n_face, n_mouth, n_no_mouth;
} state_t;

/* Emit the FACE of every queued FIT whose MOUTH match is final (all of them when force). */
static void drain(state_t *s, int force)
{
    char err[256];
    while (s->fits.n) {
        const frame_t *ff = &s->fits.q[s->fits.head];
        const frame_t *mf = frame_sync_at(s->sync, FRAME_MOUTH, ff->t_us, 0);
        int exact = mf && mf->t_us == ff->t_us;
        if (!force && !exact && !s->mouthless) {
            if (!frame_sync_ready(s->sync, FRAME_MOUTH, ff->t_us))
                return;
            if (!s->seen_mouth)
                s->mouthless = 1; /* waited the whole window and no MOUTH ever came */
        }
        if (mf && s->have_prev && mf->t_us <= s->prev_fit_t)
            mf = NULL; /* the previous FIT's MOUTH, not this one's */
        frame_fit_t fit;
        CLI_DECODE(fit, ff, &fit, "stdin");
        frame_mouth_t mouth = {0};
        if (mf)
            CLI_DECODE(mouth, mf, &mouth, "stdin");
        compose_apply(s->comp, mf ? mouth.w_mouth : NULL, fit.w_exp, s->w);
        frame_face_t face = {{0}, {0}, (uint32_t)compose_n_exp(s->comp), s->w};
        memcpy(face.rotation, fit.rotation, sizeof face.rotation);
        memcpy(face.translation, fit.translation, sizeof face.translation);
        cli_check_write(s->wr, frame_face_write(s->wr, ff->t_us, &face, err, sizeof err), "FACE");
        s->n_face++;
        if (mf)
            s->n_mouth++;
        else
            s->n_no_mouth++;
        s->prev_fit_t = ff->t_us, s->have_prev = 1;
        frame_fit_release(&fit);
        if (mf)
            frame_mouth_release(&mouth);
        s->fits.head++, s->fits.n--;
        if (!s->fits.n)
            s->fits.head = 0;
    }
}

/* Check an input FIT or MOUTH against the model at arrival, so a bad frame is reported at its
 * place in the stream. */
static void validate(const frame_t *f, long index, uint32_t n_exp, const char *mpath)
{
    uint32_t n;
    if (f->type == FRAME_FIT) {
        frame_fit_t x;
        CLI_DECODE(fit, f, &x, "stdin");
        n = x.n_exp;
        frame_fit_release(&x);
    } else {
        frame_mouth_t x;
        CLI_DECODE(mouth, f, &x, "stdin");
        n = x.n_exp;
        frame_mouth_release(&x);
    }
    cli_check_n_exp(f->type == FRAME_FIT ? "FIT" : "MOUTH", index, n, n_exp, mpath);
}

/* The MOUTH matcher of one session. */
static frame_sync_t *new_sync(const options *o)
{
    frame_sync_t *sync = frame_sync_new((int64_t)(o->max_wait_ms * 1000.0));
    if (!sync || frame_sync_track(sync, FRAME_MOUTH, 64))
        cli_die(EXIT_RUNTIME, "out of memory");
    return sync;
}

int main(int argc, char **argv)
{
    cli_init("compose");
    options o = parse_cmdline(argc, argv);
    char err[512];
    const char *mpath;
    ml_model_t *m = cli_face_model(o.model, &mpath);
    /* w_id = 0: the ICT additive model's expression basis does not depend on the identity. */
    compose_t *comp = compose_new(m, NULL, o.region, o.domain, o.prior, err, sizeof err);
    int bad_region = strcmp(o.region, COMPOSE_REGION_AUTO) && ml_region_index(m, o.region) < 0;
    if (!comp)
        cli_die(bad_region || (o.domain && ml_region_index(m, o.domain) < 0) ? EXIT_USAGE
                                                                            : EXIT_RUNTIME,
                "%s: %s", bad_region ? "--mouth-region" : "--domain", err);
    uint32_t n_exp = ml_n_exp(m);
    ml_free(m);

    state_t s = {0};
    s.o = &o;
    s.comp = comp;
    s.sync = new_sync(&o);
    s.w = calloc(n_exp, sizeof *s.w);
    if (!s.w)
        cli_die(EXIT_RUNTIME, "out of memory");
    frame_reader_t *rd = cli_reader_open(0, "stdin");
    s.wr = cli_writer_open(1);
    frame_t f;
    frame_init(&f);
    long n_in = 0;
    int64_t last_fit_t = INT64_MIN;
    /* The newest FIT's time counts for the max-wait rule only from the next frame on:
     * lipregress may write the MOUTH it triggered right after it. */
    int64_t deferred_fit_t = 0;
    int have_deferred = 0;
    while (cli_read(rd, &f)) {
        n_in++;
        int ours = f.type == FRAME_FIT || f.type == FRAME_MOUTH;
        if (ours) {
            validate(&f, n_in - 1, n_exp, mpath);
            if (f.type == FRAME_FIT) {
                if (f.t_us < last_fit_t)
                    cli_die(EXIT_RUNTIME, "input frame %ld: FIT at %lld us is older than the "
                            "previous FIT (%lld us): FIT frames must be in time order",
                            n_in - 1, (long long)f.t_us, (long long)last_fit_t);
                last_fit_t = f.t_us;
                s.n_fit++;
                queue_push(&s.fits, &f);
            } else if (!s.seen_mouth) {
                s.seen_mouth = 1;
                s.mouthless = 0;
            }
        }
        int rc = frame_sync_push(s.sync, &f);
        if (rc == FRAME_ESCHEMA)
            cli_die(EXIT_RUNTIME, "input frame %ld: MOUTH at %lld us is older than the previous "
                    "MOUTH: MOUTH frames must be in time order", n_in - 1, (long long)f.t_us);
        if (rc)
            cli_die(EXIT_RUNTIME, "out of memory");
        if (f.type == FRAME_END) {
            drain(&s, 1); /* the FACE frames belong before the end of the stream */
            cli_check_write(s.wr, frame_write_frame(s.wr, &f), "frame");
            /* The next session (schemas/README.md: its clock restarts) is matched as if
             * alone. */
            frame_sync_free(s.sync);
            s.sync = new_sync(&o);
            s.have_prev = 0, last_fit_t = INT64_MIN;
            s.seen_mouth = s.mouthless = 0, have_deferred = 0;
        } else {
            if (!(ours && o.drop))
                cli_check_write(s.wr, frame_write_frame(s.wr, &f), "frame");
            if (have_deferred)
                frame_sync_note_event(s.sync, deferred_fit_t);
            have_deferred = f.type == FRAME_FIT;
            deferred_fit_t = f.t_us;
            drain(&s, 0);
        }
        cli_flush(s.wr);
    }
    drain(&s, 1);
    cli_close_writer(s.wr);
    if (o.stats)
        fprintf(stderr, "compose: %ld FIT frames, %ld FACE frames, %ld with MOUTH, %ld without "
                "(w = w^exp)\n", s.n_fit, s.n_face, s.n_mouth, s.n_no_mouth);
    cli_reader_close(rd);
    frame_free(&f);
    for (size_t k = 0; k < s.fits.cap; k++)
        frame_free(&s.fits.q[k]);
    free(s.fits.q);
    free(s.w);
    frame_sync_free(s.sync);
    compose_free(comp);
    return EXIT_OK;
}
