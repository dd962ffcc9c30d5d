/* Lip motion regression of paper Sec. 5.3: for each input frame t (PSPP a_t with its f backward
 * neighbours, lip performance vector v_t, confidences c^a_t, c^v_t) pick one candidate
 * subsequence of the audio-visual database (lib/avdb, Sec. 4.2) and output the middle frame's
 * mouth coefficient vector w^M_t.
 *
 *   Eq. 1  d(t,k) = sum_{j=-f..0} ||a_{t+j} - a_{k+j}||^2 + beta ||v_t - v_k||^2,
 *          beta = beta_scale exp(-c^a / c^v)   (c^v = 0 -> beta = 0)
 *   Eq. 3  D(N_{t,p}, N_{t+1,q}) = d(t,p) + d(t+1,q) + alpha dis(w~_t^p, w~_{t+1}^q)
 *
 * Candidates: the K nearest database frames of a_t (KD-tree over a) and the K nearest of v_t
 * (KD-tree over v), deduplicated; or, with full_search, the 2K frames of smallest exact Eq. 1
 * over the whole database (Fig. 4's reference). Each candidate k stands for the subsequence
 * k-f..k+f, indices clamped into k's sentence. When c^a = 0 and c^v < cv_threshold the neutral
 * sequence (w = 0, v = v(0)) is the only candidate (source 1).
 *
 * Greedy search (lipreg_push, streaming): the first frame of a segment takes the candidate of
 * minimum Eq. 1; every later frame the q minimising Eq. 3 with p fixed to the previous choice.
 * Dynamic programming (lipreg_dp_*, offline): the path minimising the sum of Eq. 3 over a
 * whole segment (Viterbi; memory grows with the segment).
 *
 * Path energy (Table 1's AvE = energy / frames): the sum of Eq. 3 over the consecutive pairs
 * of a segment's chosen path; a segment of one frame counts its d(t,k). The neutral candidate
 * has d = 0 (it is then the only candidate, so its d decides nothing).
 *
 * lib/ convention: 0 or a negative LIPREG_E* code (= AVF_E..., lib/util/err.h) with a one-line
 * message in err; nothing is printed. A lipreg_t borrows the database (which must outlive it)
 * and is not thread-safe. */
#ifndef AVFACE_LIPREG_H
#define AVFACE_LIPREG_H

#include <stddef.h>
#include <stdint.h>

#include "avdb/avdb.h"
#include "util/err.h"

/* The module's names for the AVF_E... codes of lib/util/err.h (issue 13: one error set). */
enum {
    LIPREG_OK = AVF_OK,
    LIPREG_EARG = AVF_EARG,       /* bad option or input (dimension, NULL row) */
    LIPREG_ENOMEM = AVF_ENOMEM,
    LIPREG_EDB = AVF_EEXTERNAL,   /* the database's KD-tree search failed (message from
                                     lib/avdb, FLANN) */
};

#define LIPREG_MAX_F 16  /* largest f (backward neighbours / half sequence length) */
#define LIPREG_MAX_K 512 /* largest K per tree */
#define LIPREG_NEUTRAL UINT64_MAX /* lipreg_out_t.k of the neutral candidate */

typedef enum {
    LIPREG_FUSED = 0,      /* the paper's audio-visual regression */
    LIPREG_AUDIO_ONLY = 1, /* beta = 0, c^v treated as 0, candidates from the a-tree only */
    LIPREG_VISUAL_KNN = 2, /* audio term dropped, c^a treated as 0, candidates from the v-tree */
} lipreg_mode_t;

