/* A calibrated, causal speech/silence score for the PSPP silence element (issue 16; the paper's
 * Sec. 5.3 trusts audio only where silence < 0.4, c^a of Eq. 3). The acoustic model's summed
 * sil posterior alone misses pauses in noise and calls quiet speech silence; this combines it
 * with cues of the audio itself, per 25 ms PLP window (samples [160 k, 160 k + 400)):
 *
 *   p     the model's summed sil posterior of window k (clamped to [1e-4, 1 - 1e-4])
 *   snr   the window's log energy (dB, mean removed) above a causal running noise floor:
 *         the floor starts at the stream's first window, falls at once to any quieter window
 *         and rises by rise_db per frame otherwise (minimum tracking), never below -90 dBFS
 *   per   periodicity: the largest normalised autocorrelation of the window over lags of
 *         2.5 .. 12.5 ms (80 .. 400 Hz voicing)
 *   level the window's place between two causal quantile trackers of the log energy, a low one
 *         lo (10th percentile: the background, babble included) and a high one hi (90th: the
 *         speech): (e - lo) / max(hi - lo, 10 dB), clamped to [-0.5, 1.5]. Each tracker starts
 *         at the first window (hi 10 dB above) and moves by 1 dB per frame: lo down by 0.9 dB
 *         when e is below it, up by 0.1 dB otherwise (hi: 0.1 down, 0.9 up). Unlike snr, whose
 *         floor sits in babble's dips, level puts babble at the bottom of the stream's range
 *         and scales with it, so one weight serves clean (a 50 dB range) and 10 dB babble.
 *   gate  1 until the stream's first onset, then 0 for good: an onset is gate_frames windows
 *         in a row more than gate_db above the running mean of the energy so far (the mean of
 *         the first 50 windows, then an exponential one over 50): a live microphone hears the
 *         room, babble included, before anyone speaks; the model calls babble speech.
 *   recent the largest level over the last recent_frames windows (this one included; before
 *         the stream has that many, over those it has): a quiet frame inside a word (a stop
 *         closure, a weak fricative) has loud speech within 0.1-0.2 s before it, a pause in
 *         babble does not after its first 0.2 s, though the model hears speech in both.
 *
 *   z_k = bias + w_post logit(p) + w_snr min(snr, 40) / 10 + w_per per + w_level level
 *         + w_gate gate + w_recent recent
 *   smoothed causally: zs_k = z_k + hold (zs_{k-1} - z_k) when z_k > zs_{k-1} (a pause
 *   starts after the score has stayed high; speech onsets pass at once), then the score is
 *   sigmoid(zs_k), in [0, 1] like a posterior; silence when >= PHONE_SILENCE_THRESHOLD.
 *
 * No lookahead: window k's score uses samples up to 160 k + 400 and the past. The weights of
 * dnn_sil_default_config (bias 6.2, w_post 1, w_per -1, w_level -5, w_gate 5, onset 6 dB over
 * 3 windows, w_recent -4 over 20 windows; w_snr and hold 0) were chosen on cathy's training
 * split through the training noises (scripts/acoustic-silence-fit), never on the cathy test
 * split or GRID. What they cost: more frames inside words called silence (quiet frames:
 * closures, weak fricatives), and a babble of few talkers (peaks 6 dB over its mean) opens the
 * gate before anyone speaks (session 7's w_gate 8 kept more of a babble lead-in silent, but
 * called more clear speech at a stream's start silence).
 * lib/ convention: NULL from dnn_sil_new with the reason in err, else 0 or a negative AVF_E*
 * code; nothing is printed. */
#ifndef AVFACE_DNN_SILENCE_H
#define AVFACE_DNN_SILENCE_H

#include <stddef.h>

