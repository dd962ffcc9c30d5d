/* Calibrated causal silence score (issue 16; paper Sec. 5.3's c^a rule). See silence.h. */
#include "dnn/silence.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "util/err.h"

#define WIN 400      /* samples: the PLP window, 25 ms at 16 kHz */
#define HOP 160      /* samples: 10 ms */
#define LAG_MIN 40   /* 2.5 ms: 400 Hz */
#define LAG_MAX 200  /* 12.5 ms: 80 Hz */
#define FLOOR_DB -90.0
#define SNR_CAP 40.0
#define LEVEL_STEP 1.0   /* dB per frame of the quantile trackers */
#define LEVEL_QLO 0.1    /* the low tracker's quantile (the background) */
#define LEVEL_QHI 0.9    /* the high one's (the speech) */
#define LEVEL_RANGE 10.0 /* dB: the smallest range the level is scaled by */
#define GATE_MEAN 50     /* windows: the onset gate's running mean */
#define RECENT_MAX 100   /* windows: the longest recent-level span (recent_frames) */

typedef struct {
    float energy_db, periodicity;
} cue_t;

struct dnn_sil {
    dnn_sil_config_t cfg;
    float ring[2 * WIN]; /* the last WIN samples, each stored twice: ring[pos .. pos + WIN)
                          * is the window, oldest first */
    size_t pos;
    size_t n_win;     /* samples seen, up to WIN */
    size_t since_hop; /* samples since the last completed window */
    long completed;   /* windows completed */
    cue_t *q;         /* cues of completed, not yet scored windows (FIFO) */
    size_t q_head, q_len, q_cap;
    long scored;
    double floor_db, zs;
    double lo_db, hi_db;        /* the level's quantile trackers */
    double mean_db;             /* the onset gate's running mean */
    int pre_onset, onset_run;   /* no onset yet; windows in a row above the mean + gate_db */
    double recent[RECENT_MAX];  /* the last levels, recent[scored % RECENT_MAX] the newest */
};

dnn_sil_config_t dnn_sil_default_config(void)
{
    /* scripts/acoustic-silence-fit on the dev set (cathy's training split, training noises:
     * clean, babble, fan, street, hum at 10 dB, three lead-ins): under clear speech called
     * silence no more often than with the posterior alone and than 1 % (issue 16's target) in
     * any condition, the largest summed gain in silences found and (twice) lead-in called
     * silence, less 3 x the in-word silence above the posterior's + 3 points and 10 x any loss.
     * The snr cue and the hold did not pay (0); the recent level's span, 20 windows, was chosen
     * there too (10 and 40 did worse). Session 7's weights (without the recent level and the
     * 1 % cap): 1.8, 1, 0, 0, 0.02, 0, -5, 8, 6, 3. */
    dnn_sil_config_t c = {6.2, 1.0, 0, -1, 0.02, 0.0, -5, 5, 6, 3, -4, 20};
    return c;
}

static int bad(double v, double lo, double hi)
{
    return !isfinite(v) || v < lo || v > hi;
}

/* err_set, then NULL (dnn_sil_new's failures). */
static dnn_sil_t *fail(char *err, size_t errsz, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static dnn_sil_t *fail(char *err, size_t errsz, const char *fmt, ...)
{
    if (err && errsz) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errsz, fmt, ap);
        va_end(ap);
    }
    return NULL;
}

