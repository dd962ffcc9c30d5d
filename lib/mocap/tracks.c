/* Marker-track checks and repairs ahead of the Sec. 4.2 reconstruction (contract in tracks.h).
 * The passes are deliberately simple and local (one frame against the last accepted one), so
 * that every repair can be stated as "marker, frames, what" and checked by a person. */
#include "mocap/tracks.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "util/err.h"

enum { WHY_OK = 0, WHY_UNSEEN, WHY_NONFINITE, WHY_JUMP };

void tracks_opts_default(tracks_opts_t *o)
{
    o->max_gap_frames = 10;
    o->cubic = 1;
    o->max_speed_cm_s = 300;
    o->swap_min_cm = 0.5f;
    o->min_valid = 6;
}

const char *tracks_kind_name(tracks_kind_t kind)
{
    switch (kind) {
    case TRACKS_NONFINITE:
        return "non-finite coordinates, invalidated";
    case TRACKS_JUMP:
        return "jump over the speed bound, invalidated";
    case TRACKS_SWAP:
        return "labels swapped with another marker, swapped back";
    case TRACKS_FILLED:
        return "gap interpolated";
    case TRACKS_GAP_KEPT:
        return "gap too long or at an end, left invalid";
    case TRACKS_SKIPPED:
        return "frames with too few valid markers, skipped";
    }
    return "?";
}

static float dist3(const float *a, const float *b)
{
    float dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrtf(dx * dx + dy * dy + dz * dz);
}

typedef struct {
    tracks_report_fn fn;
    void *user;
    tracks_stats_t *st;
} reporter_t;

static void emit(reporter_t *r, tracks_kind_t kind, uint32_t marker, uint32_t other,
                 uint32_t first, uint32_t count)
{
    switch (kind) {
    case TRACKS_NONFINITE:
        r->st->nonfinite++;
        break;
    case TRACKS_JUMP:
        r->st->jumps++;
        break;
    case TRACKS_SWAP:
        r->st->swaps++;
        break;
    case TRACKS_FILLED:
        r->st->filled++;
        break;
    case TRACKS_GAP_KEPT:
        r->st->gaps_kept++;
        break;
    case TRACKS_SKIPPED:
        break;
    }
    if (r->fn) {
        tracks_repair_t rep = {kind, marker, other, first, count};
        r->fn(&rep, r->user);
    }
}

/* Exchange the tracks of markers i and j from frame f0 to the end. */
static void swap_suffix(float *pos, uint8_t *valid, uint8_t *why, uint32_t n_frames,
                        uint32_t M, uint32_t f0, uint32_t i, uint32_t j)
{
    for (uint32_t f = f0; f < n_frames; f++) {
        size_t a = (size_t)f * M + i, b = (size_t)f * M + j;
        for (int c = 0; c < 3; c++) {
            float t = pos[3 * a + c];
            pos[3 * a + c] = pos[3 * b + c];
            pos[3 * b + c] = t;
        }
        uint8_t t = valid[a];
        valid[a] = valid[b];
        valid[b] = t;
        t = why[a];
        why[a] = why[b];
        why[b] = t;
    }
}

/* Fill frames a..b-1 of marker i from its valid neighbours a-1 and b (and a-2, b+1 when valid,
 * for the tangents of the cubic). */
static void fill_gap(float *pos, const uint8_t *valid, uint32_t n_frames, uint32_t M, uint32_t i,
                     uint32_t a, uint32_t b, int cubic)
{
    const float *pl = pos + 3 * ((size_t)(a - 1) * M + i), *pr = pos + 3 * ((size_t)b * M + i);
    float span = (float)(b - (a - 1));
    float ml[3], mr[3]; /* tangents per frame */
    for (int c = 0; c < 3; c++)
        ml[c] = mr[c] = (pr[c] - pl[c]) / span;
    if (cubic) {
        if (a >= 2 && valid[(size_t)(a - 2) * M + i])
            for (int c = 0; c < 3; c++)
                ml[c] = pl[c] - pos[3 * ((size_t)(a - 2) * M + i) + c];
        if (b + 1 < n_frames && valid[(size_t)(b + 1) * M + i])
            for (int c = 0; c < 3; c++)
                mr[c] = pos[3 * ((size_t)(b + 1) * M + i) + c] - pr[c];
    }
    for (uint32_t f = a; f < b; f++) {
        float t = (float)(f - (a - 1)) / span;
        float *p = pos + 3 * ((size_t)f * M + i);
        if (!cubic) {
            for (int c = 0; c < 3; c++)
                p[c] = pl[c] + t * (pr[c] - pl[c]);
            continue;
        }
        float t2 = t * t, t3 = t2 * t;
        float h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + t, h01 = -2 * t3 + 3 * t2,
              h11 = t3 - t2;
        for (int c = 0; c < 3; c++)
            p[c] = h00 * pl[c] + h10 * span * ml[c] + h01 * pr[c] + h11 * span * mr[c];
    }
}

