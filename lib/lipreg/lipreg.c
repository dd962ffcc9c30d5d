/* Lip motion regression, paper Sec. 5.3 (contract and equations in lipreg.h). */
#include "lipreg/lipreg.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "phone/phone.h"
#include "util/err.h"

/* A candidate sequence: centre frame k of the database, the range [first, end) of its sentence
 * that the subsequence k-f..k+f is clamped into, and its Eq. 1 distance to the input frame. */
typedef struct {
    uint64_t k, first, end;
    float d;
} cand_t;

/* One frame kept for dynamic programming. */
typedef struct {
    float c_audio, c_visual, beta;
    int delta;
    int n;      /* candidates */
    int choice; /* after solve */
    cand_t *cand;
    double *C;  /* Viterbi cost of the best path ending in each candidate (edges so far) */
    int *back;  /* its predecessor in the previous frame */
} dp_frame_t;

/* What one input frame resolves to before the search. */
typedef struct {
    const float *a[LIPREG_MAX_F + 1]; /* a_{t-j}, every entry set when audio is used */
    const float *v;                   /* NULL when the visual term and v-tree are dropped */
    float c_audio, c_visual, beta;
    int neutral;
    int delta;
} frame_info_t;

struct lipreg {
    const avdb_t *db;
    lipreg_opts_t o;
    uint32_t da, dv, ne;
    uint64_t N;
    double n_lip; /* vertices in a v row (dim_v / 3) */
    float *v0, *w0;
    float *wavg;  /* the averaged output (o.average > 1) */
    float *wsm;   /* the smoothed output (o.smooth_ms > 0) */
    int have_sm;  /* wsm holds the segment's previous output */
    float *wrl;   /* the previous output before smoothing (o.silence_relax_ms > 0) */
    int have_rl;
    float *wsp;   /* silence_relax_damped: the last speech output and the time since it */
    double rl_frames;
    float *pm;    /* pause_mean: the database's pause curve m(L), pm_len rows of ne floats */
    int pm_len;
    int in_sil;   /* c^a = 0 since sil_frames database frames (pause_mean's L) */
    double sil_frames;
    double sp_sil; /* sil_frames at the last non-neutral output (its offset is from m there) */
    avdb_vindex_t *vz; /* v_z_weight != 1: the v-tree under the weighted distance */
    float *va;    /* v_trust_ms: v^a_t, the running means S, O and the frames in them */
    double vt_S, vt_O;
    uint64_t vt_n;
    double *Dbuf; /* Eq. 3 per candidate of the current frame */
    uint64_t *idx;
    float *dist2;
    cand_t *cand; /* the current frame's candidates (up to 2K) */
    int n_cand;
    /* greedy state */
    int have_prev;
    cand_t prev;
    /* energy: closed segments, and the open one (its first d, its edges, its frames) */
    double energy_closed, seg_first_d, seg_edges;
    uint64_t frames_closed, seg_frames;
    /* dynamic programming */
    dp_frame_t *dp;
    size_t dp_n, dp_cap;
    int dp_solved;
};

void lipreg_opts_default(lipreg_opts_t *o)
{
    *o = (lipreg_opts_t){
        .K = 20,
        .f = 2,
        .alpha = 5.0f,
        .beta_scale = 2.7f,
        .silence_threshold = PHONE_SILENCE_THRESHOLD,
        .cv_threshold = 0.5f,
        .checks = 128,
        .full_search = 0,
        .mode = LIPREG_FUSED,
        .average = 1,
        .smooth_ms = 0.0f,
        .silence_relax_ms = 0.0f,
        .silence_relax_damped = 0,
        .pause_mean = 0,
        .v_trust_ms = 0.0f,
        .v_trust_cv = 0.3f,
        .v_trust_scale = 1.0f,
        .beta_power = 1.0f,
        .v_z_weight = 1.0f,
    };
}

float lipreg_beta(float scale, float c_audio, float c_visual)
{
    if (!(c_visual > 0))
        return 0.0f;
    return scale * expf(-c_audio / c_visual);
}

/* pause_mean's m(L): the mean w of the database's pause frames by their age L (10 ms frames
 * since the pause began: after a speech frame, or at a break of the 10 ms clock such as a
 * session's start), L < PAUSE_MAX; the curve stops at the first age fewer than
 * PAUSE_MIN_RUNS pauses reach (fewer than that in the whole database: where fewer than the
 * youngest age's count do), older pauses holding its last row. Sec. 5.3 has no such term: the
 * paper's neutral sequence is w = 0; this is the expected mouth of what a pause holds
 * (avsynth's pause gestures, a real speaker's rest), which audio cannot see. */