dnn_sil_t *dnn_sil_new(const dnn_sil_config_t *cfg, char *err, size_t errsz)
{
    if (bad(cfg->bias, -100, 100) || bad(cfg->w_post, -100, 100) || bad(cfg->w_snr, -100, 100) ||
        bad(cfg->w_per, -100, 100))
        return fail(err, errsz, "silence score weights must be finite, within +-100");
    if (bad(cfg->rise_db, 0, 10))
        return fail(err, errsz, "noise floor rise %g dB per frame is outside 0..10",
                    cfg->rise_db);
    if (bad(cfg->hold, 0, 0.999))
        return fail(err, errsz, "silence hold %g is outside 0..0.999", cfg->hold);
    if (bad(cfg->w_level, -100, 100) || bad(cfg->w_gate, 0, 100))
        return fail(err, errsz,
                    "silence level weight %g or gate weight %g is outside -100..100 / 0..100",
                    cfg->w_level, cfg->w_gate);
    if (bad(cfg->w_recent, -100, 100) ||
        (cfg->w_recent != 0 && (bad(cfg->recent_frames, 1, RECENT_MAX) ||
                            cfg->recent_frames != floor(cfg->recent_frames))))
        return fail(err, errsz,
                    "silence recent-level weight %g over %g windows is outside -100..100, "
                    "1..%d whole windows", cfg->w_recent, cfg->recent_frames, RECENT_MAX);
    if (cfg->w_gate != 0 && (bad(cfg->gate_db, 0, 60) || bad(cfg->gate_frames, 1, 100) ||
                         cfg->gate_frames != floor(cfg->gate_frames)))
        return fail(err, errsz,
                    "silence onset gate %g dB over %g windows is outside 0..60 dB, 1..100 "
                    "whole windows", cfg->gate_db, cfg->gate_frames);
    dnn_sil_t *s = calloc(1, sizeof *s);
    if (!s)
        return fail(err, errsz, "out of memory");
    s->cfg = *cfg;
    dnn_sil_reset(s);
    return s;
}

void dnn_sil_free(dnn_sil_t *s)
{
    if (!s)
        return;
    free(s->q);
    free(s);
}

void dnn_sil_reset(dnn_sil_t *s)
{
    s->n_win = s->since_hop = s->pos = 0;
    s->completed = s->scored = 0;
    s->q_head = s->q_len = 0;
    s->floor_db = NAN;
    s->zs = NAN;
    s->lo_db = s->hi_db = s->mean_db = NAN;
    s->pre_onset = 1;
    s->onset_run = 0;
}

/* The relative level of energy e (see silence.h), the trackers moved past it. */
static double level_of(dnn_sil_t *s, double e)
{
    if (isnan(s->lo_db)) {
        s->lo_db = e;
        s->hi_db = e + LEVEL_RANGE;
    } else {
        s->lo_db += e < s->lo_db ? -LEVEL_STEP * (1 - LEVEL_QLO) : LEVEL_STEP * LEVEL_QLO;
        s->hi_db += e < s->hi_db ? -LEVEL_STEP * (1 - LEVEL_QHI) : LEVEL_STEP * LEVEL_QHI;
    }
    double v = (e - s->lo_db) / fmax(s->hi_db - s->lo_db, LEVEL_RANGE);
    return fmin(fmax(v, -0.5), 1.5);
}

/* The onset gate (see silence.h) at the window just taken (s->scored counts it), energy e:
 * 1 before the onset. */
static int gate_of(dnn_sil_t *s, double e)
{
    if (!s->pre_onset)
        return 0;
    if (isnan(s->mean_db))
        s->mean_db = e;
    s->onset_run = e > s->mean_db + s->cfg.gate_db ? s->onset_run + 1 : 0;
    if (s->onset_run >= (int)s->cfg.gate_frames) {
        s->pre_onset = 0;
        return 0;
    }
    long n = s->scored + 1 < GATE_MEAN ? s->scored + 1 : GATE_MEAN;
    s->mean_db += (e - s->mean_db) / (double)n;
    return 1;
}

/* The recent level (see silence.h) with level v of the window just taken (s->scored counts
 * it): the largest of the last min(recent_frames, scored) levels. */
static double recent_of(dnn_sil_t *s, double v)
{
    s->recent[(s->scored - 1) % RECENT_MAX] = v;
    long n = s->cfg.w_recent != 0 ? (long)s->cfg.recent_frames : 1;
    if (n > s->scored)
        n = s->scored;
    double m = v;
    for (long i = 1; i < n; i++)
        m = fmax(m, s->recent[(s->scored - 1 - i) % RECENT_MAX]);
    return m;
}