typedef struct {
    double bias, w_post, w_snr, w_per;
    double rise_db; /* noise floor rise per 10 ms frame, dB (0 .. 10) */
    double hold;    /* smoothing of rising scores (0 = none .. < 1) */
    /* The babble and lead-in cues (0 = off, the score of the six above alone): */
    double w_level; /* weight of the relative level (-100 .. 100) */
    double w_gate;  /* added to z until the stream's first onset (0 .. 100) */
    double gate_db; /* onset: this far above the running mean (0 .. 60 dB) ... */
    double gate_frames; /* ... for this many windows in a row (1 .. 100, whole); both are
                         * range-checked only when w_gate != 0, never accepted NaN/Inf */
    double w_recent;      /* weight of the recent level (-100 .. 100; 0 = off) ... */
    double recent_frames; /* ... the largest level over this many windows, this one and the
                           * ones before (1 .. 100, whole; range-checked only when w_recent != 0,
                           * never accepted NaN/Inf) */
} dnn_sil_config_t;

/* The silence head (issue 16, dnn-pspp --silence-head; paper Sec. 4.1's causal constraint,
 * Sec. 5.3's c^a): instead of the hand-shaped z above, z is a function (dnn_sil_set_head) of
 * DNN_SIL_HEAD_FEATS causal features of window k and the windows before it (never after):
 *   f1 logit p          f2 max logit p, last 5   f3 mean logit p, last 20
 *   f4 level            f5 max level, last 20    f6 max level, last 5
 *   f7 mean level, last 50                       f8 gate (pre-onset)
 *   f9 periodicity      f10 mean periodicity, last 10
 *   f11 min(snr, 40) / 10                        f12 range: (hi - lo) / 10 dB, in [1, 6]
 *   f13 level x range   f14 logit p x level      f15 (e_k - e_{k-5}) / 10 dB, in [-3, 3]
 *   f16 exp(-k / 100) (the stream's first second: the trackers still settling)
 *   f17 min level, last 10                       f18 gate x logit p
 * and (session 10: cues that might tell a target speaker's pause from babble and from a quiet
 * frame inside a word, which the first 18 did not):
 *   f19 top: the largest posterior of one non-silence class (dnn_sil_set_post_stats; babble,
 *       many voices at once, spreads the model's mass where one voice concentrates it)
 *   f20 the posterior's entropy / log K (the same question asked of the whole distribution)
 *   f21 windows since the last confident speech window (logit p < -3), min(n, 200) / 100:
 *       0 on one; counted from the stream's start before the first
 *   f22 level against the speech's: (e_k - S) / 10 dB in [-5, 2], S the mean energy of the
 *       confident speech windows so far (of the first 20, then exponential over 20; the high
 *       tracker hi until there is one): a pause in babble is the babble's level, well under
 *       the talker's, a vowel is near it, whatever the recording's floor
 *   f23 max periodicity, last 5                  f24 mean top, last 20
 * What they bought (heads of data/silence-head-s10-*.weights, bench.d/silence-head.sh; the
 * shipped head still reads f1..f18): on the cathy test split 1-2.6 points more of the 10 dB
 * babble pauses found and the babble lead-in 93.5 -> 95.2 %, at the same clear speech called
 * silence (1.3 % there) and in-word silence; not the targets. On the dev set 95 % of the
 * babble pauses cost 3.5 % of the clear speech: the frames are alike to every cue here.
 * and (session 11: a level that is not scaled by the stream's range, which squashed the range
 * scaled cues on GRID's wider-ranged speech: 57 % of its word frames 10-20 dB above the
 * background were called silence, 3.9 % of cathy's):
 *   f25 above the floor: (e_k - N_k) / 10 dB in [-1, 6], N_k the noise floor by minimum
 *       statistics (Martin 2001, without the bias compensation): the smallest, over the last
 *       150 windows (1.5 s), of the smoothed power P_k = 0.7 P_{k-1} + 0.3 10^(e_k / 10)
 *       (P_0 = 10^(e_0 / 10)), in dB. Babble is never quiet for 1.5 s, so its floor is the
 *       babble's level and a pause in it sits near 0; a quiet frame inside a clean word
 *       sits 15-20 dB up, whatever the loudest speech does
 *   f26 speech over the floor: (S - N_k) / 10 dB in [0, 8], S f22's speech level (the high
 *       tracker hi before the first confident speech window): the stream's SNR, ~1 in 10 dB
 *       babble, 3-4 clean
 *   f27 max f25, last 20                         f28 mean f25, last 5
 *   f29 (10 log10 P_k - N_k) / 10 dB in [-1, 6] (the smoothed power above the floor)
 *   f30 max f25, last 5
 * What they bought (dev set, session 11's numpy fits of one recipe, a head on f1-f3, f8-f11,
 * f15, f16, f18-f30 with clear speech weighing 10, with and without f25..f30): silences found
 * clean 93.8 -> 95.5 %, 10 dB babble 92.2 -> 95.0 %, babble lead-in 91.2 -> 95.8 % at the same
 * <= 1 % of clear speech called silence. data/silence-head-s11-cathy.weights (that recipe by
 * scripts/acoustic-silence-head, not shipped; dev 94.8 / 94.2 / 95.7 %, clear speech called
 * silence 0.05 / 0.90 %), cathy test split: silences found clean
 * 96.8 %, 10 dB babble 96.1 % (session 9's 95.6, 91.0), babble lead-in 95.4 % (93.5), clear
 * speech called silence 0.24 / 1.33 % (0.29 / 1.24); GRID's word frames kept as speech 82.6 %
 * (81.4; no head 95.9 on the same stream, 94.2 in session 10's note). What none solves: a
 * causal head that finds a clean pause's first frames also takes a stranger's quiet in-word
 * frames (closures), where the model is less
 * sure than on cathy's own: on the dev set's voice-low (scripts/acoustic-conditions) the heads
 * call 14-20 % of the word frames silence, the posterior alone 6.5 %, as on GRID.
 * ("last N": this window and the N - 1 before it, or as many as the stream has). A small
 * network (one tanh layer; or a logistic regression) on speech/non-speech of cathy's training split (forced alignment, the dev
 * utterances excluded) through the training noises and lead-ins, its bias then set on the dev
 * set (scripts/acoustic-silence-head). The level trackers, the gate (gate_db, gate_frames)
 * and the snr floor (rise_db) are the config's; its weights and hold are not used. */