typedef struct {
    uint32_t i, j, first;
} open_swap_t;

/* The state the repair stages share. */
typedef struct {
    float *pos;
    uint8_t *valid, *why;
    uint32_t n_frames, M;
    const tracks_opts_t *o;
    float rate_hz;
    reporter_t rep;
    float *last;      /* last accepted position per marker */
    int64_t *last_f;  /* its frame, -1 = none yet */
    uint32_t *cand;   /* markers that moved at least swap_min_cm at this frame */
    float *disp;      /* how far */
    open_swap_t *open; /* swaps not yet swapped back */
    size_t n_open, cap_open;
} repair_t;

/* (1) non-finite coordinates, markers not seen */
static void mark_unusable(repair_t *t, const float *residual)
{
    size_t ns = (size_t)t->n_frames * t->M;
    for (size_t s = 0; s < ns; s++) {
        float *p = t->pos + 3 * s;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2])) {
            t->why[s] = WHY_NONFINITE;
            p[0] = p[1] = p[2] = 0; /* no NaN survives, filled or not */
        } else if (residual && !(residual[s] >= 0)) {
            t->why[s] = WHY_UNSEEN;
        } else {
            t->why[s] = WHY_OK;
        }
        t->valid[s] = t->why[s] == WHY_OK;
    }
}

/* (2) at frame f: two markers that each moved onto the other's last position have swapped
 * labels from f on; swapping them back closes the range (reported then). */
static int undo_swaps(repair_t *t, uint32_t f, char *err, size_t errsz)
{
    const uint32_t M = t->M;
    const float *last = t->last;
    uint32_t nc = 0;
    for (uint32_t i = 0; i < M; i++) {
        size_t s = (size_t)f * M + i;
        if (!t->valid[s] || t->last_f[i] < 0 ||
            f - t->last_f[i] > (int64_t)t->o->max_gap_frames + 1)
            continue;
        t->disp[i] = dist3(t->pos + 3 * s, last + 3 * i);
        if (t->disp[i] >= t->o->swap_min_cm && t->disp[i] > 0)
            t->cand[nc++] = i;
    }
    uint32_t *cand = t->cand;
    for (uint32_t x = 0; x < nc; x++) {
        uint32_t i = cand[x];
        if (i == UINT32_MAX)
            continue;
        for (uint32_t y = x + 1; y < nc; y++) {
            uint32_t j = cand[y];
            if (j == UINT32_MAX)
                continue;
            const float *pi = t->pos + 3 * ((size_t)f * M + i);
            const float *pj = t->pos + 3 * ((size_t)f * M + j);
            if (!(dist3(pi, last + 3 * j) < t->disp[i] && dist3(pj, last + 3 * i) < t->disp[j]))
                continue;
            swap_suffix(t->pos, t->valid, t->why, t->n_frames, M, f, i, j);
            size_t k = 0;
            while (k < t->n_open && !(t->open[k].i == i && t->open[k].j == j))
                k++;
            if (k < t->n_open) { /* swapped back: the range is over */
                emit(&t->rep, TRACKS_SWAP, i, j, t->open[k].first, f - t->open[k].first);
                t->open[k] = t->open[--t->n_open];
            } else {
                if (t->n_open == t->cap_open) {
                    size_t c = t->cap_open ? 2 * t->cap_open : 8;
                    open_swap_t *no = realloc(t->open, c * sizeof *no);
                    if (!no)
                        return err_fail(err, errsz, AVF_ENOMEM, "out of memory (swaps)");
                    t->open = no;
                    t->cap_open = c;
                }
                t->open[t->n_open++] = (open_swap_t){i, j, f};
            }
            cand[x] = cand[y] = UINT32_MAX;
            break;
        }
    }
    return AVF_OK;
}

/* (3) at frame f: a sample farther from its marker's last accepted position than the speed
 * bound allows is a jump (invalid); the others are accepted. */
static void reject_jumps(repair_t *t, uint32_t f)
{
    const float step = t->o->max_speed_cm_s / t->rate_hz; /* cm per frame */
    for (uint32_t i = 0; i < t->M; i++) {
        size_t s = (size_t)f * t->M + i;
        if (!t->valid[s])
            continue;
        if (t->last_f[i] >= 0 &&
            dist3(t->pos + 3 * s, t->last + 3 * i) > step * (float)(f - t->last_f[i])) {
            t->valid[s] = 0;
            t->why[s] = WHY_JUMP;
            continue;
        }
        memcpy(t->last + 3 * i, t->pos + 3 * s, 3 * sizeof *t->last);
        t->last_f[i] = f;
    }
}

/* Marker i: its runs of invalidated samples reported, then (4) the gaps filled (up to
 * max_gap_frames, between two valid samples) or kept. */