typedef struct {
    int K;                   /* nearest neighbours per tree (20) */
    int f;                   /* backward PSPP neighbours and half sequence length (2) */
    float alpha;             /* smoothness weight of Eq. 3 (5) */
    float beta_scale;        /* the 2.7 of beta = 2.7 exp(-c^a/c^v) */
    float silence_threshold; /* c^a = 0 when the PSPP silence element > this (0.4) */
    float cv_threshold;      /* neutral fallback when c^a = 0 and c^v < this (0.5) */
    int checks;              /* FLANN search effort (leaves visited); <= 0 exact scan */
    int full_search;         /* exact Eq. 1 over all N frames instead of the two KD-trees */
    lipreg_mode_t mode;
    int average;             /* greedy output: the mean of the centre frames' w of the
                                `average` candidates of smallest Eq. 3 (1 = the paper: the
                                chosen one alone); the path still follows the best one */
    float smooth_ms;         /* greedy output: causal exponential smoothing of w^M with this
                                time constant (ms; the weight of the previous output is
                                exp(-10 delta / smooth_ms)); 0 = none (the paper); the path
                                and its energy are unchanged */
    float beta_power;        /* beta = beta_scale exp(-c^a / (c^v)^beta_power): 1 = the paper;
                                above 1 lowers the lips' weight faster as c^v falls (an
                                avface addition, issue 9) */
    float silence_relax_ms;  /* greedy output: when the neutral sequence is the choice (silence
                                and no usable lips), relax from the previous output towards
                                w = 0 with this time constant (ms) instead of jumping to it;
                                0 = jump (the paper) */
    int silence_relax_damped; /* with silence_relax_ms: the critically damped (second-order)
                                relaxation w_s (1 + L/tau) exp(-L/tau) from the last speech
                                output w_s, L the time since it, instead of the first-order
                                exp(-L/tau): the mouth holds, then closes, as the database's
                                own pauses do (tau 90 ms fits them: bench.d/fusion-pause.sh);
                                0 = first order (an avface addition, issue 9) */
    int pause_mean;           /* greedy output: when the neutral sequence is the choice, the
                                database's mean mouth m(L) at the same time L into its pauses
                                (L = time since c^a fell to 0; the mean over every database
                                pause of that age, computed at start-up: the expected mouth of
                                the pause gestures audio cannot see) instead of w = 0; with
                                silence_relax_ms the last non-neutral output's offset from m
                                decays onto it. The path and its energy are unchanged
                                (an avface addition, issue 9); 0 = off */
    float v_trust_ms;         /* Eq. 1's beta scaled by how well the lips agree with the audio
                                on this stream (an avface addition, issue 9, session 9): over
                                speech frames with c^v >= v_trust_cv, causal running means
                                (time constant v_trust_ms, the plain mean at first) of
                                S = the spread of the K nearest database frames of a_t in v,
                                mean ||v_k - v^a||^2 around their mean v^a (how much the lips
                                vary for this sound), and O = ||v_t - v^a||^2 (how far the
                                tracked lips are from it); beta x min(1, v_trust_scale S / O)
                                from the frame after 10 are in: a fit whose lips stray from
                                every sound's range (a colour fit on a hard look) weighs less
                                than c^v alone says (alone it lost RGB-D on the held-out
                                n9- takes; with v_trust_mix it is in lipregress --tuned,
                                session 9); 0 = off */
    float v_trust_cv;         /* c^v a frame needs to enter S and O (0.3) */
    int v_trust_mix;          /* v_trust_ms's factor f taken as c^v + (1 - c^v) f on each frame:
                                with probability c^v the lips are right and their distance
                                from the audio's frames is the speaker's style (the paper's
                                beta), else it is the fit's error (beta x f); 0 = f alone */
    float v_trust_scale;      /* the factor's scale (1: O = S, lips as close to the audio's
                                frames as those are to each other, keeps the paper's beta) */
    float v_z_weight;         /* lambda_z: the weight of the lip vector's z (depth, the model's
                                forward axis) components wherever the tracked lips v_t meet the
                                database's: Eq. 1's beta ||v_t - v_k||^2 becomes beta sum_i
                                (dx_i^2 + dy_i^2 + lambda_z dz_i^2), the v-tree's K nearest are
                                the nearest under that distance (a weighted index built at
                                start-up: avdb_vindex, lib/avdb), and v_trust_ms's S and O use it
                                (an avface addition, issue 9, session 11). Hypothesis: a
                                colour-only fit sees the lips' x and y in the image but infers
                                their depth from the model, so its z is the error the camera
                                cannot correct; with z weighed down the database's real
                                audio-visual frames supply the mouth's depth motion given what
                                was seen and said (Sec. 5.3: the database resolves what each
                                modality lacks). Eq. 3's dis compares database frames with each
                                other and keeps the full v. 1 = the paper; 0 = z ignored */
} lipreg_opts_t;

/* The paper's values: K 20, f 2, alpha 5, beta_scale 2.7, silence 0.4, c^v 0.5; checks 128;
 * average 1, smooth_ms 0, silence_relax_ms 0, silence_relax_damped 0, pause_mean 0,
 * v_trust_ms 0 (v_trust_cv 0.3, v_trust_scale 1), beta_power 1, v_z_weight 1 (the additions
 * off). */
void lipreg_opts_default(lipreg_opts_t *o);

/* One input frame. Rows are borrowed for the duration of the call. */
typedef struct {
    /* a[0] = a_t (dim_a floats, NULL = no audio for this frame: c^a = 0, audio term and a-tree
     * dropped); a[j] = a_{t-j}, j = 1..f, the PSPP frames before a_t (NULL = not there, e.g.
     * at the start of a stream: the oldest one given stands in). */
    const float *a[LIPREG_MAX_F + 1];
    float silence;  /* the PSPP frame's silence element (c^a = silence > threshold ? 0 : 1) */
    const float *v; /* v_t (dim_v floats), NULL = no visual input (c^v = 0, v-tree dropped) */
    float c_visual; /* c^v_t (the caller passes 0 for an untracked frame) */
    int delta;      /* database frames (10 ms) since the previous input frame of the segment:
                     * 1 at 100 Hz, about 3 at 30 Hz; ignored for a segment's first frame */
} lipreg_frame_t;

