/* Forced alignment: unit sequence, frame scores, Viterbi over left-to-right phone HMMs
 * (paper Sec. 4.1: the labels of the DNN come from forced alignment). */
#include "align.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "phone/phone.h"
#include "util/err.h"

void align_config_default(align_config_t *cfg)
{
    cfg->self_loop = 0.6;
    cfg->sil_prob = 0.3;
    cfg->acoustic_scale = 1.0;
    cfg->beam = 0;
}

static int push_unit(align_unit_t *units, size_t cap, size_t *n, int phone, int optional,
                     int word)
{
    if (*n >= cap)
        return -1;
    units[(*n)++] = (align_unit_t){phone, optional, word};
    return 0;
}

int align_units_build(const int *phones, const int *word_len, size_t n_words, align_sil_t ends,
                      align_sil_t between, align_unit_t *units, size_t cap, size_t *n_units,
                      char *err, size_t errsz)
{
    *n_units = 0;
    if (n_words == 0)
        return err_fail(err, errsz, ALIGN_EARG, "the transcript has no words");
    size_t n = 0, p = 0;
    int full = 0;
    if (ends != ALIGN_SIL_NONE)
        full |= push_unit(units, cap, &n, PHONE_SIL, ends == ALIGN_SIL_OPTIONAL, -1);
    for (size_t w = 0; w < n_words; w++) {
        if (word_len[w] <= 0)
            return err_fail(err, errsz, ALIGN_EARG, "word %zu has no phones", w);
        if (w > 0 && between != ALIGN_SIL_NONE)
            full |= push_unit(units, cap, &n, PHONE_SIL, between == ALIGN_SIL_OPTIONAL, -1);
        for (int k = 0; k < word_len[w]; k++, p++)
            full |= push_unit(units, cap, &n, phones[p], 0, (int)w);
    }
    if (ends != ALIGN_SIL_NONE)
        full |= push_unit(units, cap, &n, PHONE_SIL, ends == ALIGN_SIL_OPTIONAL, -1);
    if (full)
        return err_fail(err, errsz, ALIGN_EARG, "more than %zu units", cap);
    *n_units = n;
    return 0;
}

size_t align_min_frames(const align_unit_t *units, size_t n_units)
{
    size_t n = 0;
    for (size_t u = 0; u < n_units; u++)
        if (!units[u].optional)
            n += ALIGN_STATES;
    return n;
}

int align_scores(const float *post, size_t n_frames, size_t n_classes, align_prior_t mode,
                 const float *prior, double floor, float *scores, char *err, size_t errsz)
{
    if (!n_frames || !n_classes)
        return err_fail(err, errsz, ALIGN_EARG, "no frames or no classes");
    if (!(floor > 0))
        return err_fail(err, errsz, ALIGN_EARG, "posterior floor %g is not positive", floor);
    if (mode == ALIGN_PRIOR_GIVEN && !prior)
        return err_fail(err, errsz, ALIGN_EARG, "no prior given");
    for (size_t i = 0; i < n_frames * n_classes; i++)
        if (!isfinite(post[i]))
            return err_fail(err, errsz, ALIGN_EARG, "posterior %zu of frame %zu is not finite",
                            i % n_classes, i / n_classes);
    /* Log priors first (all zero for uniform: a constant shift changes no path). */
    double *lp = calloc(n_classes, sizeof *lp);
    if (!lp)
        return err_fail(err, errsz, ALIGN_ENOMEM, "out of memory (%zu classes)", n_classes);
    if (mode == ALIGN_PRIOR_MEAN) {
        for (size_t t = 0; t < n_frames; t++)
            for (size_t c = 0; c < n_classes; c++)
                lp[c] += post[t * n_classes + c];
        for (size_t c = 0; c < n_classes; c++)
            lp[c] = log(fmax(lp[c] / (double)n_frames, floor));
    } else if (mode == ALIGN_PRIOR_GIVEN) {
        for (size_t c = 0; c < n_classes; c++) {
            if (!isfinite(prior[c]) || prior[c] < 0) {
                free(lp);
                return err_fail(err, errsz, ALIGN_EARG, "prior of class %zu is %g", c,
                                (double)prior[c]);
            }
            lp[c] = log(fmax(prior[c], floor));
        }
    }
    for (size_t t = 0; t < n_frames; t++)
        for (size_t c = 0; c < n_classes; c++) {
            size_t i = t * n_classes + c;
            scores[i] = (float)(log(fmax(post[i], floor)) - lp[c]);
        }
    free(lp);
    return 0;
}

/* Back-pointer codes: how the path reached (t, s). */
enum { BP_SELF = 0, BP_NEXT = 1, BP_SKIP = 2, BP_START = 3 };

