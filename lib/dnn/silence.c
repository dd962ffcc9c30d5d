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
#define HIST 64          /* windows of history kept for the head's features (>= 50) */
#define CONF_LP -3.0     /* logit p below this: a confident speech window (f21, f22) */
#define SPEECH_MEAN 20   /* windows: the speech level's running mean (f22) */
#define MINSTAT_SPAN 150 /* windows: minimum statistics' search span (f25..f30), 1.5 s */
#define MINSTAT_ALPHA 0.7 /* the smoothing of the power whose minimum is the floor */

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
    int use_head;               /* dnn_sil_set_head: score with the head */
    int head_hidden;
    double head_w[DNN_SIL_HEAD_WEIGHTS(DNN_SIL_HEAD_MAX_HIDDEN)];
    /* The head's history, [(scored - 1) % HIST] the newest: logit p, level, periodicity,
     * energy (dB). */
    double h_lp[HIST], h_lv[HIST], h_per[HIST], h_e[HIST];
    /* Session 10's features: the posterior's statistics for the next window (set_post_stats;
     * have_stats 0: none given), their history (top), the windows since the last confident
     * speech window and the speech level's running mean (NAN before the first). */
    double next_top, next_ent;
    int have_stats;
    double h_top[HIST];
    long since_conf, n_conf;
    double speech_db;
    /* Session 11's features: the smoothed power (linear; NAN before the first window), its
     * last MINSTAT_SPAN values in dB ([(scored - 1) % MINSTAT_SPAN] the newest) and the
     * history of f25. */
    double ps;
    double h_ps[MINSTAT_SPAN], h_af[HIST];
};

/* scripts/acoustic-silence-head (--hidden 16 --word-weight 1 --clear-weight 3, seed 1; its
 * --c-table output): 16 tanh units on cathy's training split (104
 * utterances a0001, a0011, ..., b0431; the dev set a0005, a0015, ... excluded) through the
 * training noises (babble of other voices at 5/10/20 dB, fan, street, hum, white at 10 dB,
 * reverb 0.5 s) and lead-ins (room, silent, 10 dB babble and fan) with the shipped
 * data/acoustic.model; its bias then moved on the dev set until clear speech called silence is
 * <= 1 % in every condition of scripts/acoustic-silence-fit (clean; babble, fan, street, hum
 * at 10 dB; the room, babble and fan lead-ins). On the dev set: silences found clean 93.5 %,
 * 10 dB babble 86.9 % (the default --silence-score: 84.7, 78.2), clear speech called silence
 * 0.11 / 0.88 %, frames inside words called silence 7.2 / 17.2 % (4.5 / 17.2), 10 dB babble
 * lead-in 95.5 % (84.1). */