static void fill_gaps(repair_t *t, uint32_t i)
{
    const uint32_t M = t->M, n_frames = t->n_frames;
    for (uint32_t f = 0; f < n_frames;) {
        uint8_t w = t->why[(size_t)f * M + i];
        uint32_t g = f + 1;
        while (g < n_frames && t->why[(size_t)g * M + i] == w)
            g++;
        if (w == WHY_NONFINITE)
            emit(&t->rep, TRACKS_NONFINITE, i, UINT32_MAX, f, g - f);
        else if (w == WHY_JUMP)
            emit(&t->rep, TRACKS_JUMP, i, UINT32_MAX, f, g - f);
        f = g;
    }
    for (uint32_t f = 0; f < n_frames;) {
        if (t->valid[(size_t)f * M + i]) {
            f++;
            continue;
        }
        uint32_t g = f + 1;
        while (g < n_frames && !t->valid[(size_t)g * M + i])
            g++;
        if (f > 0 && g < n_frames && g - f <= t->o->max_gap_frames) {
            fill_gap(t->pos, t->valid, n_frames, M, i, f, g, t->o->cubic);
            for (uint32_t h = f; h < g; h++)
                t->valid[(size_t)h * M + i] = 1;
            emit(&t->rep, TRACKS_FILLED, i, UINT32_MAX, f, g - f);
        } else {
            emit(&t->rep, TRACKS_GAP_KEPT, i, UINT32_MAX, f, g - f);
            t->rep.st->samples_invalid += g - f;
        }
        f = g;
    }
}

/* (5) frames with too few valid markers: counted, reported per run, flagged in frame_ok. */
static void skip_frames(repair_t *t, uint8_t *frame_ok)
{
    for (uint32_t f = 0; f < t->n_frames;) {
        uint32_t g = f;
        while (g < t->n_frames) {
            uint32_t nv = 0;
            for (uint32_t i = 0; i < t->M; i++)
                nv += t->valid[(size_t)g * t->M + i];
            int ok = nv >= t->o->min_valid;
            if (frame_ok)
                frame_ok[g] = (uint8_t)ok;
            if (ok)
                break;
            g++;
        }
        if (g > f) {
            emit(&t->rep, TRACKS_SKIPPED, UINT32_MAX, UINT32_MAX, f, g - f);
            t->rep.st->frames_skipped += g - f;
        }
        f = g + 1;
    }
}

int tracks_repair(float *pos, uint8_t *valid, const float *residual, uint32_t n_frames,
                  uint32_t n_markers, float rate_hz, const tracks_opts_t *o,
                  tracks_report_fn report, void *user, uint8_t *frame_ok,
                  tracks_stats_t *stats, char *err, size_t errsz)
{
    tracks_opts_t def;
    if (!o) {
        tracks_opts_default(&def);
        o = &def;
    }
    if (!pos || !valid || !n_markers || !(rate_hz > 0) || !isfinite(rate_hz) ||
        !(o->max_speed_cm_s > 0) || !(o->swap_min_cm >= 0))
        return err_fail(err, errsz, AVF_EARG, "bad track arguments (%u markers, rate %g Hz, "
                        "speed bound %g cm/s)", n_markers, (double)rate_hz,
                        (double)o->max_speed_cm_s);
    const uint32_t M = n_markers;
    tracks_stats_t local;
    memset(&local, 0, sizeof local);
    repair_t t = {.pos = pos, .valid = valid, .n_frames = n_frames, .M = M, .o = o,
                  .rate_hz = rate_hz, .rep = {report, user, stats ? stats : &local}};
    memset(t.rep.st, 0, sizeof *t.rep.st);
    size_t ns = (size_t)n_frames * M;
    t.why = malloc(ns ? ns : 1);
    t.last = malloc(3 * (size_t)M * sizeof *t.last);
    t.last_f = malloc((size_t)M * sizeof *t.last_f);
    t.cand = malloc((size_t)M * sizeof *t.cand);
    t.disp = malloc((size_t)M * sizeof *t.disp);
    int rc = AVF_OK;
    if (!t.why || !t.last || !t.last_f || !t.cand || !t.disp) {
        rc = err_fail(err, errsz, AVF_ENOMEM, "out of memory (%u x %u samples)", n_frames, M);
        goto out;
    }
    mark_unusable(&t, residual);
    /* (2) swaps and (3) jumps, one frame at a time against the last accepted positions */
    for (uint32_t i = 0; i < M; i++)
        t.last_f[i] = -1;
    for (uint32_t f = 0; f < n_frames; f++) {
        if ((rc = undo_swaps(&t, f, err, errsz)))
            goto out;
        reject_jumps(&t, f);
    }
    for (size_t k = 0; k < t.n_open; k++)
        emit(&t.rep, TRACKS_SWAP, t.open[k].i, t.open[k].j, t.open[k].first,
             n_frames - t.open[k].first);
    for (uint32_t i = 0; i < M; i++)
        fill_gaps(&t, i);
    skip_frames(&t, frame_ok);
out:
    free(t.why);
    free(t.last);
    free(t.last_f);
    free(t.cand);
    free(t.disp);
    free(t.open);
    return rc;
}