/* align_viterbi's arguments: sizes, probabilities, the units and their classes, and the
 * trellis within the frames and the back-pointer limit. 0 or ALIGN_EARG / ETOOSHORT / ETOOBIG. */
static int check_viterbi_args(size_t n_frames, size_t n_classes, const int *class_of,
                              const align_unit_t *units, size_t n_units,
                              const align_config_t *cfg, char *err, size_t errsz)
{
    if (!n_units || !n_frames || !n_classes)
        return err_fail(err, errsz, ALIGN_EARG, "no units, frames or classes");
    if (!(cfg->self_loop > 0 && cfg->self_loop < 1))
        return err_fail(err, errsz, ALIGN_EARG, "self-loop probability %g is not in (0, 1)",
                        cfg->self_loop);
    if (!(cfg->sil_prob > 0 && cfg->sil_prob < 1))
        return err_fail(err, errsz, ALIGN_EARG, "silence probability %g is not in (0, 1)",
                        cfg->sil_prob);
    if (!(cfg->acoustic_scale > 0) || !(cfg->beam >= 0))
        return err_fail(err, errsz, ALIGN_EARG, "acoustic scale %g or beam %g out of range",
                        cfg->acoustic_scale, cfg->beam);
    for (size_t u = 0; u < n_units; u++) {
        if (units[u].phone < 0 || units[u].phone >= PHONE_COUNT)
            return err_fail(err, errsz, ALIGN_EARG, "unit %zu has phone id %d", u, units[u].phone);
        /* Skipping works across one optional unit at a time, and a path must exist. */
        if (units[u].optional && u > 0 && units[u - 1].optional)
            return err_fail(err, errsz, ALIGN_EARG, "units %zu and %zu are both optional", u - 1,
                            u);
        for (int k = 0; k < ALIGN_STATES; k++) {
            int c = class_of[units[u].phone * ALIGN_STATES + k];
            if (c < 0 || (size_t)c >= n_classes)
                return err_fail(err, errsz, ALIGN_EARG,
                                "phone %s state %d has no class among the %zu (class %d)",
                                phoneset_name(units[u].phone), k + 1, n_classes, c);
        }
    }
    if (n_units == 1 && units[0].optional)
        return err_fail(err, errsz, ALIGN_EARG, "the only unit is optional");
    size_t need = align_min_frames(units, n_units);
    if (n_frames < need)
        return err_fail(err, errsz, ALIGN_ETOOSHORT,
                        "the transcript needs at least %zu frames (%zu phones x %d states, one "
                        "frame each) but the utterance has %zu",
                        need, need / ALIGN_STATES, ALIGN_STATES, n_frames);
    size_t S = n_units * ALIGN_STATES;
    if (S > ALIGN_MAX_CELLS / n_frames)
        return err_fail(err, errsz, ALIGN_ETOOBIG,
                        "%zu frames x %zu states is over the %u back-pointer limit", n_frames, S,
                        ALIGN_MAX_CELLS);
    return 0;
}

/* The Viterbi trellis over S = units x ALIGN_STATES states: a back-pointer per (frame, state),
 * the previous and current frames' log scores, and each state's class. */
typedef struct {
    size_t S;
    uint8_t *bp;
    double *prev, *cur;
    int *emit;
} trellis_t;

/* The forward pass: prev holds the last frame's scores at the end. 0 or ALIGN_EBEAM. */
static int viterbi_forward(trellis_t *tr, const float *scores, size_t n_frames, size_t n_classes,
                           const align_unit_t *units, const align_config_t *cfg, char *err,
                           size_t errsz)
{
    const size_t S = tr->S;
    uint8_t *bp = tr->bp;
    const int *emit = tr->emit;
    const double lself = log(cfg->self_loop), lnext = log1p(-cfg->self_loop);
    const double lsil = log(cfg->sil_prob), lnosil = log1p(-cfg->sil_prob);
    const double ac = cfg->acoustic_scale;
    const double NEG = -INFINITY;

    /* t = 0: the path starts in the first unit, or past it when that one is optional. */
    for (size_t s = 0; s < S; s++)
        tr->prev[s] = NEG;
    tr->prev[0] = units[0].optional ? lsil : 0;
    bp[0] = BP_START;
    if (units[0].optional) {
        tr->prev[ALIGN_STATES] = lnosil;
        bp[ALIGN_STATES] = BP_START;
    }
    for (size_t s = 0; s < S; s++)
        if (tr->prev[s] > NEG)
            tr->prev[s] += ac * scores[emit[s]];

    for (size_t t = 1; t < n_frames; t++) {
        const float *row = scores + t * n_classes;
        const double *prev = tr->prev;
        double *cur = tr->cur;
        uint8_t *b = bp + t * S;
        double best = NEG;
        for (size_t s = 0; s < S; s++) {
            size_t u = s / ALIGN_STATES, k = s % ALIGN_STATES;
            double v = prev[s] + lself;
            uint8_t how = BP_SELF;
            if (s > 0) {
                double w = prev[s - 1] + lnext;
                if (k == 0 && units[u].optional)
                    w += lsil;
                if (w > v)
                    v = w, how = BP_NEXT;
            }
            if (k == 0 && u >= 2 && units[u - 1].optional) {
                double w = prev[s - ALIGN_STATES - 1] + lnext + lnosil;
                if (w > v)
                    v = w, how = BP_SKIP;
            }
            if (v > NEG)
                v += ac * row[emit[s]];
            cur[s] = v;
            b[s] = how;
            if (v > best)
                best = v;
        }
        if (best == NEG)
            return err_fail(err, errsz, ALIGN_EBEAM,
                            "no path survives frame %zu (widen or drop the beam)", t);
        if (cfg->beam > 0)
            for (size_t s = 0; s < S; s++)
                if (cur[s] < best - cfg->beam)
                    cur[s] = NEG;
        tr->cur = tr->prev;
        tr->prev = cur;
    }
    return 0;
}