#define PAUSE_MAX 400
#define PAUSE_MIN_RUNS 20
static int pause_curve(lipreg_t *r, char *err, size_t errsz)
{
    uint32_t ne = r->ne;
    double *sum = calloc((size_t)PAUSE_MAX * (ne ? ne : 1), sizeof(double));
    uint64_t *cnt = calloc(PAUSE_MAX, sizeof(uint64_t));
    if (!sum || !cnt) {
        free(sum), free(cnt);
        return err_fail(err, errsz, LIPREG_ENOMEM, "out of memory (pause curve)");
    }
    int64_t L = -1; /* age of the current pause, -1 outside one */
    for (uint64_t i = 0; i < r->N; i++) {
        if (!(avdb_silence(r->db, i) > r->o.silence_threshold)) {
            L = -1;
            continue;
        }
        int cont = i > 0 && avdb_t_us(r->db, i) - avdb_t_us(r->db, i - 1) == 10000;
        L = (!cont || L < 0) ? 0 : L + 1;
        if (L >= PAUSE_MAX)
            continue;
        const float *w = avdb_w(r->db, i);
        for (uint32_t j = 0; j < ne; j++)
            sum[(size_t)L * ne + j] += w[j];
        cnt[L]++;
    }
    uint64_t need = cnt[0] < PAUSE_MIN_RUNS ? 1 : PAUSE_MIN_RUNS;
    int len = 0;
    while (len < PAUSE_MAX && cnt[len] >= need)
        len++;
    if (len == 0) {
        free(sum), free(cnt);
        return err_fail(err, errsz, LIPREG_EARG,
                        "the database has no silent frame (silence element > %g): the pause "
                        "mean needs its pauses", (double)r->o.silence_threshold);
    }
    r->pm = malloc(sizeof(float) * (size_t)len * (ne ? ne : 1));
    if (!r->pm) {
        free(sum), free(cnt);
        return err_fail(err, errsz, LIPREG_ENOMEM, "out of memory (pause curve)");
    }
    for (int l = 0; l < len; l++)
        for (uint32_t j = 0; j < ne; j++)
            r->pm[(size_t)l * ne + j] = (float)(sum[(size_t)l * ne + j] / (double)cnt[l]);
    r->pm_len = len;
    free(sum), free(cnt);
    return LIPREG_OK;
}

static const float *pause_row(const lipreg_t *r, double L)
{
    int l = L < 0 ? 0 : L >= r->pm_len - 1 ? r->pm_len - 1 : (int)L;
    return r->pm + (size_t)l * r->ne;
}

int lipreg_pause_curve(const lipreg_t *r, const float **m, int *len)
{
    if (!r->pm)
        return LIPREG_EARG;
    *m = r->pm;
    *len = r->pm_len;
    return LIPREG_OK;
}