typedef struct {
    float c_audio, c_visual, beta; /* as used by Eq. 1 for this frame (after the mode) */
    uint32_t source;               /* 0 database regression, 1 neutral fallback */
    uint64_t k;                    /* chosen centre frame, LIPREG_NEUTRAL for the neutral one */
    float d;                       /* Eq. 1 of the choice */
    double D;                      /* Eq. 3 of the edge into this frame (its d for a first one) */
    int n_cand;                    /* candidates considered */
    const float *w;                /* w^M_t (n_exp floats; valid while the lipreg_t lives) */
} lipreg_out_t;

typedef struct lipreg lipreg_t;

/* A regressor on db (borrowed). v_neutral (dim_v floats, copied) is v(0), the lip vector of
 * w = 0 on the neutral identity (the neutral candidate's v). Checks the options' ranges and,
 * unless full_search or checks <= 0, that db has its KD-tree indices. With v_z_weight != 1
 * (and the v-tree in use) makes the weighted lip-vector index (avdb_vindex: 80 MB at N =
 * 204 433; its tree loaded from the database when the file stores one for these weights,
 * else built, about 1.3 s; with checks <= 0 only its weighted copy, searched exactly). NULL
 * on failure with err set. */
lipreg_t *lipreg_new(const avdb_t *db, const float *v_neutral, const lipreg_opts_t *o,
                     char *err, size_t errsz);
void lipreg_free(lipreg_t *r);
/* The weighted lip-vector index the v-tree search uses (v_z_weight != 1), or NULL: for
 * lipregress --stats (avdb_vindex_stored: loaded from the database or built at start-up). */
const avdb_vindex_t *lipreg_vindex(const lipreg_t *r);

/* v_trust_ms's running means S and O and the frames they hold; the factor beta is multiplied
 * by now. LIPREG_EARG when v_trust_ms is off. */
int lipreg_v_trust(const lipreg_t *r, double *S, double *O, uint64_t *frames, float *factor);

/* With o.pause_mean: the database's pause curve m(L), len rows of n_exp floats, row L the
 * mean w of the database frames L frames (10 ms each) into a pause (a run of frames with
 * silence > the threshold, begun after speech or at a break of the 10 ms clock); pauses older
 * than len - 1 frames use the last row (rows stop where fewer than 20 pauses reach that age).
 * Borrowed from r. 0, or LIPREG_EARG when pause_mean is off. */
int lipreg_pause_curve(const lipreg_t *r, const float **m, int *len);

/* Start a new segment (an END in the stream): the next frame is a first frame again, and the
 * DP frames are discarded. Energy and frame counters are kept, and v_trust_ms's means (one
 * speaker, one camera). */
void lipreg_reset(lipreg_t *r);

/* beta of Eq. 1: scale exp(-c_a / c_v), 0 when c_v <= 0. */
float lipreg_beta(float scale, float c_audio, float c_visual);

/* Greedy search: regress one frame and fill *out. 0 or LIPREG_EARG / LIPREG_EDB. */
int lipreg_push(lipreg_t *r, const lipreg_frame_t *in, lipreg_out_t *out, char *err,
                size_t errsz);

/* Dynamic programming: add one frame of the segment (its candidates and the Viterbi step).
 * 0 or LIPREG_E*. */
int lipreg_dp_push(lipreg_t *r, const lipreg_frame_t *in, char *err, size_t errsz);
/* Frames added since the last reset. */
size_t lipreg_dp_frames(const lipreg_t *r);
/* Backtrack the minimum-energy path of the frames added; then lipreg_dp_result(r, t) gives
 * frame t's output (0 <= t < lipreg_dp_frames). 0 or LIPREG_ENOMEM. */
int lipreg_dp_solve(lipreg_t *r, char *err, size_t errsz);
void lipreg_dp_result(const lipreg_t *r, size_t t, lipreg_out_t *out);

/* The path energy summed over every segment so far (greedy: the frames pushed; DP: the
 * segments solved), and the frames it covers. */
double lipreg_energy(const lipreg_t *r);
uint64_t lipreg_energy_frames(const lipreg_t *r);

/* The comparison baseline of Sec. 6.1.2 (naive confidence blending, not the paper's method):
 * out = (c_a w_audio + c_v w_visual) / (c_a + c_v), zeros (neutral) when both are 0. out may
 * alias either input. Returns 1 when the result is the neutral one, else 0. */
int lipreg_blend(float c_audio, const float *w_audio, float c_visual, const float *w_visual,
                 uint32_t n, float *out);

#endif