#define DNN_SIL_HEAD_FEATS 30
/* Session 9's heads read f1..f18 only: their weights are laid out as a head of 18 features
 * (dnn_sil_set_head_v1 pads them with zeros for f19..f30, the same z); session 10's read
 * f1..f24 (dnn_sil_set_head_v2; data/silence-head-s10-*.weights, 'v2:' there). */
#define DNN_SIL_HEAD_FEATS_V1 18
#define DNN_SIL_HEAD_FEATS_V2 24

/* The cues of one window (for tuning and --silence-trace). */
typedef struct {
    double post, snr_db, periodicity, energy_db, floor_db, score;
    double level; /* relative level, clamped to [-0.5, 1.5] */
    double recent; /* the largest level over the last recent_frames windows */
    int pre_onset; /* 1 while the stream has had no onset yet */
    double head[DNN_SIL_HEAD_FEATS + 1]; /* the head's features f1..f30 (head[0] = 1); only
                                          * with a head (dnn_sil_set_head) */
} dnn_sil_cues_t;

typedef struct dnn_sil dnn_sil_t;

/* The fitted default weights (see above). */
dnn_sil_config_t dnn_sil_default_config(void);

/* A scorer for 16 kHz audio, the caller's (dnn_sil_free). NULL when a config value is out of
 * range or not finite, or out of memory, the reason in err. */
dnn_sil_t *dnn_sil_new(const dnn_sil_config_t *cfg, char *err, size_t errsz);
void dnn_sil_free(dnn_sil_t *s);
#define DNN_SIL_HEAD_MAX_HIDDEN 64
/* Weights of a head with `hidden` units: hidden 0 (a logistic regression) DNN_SIL_HEAD_FEATS
 * + 1, else hidden (DNN_SIL_HEAD_FEATS + 2) + 1. */
#define DNN_SIL_HEAD_WEIGHTS(hidden) \
    ((hidden) ? (hidden) * (DNN_SIL_HEAD_FEATS + 2) + 1 : DNN_SIL_HEAD_FEATS + 1)