lipreg_t *lipreg_new(const avdb_t *db, const float *v_neutral, const lipreg_opts_t *o,
                     char *err, size_t errsz)
{
    if (!db || !v_neutral || !o) {
        err_set(err, errsz, "lipreg_new: NULL database, neutral lip vector or options");
        return NULL;
    }
    if (o->K < 1 || o->K > LIPREG_MAX_K) {
        err_set(err, errsz, "K = %d out of range 1..%d", o->K, LIPREG_MAX_K);
        return NULL;
    }
    if (o->f < 0 || o->f > LIPREG_MAX_F) {
        err_set(err, errsz, "f = %d out of range 0..%d", o->f, LIPREG_MAX_F);
        return NULL;
    }
    if (!(o->alpha >= 0) || !isfinite(o->alpha) || !(o->beta_scale >= 0) ||
        !isfinite(o->beta_scale) || !isfinite(o->silence_threshold) ||
        !isfinite(o->cv_threshold)) {
        err_set(err, errsz, "alpha and beta scale must be finite and >= 0, thresholds finite");
        return NULL;
    }
    if (o->mode != LIPREG_FUSED && o->mode != LIPREG_AUDIO_ONLY &&
        o->mode != LIPREG_VISUAL_KNN) {
        err_set(err, errsz, "unknown regression mode %d", (int)o->mode);
        return NULL;
    }
    if (avdb_n_frames(db) < 1) {
        err_set(err, errsz, "the database has no frames");
        return NULL;
    }
    if (!o->full_search && o->checks > 0 && !avdb_has_index(db)) {
        err_set(err, errsz,
                "the database has no KD-tree indices (rebuild it with them, or search "
                "exactly with --checks 0 or --full-search)");
        return NULL;
    }
    if (!(o->beta_power > 0) || !(o->beta_power <= 16)) {
        err_set(err, errsz, "beta power = %g out of range (0, 16]", (double)o->beta_power);
        return NULL;
    }
    if (!(o->smooth_ms >= 0) || !isfinite(o->smooth_ms) || !(o->silence_relax_ms >= 0) ||
        !isfinite(o->silence_relax_ms)) {
        err_set(err, errsz, "smoothing and relaxation time constants must be finite and >= 0");
        return NULL;
    }
    if (!(o->v_trust_ms >= 0) || !isfinite(o->v_trust_ms) || !(o->v_trust_cv >= 0) ||
        !(o->v_trust_cv <= 1) || !(o->v_trust_scale > 0) || !isfinite(o->v_trust_scale)) {
        err_set(err, errsz, "v trust time constant must be finite and >= 0, its c^v in [0, 1], "
                "its scale finite and > 0");
        return NULL;
    }
    if (!(o->v_z_weight >= 0) || !(o->v_z_weight <= 1e6)) {
        err_set(err, errsz, "v z weight = %g out of range [0, 1e6]", (double)o->v_z_weight);
        return NULL;
    }
    if (o->average < 1 || o->average > 2 * LIPREG_MAX_K) {
        err_set(err, errsz, "average = %d out of range 1..%d", o->average, 2 * LIPREG_MAX_K);
        return NULL;
    }
    lipreg_t *r = calloc(1, sizeof *r);
    if (!r) {
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    r->db = db;
    r->o = *o;
    r->da = avdb_dim_a(db);
    r->dv = avdb_dim_v(db);
    r->ne = avdb_n_exp(db);
    r->N = avdb_n_frames(db);
    r->n_lip = r->dv >= 3 ? r->dv / 3.0 : 1.0;
    r->v0 = malloc(sizeof(float) * (r->dv ? r->dv : 1));
    r->w0 = calloc(r->ne ? r->ne : 1, sizeof(float));
    r->idx = malloc(sizeof(uint64_t) * (size_t)o->K);
    r->dist2 = malloc(sizeof(float) * (size_t)o->K);
    r->cand = malloc(sizeof(cand_t) * (size_t)(2 * o->K + 1));
    r->wavg = calloc(r->ne ? r->ne : 1, sizeof(float));
    r->Dbuf = malloc(sizeof(double) * (size_t)(2 * o->K + 1));
    r->wsm = calloc(r->ne ? r->ne : 1, sizeof(float));
    r->wrl = calloc(r->ne ? r->ne : 1, sizeof(float));
    r->wsp = calloc(r->ne ? r->ne : 1, sizeof(float));
    r->va = calloc(r->dv ? r->dv : 1, sizeof(float));
    if (!r->v0 || !r->w0 || !r->idx || !r->dist2 || !r->cand || !r->wavg || !r->Dbuf ||
        !r->wsm || !r->wrl || !r->wsp || !r->va) {
        lipreg_free(r);
        err_set(err, errsz, "out of memory");
        return NULL;
    }
    memcpy(r->v0, v_neutral, sizeof(float) * r->dv);
    if (o->v_z_weight != 1.0f && o->mode != LIPREG_AUDIO_ONLY && !o->full_search) {
        /* the v-tree under the weighted distance (components x, y, z per lip vertex) */
        float *wt = malloc(sizeof(float) * (r->dv ? r->dv : 1));
        if (!wt) {
            lipreg_free(r);
            err_set(err, errsz, "out of memory");
            return NULL;
        }
        for (uint32_t c = 0; c < r->dv; c++)
            wt[c] = c % 3 == 2 ? o->v_z_weight : 1.0f;
        r->vz = avdb_vindex_new(db, wt, o->checks > 0, err, errsz);
        free(wt);
        if (!r->vz) {
            lipreg_free(r);
            return NULL;
        }
    }
    if (o->pause_mean && pause_curve(r, err, errsz)) {
        lipreg_free(r);
        return NULL;
    }
    return r;
}

#define V_TRUST_MIN_FRAMES 10
/* v_trust_ms's factor on beta: min(1, scale S / O) once V_TRUST_MIN_FRAMES are in, else 1. */
static float v_trust_factor(const lipreg_t *r)
{
    if (!(r->o.v_trust_ms > 0) || r->vt_n < V_TRUST_MIN_FRAMES || !(r->vt_O > 0))
        return 1.0f;
    double f = r->o.v_trust_scale * r->vt_S / r->vt_O;
    return f < 1.0 ? (float)f : 1.0f;
}

const avdb_vindex_t *lipreg_vindex(const lipreg_t *r) { return r->vz; }

int lipreg_v_trust(const lipreg_t *r, double *S, double *O, uint64_t *frames, float *factor)
{
    if (!(r->o.v_trust_ms > 0))
        return LIPREG_EARG;
    *S = r->vt_S, *O = r->vt_O, *frames = r->vt_n, *factor = v_trust_factor(r);
    return LIPREG_OK;
}

static void dp_clear(lipreg_t *r)
{
    for (size_t t = 0; t < r->dp_n; t++)
        free(r->dp[t].cand); /* one block holds cand, C and back */
    r->dp_n = 0;
    r->dp_solved = 0;
}

void lipreg_free(lipreg_t *r)
{
    if (!r)
        return;
    dp_clear(r);
    free(r->dp);
    free(r->v0);
    free(r->w0);
    free(r->idx);
    free(r->dist2);
    free(r->cand);
    free(r->wavg);
    free(r->wsm);
    free(r->wrl);
    free(r->wsp);
    free(r->va);
    avdb_vindex_free(r->vz);
    free(r->pm);
    free(r->Dbuf);
    free(r);
}

static void close_segment(lipreg_t *r)
{
    if (r->seg_frames)
        r->energy_closed += r->seg_frames == 1 ? r->seg_first_d : r->seg_edges;
    r->frames_closed += r->seg_frames;
    r->seg_frames = 0;
    r->seg_first_d = r->seg_edges = 0;
}

void lipreg_reset(lipreg_t *r)
{
    close_segment(r);
    r->have_prev = 0;
    r->have_sm = 0;
    r->have_rl = 0;
    r->in_sil = 0;
    dp_clear(r);
}

double lipreg_energy(const lipreg_t *r)
{
    double e = r->energy_closed;
    if (r->seg_frames)
        e += r->seg_frames == 1 ? r->seg_first_d : r->seg_edges;
    return e;
}

uint64_t lipreg_energy_frames(const lipreg_t *r)
{
    return r->frames_closed + r->seg_frames;
}

int lipreg_blend(float c_audio, const float *w_audio, float c_visual, const float *w_visual,
                 uint32_t n, float *out)
{
    float s = c_audio + c_visual;
    if (!(s > 0)) {
        memset(out, 0, sizeof(float) * n);
        return 1;
    }
    for (uint32_t i = 0; i < n; i++)
        out[i] = (c_audio * w_audio[i] + c_visual * w_visual[i]) / s;
    return 0;
}

/* ---- Eq. 1 ------------------------------------------------------------------------------ */

static inline float sqdist(const float *x, const float *y, uint32_t n)
{
    float s = 0;
    for (uint32_t i = 0; i < n; i++) {
        float e = x[i] - y[i];
        s += e * e;
    }
    return s;
}

/* The squared lip-vector distance where tracked lips meet database lips: the z (depth)
 * component of each vertex (x, y, z in turn) weighted by v_z_weight (1 = the paper's). */
static inline float vdist(const lipreg_t *r, const float *x, const float *y)
{
    if (r->o.v_z_weight == 1.0f)
        return sqdist(x, y, r->dv);
    float sxy = 0, sz = 0;
    for (uint32_t i = 0; i + 2 < r->dv; i += 3) {
        float ex = x[i] - y[i], ey = x[i + 1] - y[i + 1], ez = x[i + 2] - y[i + 2];
        sxy += ex * ex + ey * ey;
        sz += ez * ez;
    }
    return sxy + r->o.v_z_weight * sz;
}

/* Row j (j in -f..f, or a continuation beyond) of candidate c's subsequence: frame k + j
 * clamped into its sentence. */
static inline uint64_t seq_frame(const cand_t *c, int64_t j)
{
    int64_t i = (int64_t)c->k + j;
    if (i < (int64_t)c->first)
        i = (int64_t)c->first;
    if (i >= (int64_t)c->end)
        i = (int64_t)c->end - 1;
    return (uint64_t)i;
}

static inline const float *seq_v(const lipreg_t *r, const cand_t *c, int64_t j)
{
    return c->k == LIPREG_NEUTRAL ? r->v0 : avdb_v(r->db, seq_frame(c, j));
}

/* Eq. 1: d(t,k) = sum_{j=-f..0} ||a_{t+j} - a_{k+j}||^2 + beta ||v_t - v_k||^2, the database's
 * a_{k+j} clamped into k's sentence; ||.||^2 with z weighted by v_z_weight (vdist). */
static float eq1(const lipreg_t *r, const frame_info_t *in, const cand_t *c)
{
    float d = 0;
    if (in->a[0])
        for (int j = 0; j <= r->o.f; j++)
            d += sqdist(in->a[j], avdb_a(r->db, seq_frame(c, -j)), r->da);
    if (in->v && in->beta > 0)
        d += in->beta * vdist(r, in->v, avdb_v(r->db, c->k));
    return d;
}

/* dis of Eq. 3, generalised to consecutive outputs delta database frames apart. The previous
 * choice's sequence p, shifted by delta, is compared with the new one q on the frames they
 * share, as the mean squared vertex distance:
 *
 *   delta <= 2f:  dis = 1 / ((2f+1-delta) n) sum_{j=-f}^{f-delta} sum_{i=1}^{n}
 *                       ||v_i(w^{p+j+delta}) - v_i(w^{q+j})||^2
 *   delta >  2f:  dis = 1 / n sum_i ||v_i(w^{p+delta}) - v_i(w^q)||^2   (no overlap: the
 *                       previous sequence's continuation frame p+delta, within its sentence,
 *                       against the new centre)
 *
 * With delta = 1 this is the paper's dis exactly: j = -f..f-1, 1/(2fn), p+j+1 against q+j.
 * v_i(w^m) is row m of the database's v (the lip vector of w_m on the neutral identity);
 * indices are clamped into each candidate's sentence; the neutral sequence is v(0) throughout. */
static double dis(const lipreg_t *r, const cand_t *p, const cand_t *q, int delta)
{
    int f = r->o.f;
    if (delta < 0)
        delta = 0;
    if (delta <= 2 * f) {
        double s = 0;
        for (int j = -f; j <= f - delta; j++)
            s += sqdist(seq_v(r, p, j + delta), seq_v(r, q, j), r->dv);
        return s / ((double)(2 * f + 1 - delta) * r->n_lip);
    }
    return sqdist(seq_v(r, p, delta), seq_v(r, q, 0), r->dv) / r->n_lip;
}

/* ---- candidates ------------------------------------------------------------------------- */

static int resolve(const lipreg_t *r, const lipreg_frame_t *in, frame_info_t *fi, char *err,
                   size_t errsz)
{
    memset(fi, 0, sizeof *fi);
    int use_a = in->a[0] != NULL && r->o.mode != LIPREG_VISUAL_KNN;
    int use_v = in->v != NULL && r->o.mode != LIPREG_AUDIO_ONLY;
    if (use_a) {
        fi->a[0] = in->a[0];
        for (int j = 1; j <= r->o.f; j++)
            fi->a[j] = in->a[j] ? in->a[j] : fi->a[j - 1];
        if (!isfinite(in->silence))
            return err_fail(err, errsz, LIPREG_EARG, "silence element is not finite");
    }
    fi->v = use_v ? in->v : NULL;
    /* c^a: the silence detector on the PSPP frame (Sec. 5.3); no audio counts as silence. */
    fi->c_audio = use_a && !(in->silence > r->o.silence_threshold) ? 1.0f : 0.0f;
    fi->c_visual = use_v && in->c_visual > 0 ? in->c_visual : 0.0f;
    fi->beta = lipreg_beta(r->o.beta_scale, fi->c_audio,
                           r->o.beta_power == 1.0f ? fi->c_visual
                                                   : powf(fi->c_visual, r->o.beta_power));
    /* 1 unless v_trust_ms (earlier frames only: causal); v_trust_mix: c^v + (1 - c^v) f */
    float vf = v_trust_factor(r);
    fi->beta *= r->o.v_trust_mix ? fi->c_visual + (1.0f - fi->c_visual) * vf : vf;
    /* no audio and no lips to search with (e.g. a FIT before the first PSPP, audio-only):
     * the neutral sequence whatever the threshold */
    fi->neutral = (fi->c_audio == 0 && fi->c_visual < r->o.cv_threshold) ||
                  (!fi->a[0] && !fi->v);
    fi->delta = in->delta < 0 ? 0 : in->delta;
    return LIPREG_OK;
}

static void add_cand(lipreg_t *r, uint64_t k)
{
    for (int i = 0; i < r->n_cand; i++)
        if (r->cand[i].k == k)
            return;
    cand_t *c = &r->cand[r->n_cand++];
    c->k = k;
    avdb_sentence_of(r->db, k, &c->first, &c->end);
}

static int knn(lipreg_t *r, int key, const float *q, char *err, size_t errsz)
{
    int n = key == AVDB_KEY_V && r->vz
                ? avdb_vindex_knn(r->vz, q, r->o.K, r->o.checks <= 0, r->idx, r->dist2, err,
                                  errsz)
                : avdb_knn(r->db, key, q, r->o.K, r->o.checks, r->idx, r->dist2, err, errsz);
    if (n < 0)
        return LIPREG_EDB;
    for (int i = 0; i < n; i++)
        if (r->idx[i] < r->N)
            add_cand(r, r->idx[i]);
    return LIPREG_OK;
}

/* Fig. 4's reference: exact Eq. 1 over every database frame, keeping the 2K smallest. */
static void full_search(lipreg_t *r, const frame_info_t *fi)
{
    int cap = 2 * r->o.K;
    int worst = 0;
    r->n_cand = 0;
    uint32_t ns = avdb_n_sentences(r->db);
    for (uint32_t s = 0; s < ns; s++) {
        uint64_t first, count;
        avdb_sentence(r->db, s, &first, &count);
        for (uint64_t k = first; k < first + count; k++) {
            cand_t c = {k, first, first + count, 0};
            c.d = eq1(r, fi, &c);
            if (r->n_cand < cap) {
                r->cand[r->n_cand++] = c;
                if (r->n_cand == cap)
                    for (int i = 0; i < cap; i++)
                        if (r->cand[i].d > r->cand[worst].d)
                            worst = i;
            } else if (c.d < r->cand[worst].d) {
                r->cand[worst] = c;
                for (int i = 0; i < cap; i++)
                    if (r->cand[i].d > r->cand[worst].d)
                        worst = i;
            }
        }
    }
}

/* v_trust_ms (not in Sec. 5.3, whose beta depends on c^v alone): after the a-tree search,
 * r->cand holds the K nearest database frames of a_t. On a speech frame with lips
 * (c^v >= v_trust_cv) their mean v^a, their spread S_t = mean ||v_k - v^a||^2 and the tracked
 * lips' distance O_t = ||v_t - v^a||^2 enter running means S and O: the plain mean of the n
 * frames in while its weight 1/n is above an exponential mean's 1 - exp(-delta / tau) (tau =
 * v_trust_ms in 10 ms database frames), then that exponential mean. Were the lips a draw from
 * the database frames of the same sound, O would be about S (+ the spread of v^a's own
 * estimate); lips that stray further say the fit (or the speaker's style) is far from what
 * the database can match, and later frames' beta falls by scale S / O. KD-tree search only. */
static void v_trust_learn(lipreg_t *r, const frame_info_t *fi)
{
    if (!(fi->c_audio > 0) || !(fi->c_visual >= r->o.v_trust_cv) || r->n_cand < 1)
        return;
    memset(r->va, 0, sizeof(float) * r->dv);
    for (int i = 0; i < r->n_cand; i++) {
        const float *v = avdb_v(r->db, r->cand[i].k);
        for (uint32_t j = 0; j < r->dv; j++)
            r->va[j] += v[j] / (float)r->n_cand;
    }
    double S = 0; /* both with v_z_weight's distance: O is the tracked lips' */
    for (int i = 0; i < r->n_cand; i++)
        S += vdist(r, avdb_v(r->db, r->cand[i].k), r->va);
    S /= r->n_cand;
    double O = vdist(r, fi->v, r->va);
    double tau = r->o.v_trust_ms / 10.0;
    int d = fi->delta > 0 ? fi->delta : 1;
    r->vt_n++;
    double g = fmax(1.0 / (double)r->vt_n, 1.0 - exp(-(double)d / tau));
    r->vt_S += g * (S - r->vt_S);
    r->vt_O += g * (O - r->vt_O);
}

/* Resolve frame in into *fi (resolve) and fill r->cand for it: the neutral sequence alone, the
 * full search, or the two trees. The first step of both searches, greedy and DP. */
static int candidates(lipreg_t *r, const lipreg_frame_t *in, frame_info_t *fi, char *err,
                      size_t errsz)
{
    int rc = resolve(r, in, fi, err, errsz);
    if (rc)
        return rc;
    r->n_cand = 0;
    if (fi->neutral) {
        r->cand[0] = (cand_t){LIPREG_NEUTRAL, 0, 0, 0.0f};
        r->n_cand = 1;
        return LIPREG_OK;
    }
    if (r->o.full_search) {
        full_search(r, fi);
        return LIPREG_OK;
    }
    if (fi->a[0] && (rc = knn(r, AVDB_KEY_A, fi->a[0], err, errsz)))
        return rc;
    if (fi->a[0] && fi->v && r->o.v_trust_ms > 0)
        v_trust_learn(r, fi);
    if (fi->v && (rc = knn(r, AVDB_KEY_V, fi->v, err, errsz)))
        return rc;
    for (int i = 0; i < r->n_cand; i++)
        r->cand[i].d = eq1(r, fi, &r->cand[i]);
    if (!r->n_cand)
        return err_fail(err, errsz, LIPREG_EDB, "the KD-tree search found no candidate");
    return LIPREG_OK;
}

static void fill_out(const lipreg_t *r, const frame_info_t *fi, const cand_t *c, double D,
                     int n_cand, lipreg_out_t *out)
{
    out->c_audio = fi->c_audio;
    out->c_visual = fi->c_visual;
    out->beta = fi->beta;
    out->source = c->k == LIPREG_NEUTRAL ? 1 : 0;
    out->k = c->k;
    out->d = c->d;
    out->D = D;
    out->n_cand = n_cand;
    out->w = c->k == LIPREG_NEUTRAL ? r->w0 : avdb_w(r->db, c->k);
}

/* The mean w of the centre frames of the o.average candidates of smallest Dbuf (a KNN mean
 * on top of the greedy choice: less jitter between near-equal candidates). */
static const float *average_best(lipreg_t *r)
{
    int m = r->o.average < r->n_cand ? r->o.average : r->n_cand;
    memset(r->wavg, 0, sizeof(float) * r->ne);
    uint8_t used[2 * LIPREG_MAX_K + 1] = {0};
    for (int n = 0; n < m; n++) {
        int b = -1;
        for (int i = 0; i < r->n_cand; i++)
            if (!used[i] && (b < 0 || r->Dbuf[i] < r->Dbuf[b]))
                b = i;
        used[b] = 1;
        const float *w = r->cand[b].k == LIPREG_NEUTRAL ? r->w0 : avdb_w(r->db, r->cand[b].k);
        for (uint32_t j = 0; j < r->ne; j++)
            r->wavg[j] += w[j] / (float)m;
    }
    return r->wavg;
}

/* ---- greedy search ---------------------------------------------------------------------- */

int lipreg_push(lipreg_t *r, const lipreg_frame_t *in, lipreg_out_t *out, char *err,
                size_t errsz)
{
    frame_info_t fi;
    int rc = candidates(r, in, &fi, err, errsz);
    if (rc)
        return rc;
    int best = 0;
    double bestD;
    if (!r->have_prev) {
        /* First frame: the candidate of minimum Eq. 1. */
        for (int i = 1; i < r->n_cand; i++)
            if (r->cand[i].d < r->cand[best].d)
                best = i;
        bestD = r->cand[best].d;
        r->seg_first_d = bestD;
        for (int i = 0; i < r->n_cand; i++)
            r->Dbuf[i] = r->cand[i].d;
    } else {
        /* Eq. 3 with p fixed to the previous choice. */
        bestD = DBL_MAX;
        for (int i = 0; i < r->n_cand; i++) {
            double D = (double)r->prev.d + r->cand[i].d +
                       r->o.alpha * dis(r, &r->prev, &r->cand[i], fi.delta);
            r->Dbuf[i] = D;
            if (D < bestD)
                bestD = D, best = i;
        }
        r->seg_edges += bestD;
    }
    r->seg_frames++;
    if (fi.c_audio > 0)
        r->in_sil = 0;
    else if (!r->in_sil)
        r->in_sil = 1, r->sil_frames = 0;
    else
        r->sil_frames += fi.delta;
    r->prev = r->cand[best];
    r->have_prev = 1;
    fill_out(r, &fi, &r->cand[best], bestD, r->n_cand, out);
    if (r->o.average > 1 && r->n_cand > 1)
        out->w = average_best(r);
    if (r->pm) {
        /* pause_mean: the database's mouth at this pause age, the last non-neutral output's
         * offset from it decaying with --silence-relax's shape (none: m(L) at once) */
        if (out->source == 1) {
            const float *m = pause_row(r, r->in_sil ? r->sil_frames : 0);
            float g = 0;
            if (r->have_rl && r->o.silence_relax_ms > 0) {
                r->rl_frames += fi.delta;
                double L = 10.0 * r->rl_frames / r->o.silence_relax_ms;
                g = (float)(r->o.silence_relax_damped ? (1.0 + L) * exp(-L) : exp(-L));
            }
            const float *m0 = pause_row(r, r->sp_sil);
            for (uint32_t j = 0; j < r->ne; j++)
                r->wrl[j] = m[j] + g * (r->wsp[j] - m0[j]);
        } else {
            memcpy(r->wrl, out->w, sizeof(float) * r->ne);
            memcpy(r->wsp, out->w, sizeof(float) * r->ne);
            r->rl_frames = 0;
            r->sp_sil = r->in_sil ? r->sil_frames : 0;
        }
        r->have_rl = 1;
        out->w = r->wrl;
    } else if (r->o.silence_relax_ms > 0) {
        /* the mouth after speech stops closes over a few hundred ms (measured on the tune
         * take), not at once: decay the previous output instead of the neutral jump */
        if (out->source == 1 && r->have_rl && r->o.silence_relax_damped) {
            /* second order: the shape of the database's pauses (held, then closed) */
            r->rl_frames += fi.delta;
            double L = 10.0 * r->rl_frames / r->o.silence_relax_ms;
            float g = (float)((1.0 + L) * exp(-L));
            for (uint32_t j = 0; j < r->ne; j++)
                r->wrl[j] = g * r->wsp[j];
        } else if (out->source == 1 && r->have_rl) {
            float keep = expf(-10.0f * (float)fi.delta / r->o.silence_relax_ms);
            for (uint32_t j = 0; j < r->ne; j++)
                r->wrl[j] *= keep;
        } else {
            memcpy(r->wrl, out->w, sizeof(float) * r->ne);
            memcpy(r->wsp, out->w, sizeof(float) * r->ne);
            r->rl_frames = 0;
        }
        r->have_rl = 1;
        out->w = r->wrl;
    }
    if (r->o.smooth_ms > 0) {
        /* causal exponential smoothing over the segment's outputs, delta x 10 ms apart */
        float keep = r->have_sm ? expf(-10.0f * (float)fi.delta / r->o.smooth_ms) : 0.0f;
        for (uint32_t j = 0; j < r->ne; j++)
            r->wsm[j] = keep * r->wsm[j] + (1.0f - keep) * out->w[j];
        r->have_sm = 1;
        out->w = r->wsm;
    }
    return LIPREG_OK;
}

/* ---- dynamic programming ---------------------------------------------------------------- */

int lipreg_dp_push(lipreg_t *r, const lipreg_frame_t *in, char *err, size_t errsz)
{
    if (r->dp_solved)
        return err_fail(err, errsz, LIPREG_EARG, "lipreg_dp_push after solve without reset");
    frame_info_t fi;
    int rc = candidates(r, in, &fi, err, errsz);
    if (rc)
        return rc;
    if (r->dp_n == r->dp_cap) {
        size_t cap = r->dp_cap ? 2 * r->dp_cap : 1024;
        dp_frame_t *p = realloc(r->dp, cap * sizeof *p);
        if (!p)
            return err_fail(err, errsz, LIPREG_ENOMEM, "out of memory (%zu DP frames)", cap);
        r->dp = p;
        r->dp_cap = cap;
    }
    int n = r->n_cand;
    char *block = malloc((size_t)n * (sizeof(cand_t) + sizeof(double) + sizeof(int)));
    if (!block)
        return err_fail(err, errsz, LIPREG_ENOMEM, "out of memory (DP frame %zu)", r->dp_n);
    dp_frame_t *fr = &r->dp[r->dp_n];
    *fr = (dp_frame_t){fi.c_audio, fi.c_visual, fi.beta, fi.delta, n, 0, (cand_t *)block,
                       (double *)(block + (size_t)n * sizeof(cand_t)),
                       (int *)(block + (size_t)n * (sizeof(cand_t) + sizeof(double)))};
    memcpy(fr->cand, r->cand, (size_t)n * sizeof(cand_t));
    if (r->dp_n == 0) {
        for (int q = 0; q < n; q++)
            fr->C[q] = 0, fr->back[q] = -1;
    } else {
        /* Viterbi step: C_t(q) = min_p C_{t-1}(p) + D(N_{t-1,p}, N_{t,q}) (Eq. 3). */
        const dp_frame_t *pf = &r->dp[r->dp_n - 1];
        for (int q = 0; q < n; q++) {
            double best = DBL_MAX;
            int arg = 0;
            for (int p = 0; p < pf->n; p++) {
                double c = pf->C[p] + pf->cand[p].d + fr->cand[q].d +
                           r->o.alpha * dis(r, &pf->cand[p], &fr->cand[q], fi.delta);
                if (c < best)
                    best = c, arg = p;
            }
            fr->C[q] = best;
            fr->back[q] = arg;
        }
    }
    r->dp_n++;
    return LIPREG_OK;
}

size_t lipreg_dp_frames(const lipreg_t *r)
{
    return r->dp_n;
}

int lipreg_dp_solve(lipreg_t *r, char *err, size_t errsz)
{
    (void)err, (void)errsz;
    if (r->dp_solved || r->dp_n == 0)
        return LIPREG_OK;
    dp_frame_t *last = &r->dp[r->dp_n - 1];
    int q = 0;
    double E;
    if (r->dp_n == 1) {
        for (int i = 1; i < last->n; i++)
            if (last->cand[i].d < last->cand[q].d)
                q = i;
        E = last->cand[q].d;
        r->seg_first_d = E;
    } else {
        for (int i = 1; i < last->n; i++)
            if (last->C[i] < last->C[q])
                q = i;
        E = last->C[q];
        r->seg_edges = E;
    }
    for (size_t t = r->dp_n; t-- > 0;) {
        r->dp[t].choice = q;
        q = r->dp[t].back[q];
    }
    r->seg_frames = r->dp_n;
    r->dp_solved = 1;
    return LIPREG_OK;
}

void lipreg_dp_result(const lipreg_t *r, size_t t, lipreg_out_t *out)
{
    const dp_frame_t *fr = &r->dp[t];
    const cand_t *c = &fr->cand[fr->choice];
    frame_info_t fi = {.c_audio = fr->c_audio, .c_visual = fr->c_visual, .beta = fr->beta};
    double D = c->d;
    if (t > 0) {
        const dp_frame_t *pf = &r->dp[t - 1];
        const cand_t *p = &pf->cand[pf->choice];
        D = (double)p->d + c->d + r->o.alpha * dis(r, p, c, fr->delta);
    }
    fill_out(r, &fi, c, D, fr->n, out);
}