/* Energy (dB, mean removed) and periodicity of the window x[0..WIN). */
static cue_t window_cues(const float *x)
{
    double mean = 0;
    for (int i = 0; i < WIN; i++)
        mean += x[i];
    mean /= WIN;
    float y[WIN];
    double e = 0;
    for (int i = 0; i < WIN; i++) {
        y[i] = (float)(x[i] - mean);
        e += (double)y[i] * y[i];
    }
    cue_t c;
    c.energy_db = (float)fmax(10.0 * log10(e / WIN + 1e-12), FLOOR_DB);
    /* Normalised autocorrelation r(L) / sqrt(e(0..N-L) e(L..N)), the energies of the two
     * overlapping parts kept as running sums. */
    double head = e, tail = e;
    for (int i = 0; i < LAG_MIN; i++) {
        head -= (double)y[WIN - 1 - i] * y[WIN - 1 - i];
        tail -= (double)y[i] * y[i];
    }
    double best = 0;
    for (int L = LAG_MIN; L <= LAG_MAX; L++) {
        double r = 0;
        for (int i = 0; i + L < WIN; i++)
            r += (double)y[i] * y[i + L];
        double d = head * tail;
        if (d > 1e-20 && r > 0) {
            double v = r / sqrt(d);
            if (v > best)
                best = v;
        }
        head -= (double)y[WIN - 1 - L] * y[WIN - 1 - L];
        tail -= (double)y[L] * y[L];
    }
    c.periodicity = (float)fmin(best, 1.0);
    return c;
}

static int queue(dnn_sil_t *s, cue_t c)
{
    if (s->q_len == s->q_cap) {
        size_t cap = s->q_cap ? 2 * s->q_cap : 64;
        cue_t *q = malloc(cap * sizeof *q);
        if (!q)
            return AVF_ENOMEM;
        for (size_t i = 0; i < s->q_len; i++)
            q[i] = s->q[(s->q_head + i) % s->q_cap];
        free(s->q);
        s->q = q;
        s->q_cap = cap;
        s->q_head = 0;
    }
    s->q[(s->q_head + s->q_len) % s->q_cap] = c;
    s->q_len++;
    return 0;
}

int dnn_sil_push_audio(dnn_sil_t *s, const float *x, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        s->ring[s->pos] = s->ring[s->pos + WIN] = x[i];
        s->pos = (s->pos + 1) % WIN;
        if (s->n_win < WIN)
            s->n_win++;
        s->since_hop++;
        /* Window k ends at sample 160 k + 400: the first after WIN samples, then every HOP. */
        if (s->n_win == WIN && (s->completed == 0 ? s->since_hop >= WIN : s->since_hop >= HOP)) {
            s->since_hop = 0;
            s->completed++;
            int rc = queue(s, window_cues(s->ring + s->pos));
            if (rc)
                return rc;
        }
    }
    return 0;
}

int dnn_sil_next(dnn_sil_t *s, double post, double *score, dnn_sil_cues_t *cues, char *err,
                 size_t errsz)
{
    if (!s->q_len)
        return err_fail(err, errsz, AVF_EORDER,
                        "no audio for PLP window %ld (%ld windows of AUDIO so far)", s->scored,
                        s->completed);
    cue_t c = s->q[s->q_head];
    s->q_head = (s->q_head + 1) % s->q_cap;
    s->q_len--;
    s->scored++;
    double e = c.energy_db;
    if (isnan(s->floor_db) || e < s->floor_db)
        s->floor_db = e;
    else
        s->floor_db += s->cfg.rise_db;
    double snr = fmin(e - s->floor_db, SNR_CAP);
    double p = fmin(fmax(post, 1e-4), 1 - 1e-4);
    double level = level_of(s, e);
    int gate = gate_of(s, e);
    double recent = recent_of(s, level);
    double z = s->cfg.bias + s->cfg.w_post * log(p / (1 - p)) + s->cfg.w_snr * snr / 10 +
               s->cfg.w_per * c.periodicity + s->cfg.w_level * level + s->cfg.w_gate * gate +
               s->cfg.w_recent * recent;
    if (!isnan(s->zs) && z > s->zs)
        z += s->cfg.hold * (s->zs - z);
    s->zs = z;
    *score = 1 / (1 + exp(-z));
    if (cues) {
        cues->post = post;
        cues->snr_db = snr;
        cues->periodicity = c.periodicity;
        cues->energy_db = e;
        cues->floor_db = s->floor_db;
        cues->score = *score;
        cues->level = level;
        cues->recent = recent;
        cues->pre_onset = gate;
    }
    return 0;
}