#define DEFAULT_HEAD_HIDDEN 16
#define DEFAULT_HEAD_FEATS DNN_SIL_HEAD_FEATS_V1 /* its layout: session 9's 18 features */
static const double default_head[DEFAULT_HEAD_HIDDEN * (DEFAULT_HEAD_FEATS + 2) + 1] = {
    1.47724, -0.0960574, -0.0355439, -0.00865857, 0.523184, -1.34264, 0.964511, -1.55759,
    -0.519161, -1.52437, 0.514729, 0.205002, -0.310898, 0.19528, -0.0215339, 0.0442599, 1.96781,
    -0.245419, -0.341165, 0.826061, 0.0992593, 0.0158567, 0.0681154, 0.774026, 0.462684,
    -0.0574519, 1.61715, -1.74599, 0.348587, -0.357816, -0.328762, -0.260457, -0.0390607,
    -0.0528365, -0.063874, -3.44285, 0.669074, 0.240418, 2.40087, -0.0486605, -0.0449934,
    0.0202505, 0.0191318, 0.0327502, -0.416081, -0.84139, -0.142284, -0.11251, -0.0933581,
    -0.234446, -0.341345, -0.0774237, 0.0287884, 0.265775, 0.449431, -0.267132, -0.12044,
    0.472986, 0.0568088, -0.0485216, -0.0677186, -0.571801, -0.476445, -1.12045, -0.864661,
    1.67025, 1.13603, 0.677851, -0.0624516, 0.289775, -0.109984, -0.0212331, 0.0300025,
    -1.85475, -0.451051, -0.105231, 4.81038, -0.151899, -0.0516125, 0.135044, 0.589614,
    -0.530293, 0.235766, -2.0269, -0.123941, -1.22093, -3.77332, -0.611739, 0.0881642,
    -0.377165, 0.0789446, 0.0774751, 1.24241, -0.518807, 0.00674755, -1.07159, 0.159295,
    0.063444, -0.0722742, -0.410937, 0.984193, 0.499177, 0.702916, 0.553032, -1.28158, -1.22238,
    0.263937, 0.122589, -0.0874279, -0.00356097, 0.0477286, -0.415896, 1.69921, -0.0454211,
    3.61061, 0.0175307, -0.035698, -0.11194, 0.125322, -0.049031, 0.981185, -2.10458, 0.938816,
    -1.93396, -1.51254, 0.148509, -0.507067, -0.142763, 0.0160526, -0.235568, 1.39564, 0.714234,
    -0.0635881, 2.83915, 0.0203982, -0.0590681, -0.0219693, -0.195869, -2.4201, -1.74675,
    -1.14189, 0.517575, 0.335254, 3.56805, -0.0974521, -0.986152, -0.287733, -0.112426,
    0.0224187, 0.832395, 0.213602, -0.0632479, -0.44581, -0.0170725, -0.0396764, -0.140675,
    -0.563512, 0.327442, -0.25982, 1.61658, 0.971544, 0.171485, 0.369785, 0.138255, -0.523998,
    0.0563667, 0.0140916, 0.0235635, -2.22551, 0.57357, 0.16468, 5.78775, -0.0126768, -0.025816,
    -0.0871918, -0.33034, -0.0112117, -0.689861, -1.52959, -1.02961, -1.77749, -3.63621,
    -0.143799, 0.18474, -0.171618, 0.163778, -0.209327, 0.101735, 0.00221495, -0.315484,
    1.43581, 0.0627706, 0.0224249, 0.0825854, -0.189722, -0.0486363, 0.43356, -0.565695,
    -1.91123, 0.176822, 0.0762299, 0.0735625, -0.0174382, -0.12598, 0.0522099, 0.341272,
    -2.01236, 0.911962, 0.0262292, 0.852432, -0.138326, -0.0239692, 0.0853199, -0.293786,
    1.36997, -0.835277, 0.734795, -0.277313, -0.416147, 0.486603, -0.198885, -0.454767,
    0.116951, 0.0271622, 0.699273, -0.370729, -0.442527, 0.136153, -2.21386, -0.0212154,
    -0.00402875, -0.13719, -0.411132, 2.38889, 0.234598, 2.00902, 1.10294, 0.398587, -1.54413,
    -0.31478, -0.179439, 0.0206502, 0.0337137, 0.216434, 0.57196, 0.265636, -0.0721156, 3.8957,
    -0.0846728, -0.024653, 0.0773221, 0.525279, -0.99091, 0.439604, -3.56757, -4.67595,
    -0.704598, -1.08884, -0.0220008, -0.223833, 0.368838, -0.0270665, -0.291201, 2.40567,
    0.113923, -0.0212158, -3.22663, -0.0886228, 0.00337795, 0.119318, -0.213991, 0.978407,
    -0.224568, 0.720325, -2.98613, 0.764541, 0.91797, 0.226575, -0.384037, -0.00672216,
    -0.0706697, -0.581234, 6.77426, 0.120857, -0.000253016, 3.80458, 0.0610761, -0.00845952,
    -0.0941762, -0.324495, -0.777939, -0.136632, -1.65849, 0.0951542, 0.264349, -1.54849,
    -0.0266842, 0.18168, 0.299887, -0.0471977, 0.0670178, -7.04687, -0.207884, -0.0704631,
    1.21981, -0.79618, 0.78554, -0.431416, 0.930853, 1.23709, 1.04279, -0.808234, 0.848687,
    -0.899289, 1.14517, 0.97226, -0.96566, -0.916774, -1.23214, -1.12807, -2.15667,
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
    /* The window counts and the gate level are range-checked only when their weight is on,
     * but never accepted non-finite (issue 12: no NaN passes a reader, used or not). */
    if (bad(cfg->w_recent, -100, 100) || !isfinite(cfg->recent_frames) ||
        (cfg->w_recent != 0 && (bad(cfg->recent_frames, 1, RECENT_MAX) ||
                            cfg->recent_frames != floor(cfg->recent_frames))))
        return fail(err, errsz,
                    "silence recent-level weight %g over %g windows is outside -100..100, "
                    "1..%d whole windows", cfg->w_recent, cfg->recent_frames, RECENT_MAX);
    if (!isfinite(cfg->gate_db) || !isfinite(cfg->gate_frames) ||
        (cfg->w_gate != 0 && (bad(cfg->gate_db, 0, 60) || bad(cfg->gate_frames, 1, 100) ||
                              cfg->gate_frames != floor(cfg->gate_frames))))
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
    s->have_stats = 0;
    s->since_conf = s->n_conf = 0;
    s->speech_db = NAN;
    s->ps = NAN;
}