/* Score with the silence head, weights w copied; NULL = the fitted default
 * (dnn_sil_default_head). With F = DNN_SIL_HEAD_FEATS + 1 (31): hidden 0: z = w[0] +
 * sum_i w[i] f_i (w = bias, then f1..f30's weights). hidden H in 1..DNN_SIL_HEAD_MAX_HIDDEN,
 * one tanh layer: unit j's bias and 30 weights are w[F j .. F j + 30] (u_j = tanh(w[F j] +
 * sum_i w[F j + i] f_i)), then the output's bias w[F H] and weights w[F H + 1 + j]:
 * z = w[F H] + sum_j w[F H + 1 + j] u_j.
 * AVF_EARG when hidden is out of range or a weight is not finite or beyond +-1000, with the
 * reason in err; the head set before (if any) is kept. */
int dnn_sil_set_head(dnn_sil_t *s, const double *w, int hidden, char *err, size_t errsz);
/* The same for weights in session 9's 18-feature layout (DNN_SIL_HEAD_FEATS_V1 in place of
 * DNN_SIL_HEAD_FEATS above): f19..f30 weigh 0; and in session 10's 24-feature layout
 * (DNN_SIL_HEAD_FEATS_V2): f25..f30 weigh 0. */
int dnn_sil_set_head_v1(dnn_sil_t *s, const double *w, int hidden, char *err, size_t errsz);
int dnn_sil_set_head_v2(dnn_sil_t *s, const double *w, int hidden, char *err, size_t errsz);
/* The fitted default head: its weights, *hidden its hidden units, in the layout of
 * DNN_SIL_HEAD_FEATS. */
const double *dnn_sil_default_head(int *hidden);
/* The posterior's statistics for the next window dnn_sil_next scores (f19, f20): top, the
 * largest posterior of one non-silence class, and entropy / log K, both in [0, 1] (clamped).
 * Used by that one call only; without it f19 = 1 - p, f20 = 0. */
void dnn_sil_set_post_stats(dnn_sil_t *s, double top, double entropy);
/* Forget the stream (a new one starts: window 0 is again samples [0, 400)). */
void dnn_sil_reset(dnn_sil_t *s);
/* Append n samples (full scale +-1, finite: the caller checks) of the stream; the cues of
 * every window they complete are queued. AVF_ENOMEM (the queue could not grow). */
int dnn_sil_push_audio(dnn_sil_t *s, const float *x, size_t n);
/* Score the next window in stream order with its sil posterior: *score (and *cues, may be
 * NULL). AVF_EORDER when that window's samples have not all been pushed yet (the caller gets
 * PLP before its AUDIO), with the message in err. */
int dnn_sil_next(dnn_sil_t *s, double post, double *score, dnn_sil_cues_t *cues, char *err,
                 size_t errsz);

/* The option strings of dnn-pspp (lib/dnn/silence_parse.c; here so that the fuzz target
 * tests/fuzz/fuzz_option_files.c reaches them, issue 12), s[0..len) (a NUL byte in it is
 * refused). Messages read after the option's name ("--silence-weights wants ...") and quote
 * the list's first 40 bytes, others escaped (\xNN); nothing is range-checked here beyond
 * each number's own (dnn_sil_new and dnn_sil_set_head check the values, NaN included).
 *
 * --silence-weights: 6, 10 or 12 comma-separated numbers (the config's fields in order;
 * 6: w_level = w_gate = 0, gate 6 dB over 3; <= 10: w_recent = 0 over 20) into *cfg. 0, or
 * AVF_EARG "wants six numbers bias,...,hold, ten (...) or twelve (...), got 'LIST'" (with
 * ": number K 'X' is not a number" or "... is out of range" for a bad element). */
int dnn_sil_config_parse(const char *s, size_t len, dnn_sil_config_t *cfg, char *err,
                         size_t errsz);
/* --silence-head-weights: an optional 'v1:' or 'v2:' (*layout 1, 2: session 9's or 10's
 * features; else 0), then DNN_SIL_HEAD_WEIGHTS(H) numbers for the layout's feature count
 * (H = 0..DNN_SIL_HEAD_MAX_HIDDEN, into *hidden) into w[0..max). 0, or AVF_EARG "wants
 * [after 'vN:'] F+1 numbers (bias and F weights) or H x F+2 + 1 (H = 1..64 hidden units),
 * got 'LIST'" (and the bad element, as above). */
int dnn_sil_head_parse(const char *s, size_t len, double *w, int max, int *hidden, int *layout,
                       char *err, size_t errsz);

#endif