/* The best path back from its end into path[0..n_frames), then as state segments into
 * segs[0..*n_segs). 0, ALIGN_EBEAM (no path reaches the end) or ALIGN_EARG (over cap). */
static int viterbi_backtrace(const trellis_t *tr, size_t n_frames, const align_unit_t *units,
                             size_t n_units, int *path, align_seg_t *segs, size_t cap,
                             size_t *n_segs, double *logprob, char *err, size_t errsz)
{
    const size_t S = tr->S;
    const double *prev = tr->prev;
    /* The path ends in the last unit, or before it when that one is optional. */
    size_t end = S - 1;
    if (units[n_units - 1].optional && prev[S - 1 - ALIGN_STATES] > prev[end])
        end = S - 1 - ALIGN_STATES;
    if (prev[end] == -INFINITY)
        return err_fail(err, errsz, ALIGN_EBEAM,
                        "no path reaches the transcript's end (widen or drop the beam)");
    if (logprob)
        *logprob = prev[end];
    size_t s = end;
    for (size_t t = n_frames; t-- > 0;) {
        path[t] = (int)s;
        uint8_t how = tr->bp[t * S + s];
        if (t == 0)
            break;
        if (how == BP_NEXT)
            s -= 1;
        else if (how == BP_SKIP)
            s -= ALIGN_STATES + 1;
    }
    size_t n = 0;
    for (size_t t = 0; t < n_frames; t++) {
        if (t > 0 && path[t] == path[t - 1]) {
            segs[n - 1].n_frames++;
            continue;
        }
        if (n >= cap)
            return err_fail(err, errsz, ALIGN_EARG, "more than %zu segments", cap);
        int u = path[t] / ALIGN_STATES;
        segs[n++] = (align_seg_t){u, units[u].phone, path[t] % ALIGN_STATES + 1, (int)t, 1};
    }
    *n_segs = n;
    return 0;
}

int align_viterbi(const float *scores, size_t n_frames, size_t n_classes, const int *class_of,
                  const align_unit_t *units, size_t n_units, const align_config_t *cfg,
                  align_seg_t *segs, size_t cap, size_t *n_segs, double *logprob, char *err,
                  size_t errsz)
{
    *n_segs = 0;
    int rc = check_viterbi_args(n_frames, n_classes, class_of, units, n_units, cfg, err, errsz);
    if (rc)
        return rc;
    const size_t S = n_units * ALIGN_STATES;
    trellis_t tr = {S, malloc(n_frames * S), malloc(S * sizeof *tr.prev),
                    malloc(S * sizeof *tr.cur), malloc(S * sizeof *tr.emit)};
    int *path = malloc(n_frames * sizeof *path);
    if (!tr.bp || !tr.prev || !tr.cur || !tr.emit || !path)
        rc = err_fail(err, errsz, ALIGN_ENOMEM, "out of memory (%zu frames x %zu states)",
                      n_frames, S);
    if (!rc) {
        for (size_t s = 0; s < S; s++)
            tr.emit[s] =
                class_of[units[s / ALIGN_STATES].phone * ALIGN_STATES + s % ALIGN_STATES];
        rc = viterbi_forward(&tr, scores, n_frames, n_classes, units, cfg, err, errsz);
    }
    if (!rc)
        rc = viterbi_backtrace(&tr, n_frames, units, n_units, path, segs, cap, n_segs, logprob,
                               err, errsz);
    free(tr.bp), free(tr.prev), free(tr.cur), free(tr.emit), free(path);
    return rc;
}