void dnn_sil_set_post_stats(dnn_sil_t *s, double top, double entropy)
{
    s->next_top = isfinite(top) ? fmin(fmax(top, 0), 1) : 0;
    s->next_ent = isfinite(entropy) ? fmin(fmax(entropy, 0), 1) : 0;
    s->have_stats = 1;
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

/* Set the head from weights w laid out for nf features (nf <= DNN_SIL_HEAD_FEATS; the rest
 * weigh 0, so a session 9 head gives the same z). */
static int set_head(dnn_sil_t *s, const double *w, int hidden, int nf, char *err, size_t errsz)
{
    if (hidden < 0 || hidden > DNN_SIL_HEAD_MAX_HIDDEN)
        return err_fail(err, errsz, AVF_EARG, "silence head of %d hidden units: want 0..%d",
                        hidden, DNN_SIL_HEAD_MAX_HIDDEN);
    int n = hidden ? hidden * (nf + 2) + 1 : nf + 1;
    for (int i = 0; i < n; i++)
        if (bad(w[i], -1000, 1000))
            return err_fail(err, errsz, AVF_EARG,
                            "silence head weight %d (%g) must be finite, within +-1000", i, w[i]);
    const int F = DNN_SIL_HEAD_FEATS + 1;
    for (int i = 0; i < DNN_SIL_HEAD_WEIGHTS(hidden); i++)
        s->head_w[i] = 0;
    if (!hidden)
        for (int i = 0; i <= nf; i++)
            s->head_w[i] = w[i];
    for (int j = 0; j < hidden; j++)
        for (int i = 0; i <= nf; i++)
            s->head_w[F * j + i] = w[(nf + 1) * j + i];
    for (int j = 0; hidden && j <= hidden; j++)
        s->head_w[F * hidden + j] = w[(nf + 1) * hidden + j];
    s->head_hidden = hidden;
    s->use_head = 1;
    return 0;
}

const double *dnn_sil_default_head(int *hidden)
{
    /* The table in the current layout, padded as set_head pads it (built once). */
    static double full[DNN_SIL_HEAD_WEIGHTS(DEFAULT_HEAD_HIDDEN)];
    static int done;
    if (!done) {
        static dnn_sil_t tmp;
        char err[8];
        set_head(&tmp, default_head, DEFAULT_HEAD_HIDDEN, DEFAULT_HEAD_FEATS, err, sizeof err);
        for (int i = 0; i < DNN_SIL_HEAD_WEIGHTS(DEFAULT_HEAD_HIDDEN); i++)
            full[i] = tmp.head_w[i];
        done = 1;
    }
    *hidden = DEFAULT_HEAD_HIDDEN;
    return full;
}

int dnn_sil_set_head(dnn_sil_t *s, const double *w, int hidden, char *err, size_t errsz)
{
    if (!w)
        return set_head(s, default_head, DEFAULT_HEAD_HIDDEN, DEFAULT_HEAD_FEATS, err, errsz);
    return set_head(s, w, hidden, DNN_SIL_HEAD_FEATS, err, errsz);
}

int dnn_sil_set_head_v1(dnn_sil_t *s, const double *w, int hidden, char *err, size_t errsz)
{
    if (!w)
        return dnn_sil_set_head(s, NULL, 0, err, errsz);
    return set_head(s, w, hidden, DNN_SIL_HEAD_FEATS_V1, err, errsz);
}

int dnn_sil_set_head_v2(dnn_sil_t *s, const double *w, int hidden, char *err, size_t errsz)
{
    if (!w)
        return dnn_sil_set_head(s, NULL, 0, err, errsz);
    return set_head(s, w, hidden, DNN_SIL_HEAD_FEATS_V2, err, errsz);
}

/* The head's z of features f (f[0] = 1; see dnn_sil_set_head). */
static double head_z(const dnn_sil_t *s, const double *f)
{
    const int F = DNN_SIL_HEAD_FEATS + 1;
    const double *w = s->head_w;
    double z = 0;
    if (!s->head_hidden) {
        for (int i = 0; i < F; i++)
            z += w[i] * f[i];
        return z;
    }
    int H = s->head_hidden;
    z = w[F * H];
    for (int j = 0; j < H; j++) {
        double a = 0;
        for (int i = 0; i < F; i++)
            a += w[F * j + i] * f[i];
        z += w[F * H + 1 + j] * tanh(a);
    }
    return z;
}

/* Of the last min(n, scored) entries of ring h: max (op 1), mean (0) or min (-1). */
static double hist_stat(const dnn_sil_t *s, const double *h, long n, int op)
{
    if (n > s->scored)
        n = s->scored;
    double m = h[(s->scored - 1) % HIST], sum = 0;
    for (long i = 0; i < n; i++) {
        double v = h[(s->scored - 1 - i) % HIST];
        sum += v;
        m = op > 0 ? fmax(m, v) : fmin(m, v);
    }
    return op ? m : sum / (double)n;
}

/* The head's features f[1..] of the window just taken (see silence.h), f[0] = 1. */
static void head_features(dnn_sil_t *s, double lp, double level, int gate, double per,
                          double snr, double e, double top, double ent, double *f)
{
    long k = (s->scored - 1) % HIST;
    s->h_top[k] = top;
    s->h_lp[k] = lp;
    s->h_lv[k] = level;
    s->h_per[k] = per;
    s->h_e[k] = e;
    double range = fmin(fmax((s->hi_db - s->lo_db) / 10, 1), 6);
    double e5 = s->h_e[(s->scored - 1 - (s->scored > 5 ? 5 : s->scored - 1)) % HIST];
    f[0] = 1;
    f[1] = lp;
    f[2] = hist_stat(s, s->h_lp, 5, 1);
    f[3] = hist_stat(s, s->h_lp, 20, 0);
    f[4] = level;
    f[5] = hist_stat(s, s->h_lv, 20, 1);
    f[6] = hist_stat(s, s->h_lv, 5, 1);
    f[7] = hist_stat(s, s->h_lv, 50, 0);
    f[8] = gate;
    f[9] = per;
    f[10] = hist_stat(s, s->h_per, 10, 0);
    f[11] = snr / 10;
    f[12] = range;
    f[13] = level * range;
    f[14] = lp * level;
    f[15] = fmin(fmax((e - e5) / 10, -3), 3);
    f[16] = exp(-(double)(s->scored - 1) / 100);
    f[17] = hist_stat(s, s->h_lv, 10, -1);
    f[18] = gate * lp;
    /* Session 10 (silence.h): the posterior's shape, the time since confident speech and the
     * level against the speech's own. */
    f[19] = top;
    f[20] = ent;
    if (lp < CONF_LP) {
        s->since_conf = 0;
        s->n_conf++;
        if (isnan(s->speech_db))
            s->speech_db = e;
        else
            s->speech_db += (e - s->speech_db) /
                            (double)(s->n_conf < SPEECH_MEAN ? s->n_conf : SPEECH_MEAN);
    } else
        s->since_conf++;
    f[21] = (double)(s->since_conf < 200 ? s->since_conf : 200) / 100;
    double sp = isnan(s->speech_db) ? s->hi_db : s->speech_db;
    f[22] = fmin(fmax((e - sp) / 10, -5), 2);
    f[23] = hist_stat(s, s->h_per, 5, 1);
    f[24] = hist_stat(s, s->h_top, 20, 0);
    /* Session 11 (silence.h): the level in dB against a noise floor by minimum statistics
     * (Martin 2001, without its bias compensation: the head learns the offset) and the speech
     * level's distance from that floor, neither scaled by the stream's range. */
    double pw = pow(10, e / 10);
    s->ps = isnan(s->ps) ? pw : MINSTAT_ALPHA * s->ps + (1 - MINSTAT_ALPHA) * pw;
    double psdb = 10 * log10(s->ps);
    s->h_ps[(s->scored - 1) % MINSTAT_SPAN] = psdb;
    long nm = s->scored < MINSTAT_SPAN ? s->scored : MINSTAT_SPAN;
    double floor_ms = psdb;
    for (long i = 1; i < nm; i++)
        floor_ms = fmin(floor_ms, s->h_ps[(s->scored - 1 - i) % MINSTAT_SPAN]);
    f[25] = fmin(fmax((e - floor_ms) / 10, -1), 6);
    s->h_af[k] = f[25];
    f[26] = fmin(fmax((sp - floor_ms) / 10, 0), 8);
    f[27] = hist_stat(s, s->h_af, 20, 1);
    f[28] = hist_stat(s, s->h_af, 5, 0);
    f[29] = fmin(fmax((psdb - floor_ms) / 10, -1), 6);
    f[30] = hist_stat(s, s->h_af, 5, 1);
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
    double lp = log(p / (1 - p)), z;
    double f[DNN_SIL_HEAD_FEATS + 1];
    double top = s->have_stats ? s->next_top : 1 - p, ent = s->have_stats ? s->next_ent : 0;
    s->have_stats = 0;
    if (s->use_head) {
        head_features(s, lp, level, gate, c.periodicity, snr, e, top, ent, f);
        z = head_z(s, f);
    } else {
        z = s->cfg.bias + s->cfg.w_post * lp + s->cfg.w_snr * snr / 10 +
            s->cfg.w_per * c.periodicity + s->cfg.w_level * level + s->cfg.w_gate * gate +
            s->cfg.w_recent * recent;
        if (!isnan(s->zs) && z > s->zs)
            z += s->cfg.hold * (s->zs - z);
    }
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
        for (int i = 0; i <= DNN_SIL_HEAD_FEATS; i++)
            cues->head[i] = s->use_head ? f[i] : 0;
    }
    return 0;
}
