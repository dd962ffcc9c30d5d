/* A calibrated, causal speech/silence score for the PSPP silence element (issue 16; the paper's
 * Sec. 5.3 trusts audio only where silence < 0.4, c^a of Eq. 3). The acoustic model's summed
 * sil posterior alone misses pauses in noise and calls quiet speech silence; this combines it
 * with two cues of the audio itself, per 25 ms PLP window (samples [160 k, 160 k + 400)):
 *
 *   p     the model's summed sil posterior of window k (clamped to [1e-4, 1 - 1e-4])
 *   snr   the window's log energy (dB, mean removed) above a causal running noise floor:
 *         the floor starts at the stream's first window, falls at once to any quieter window
 *         and rises by rise_db per frame otherwise (minimum tracking), never below -90 dBFS
 *   per   periodicity: the largest normalised autocorrelation of the window over lags of
 *         2.5 .. 12.5 ms (80 .. 400 Hz voicing)
 *
 *   z_k = bias + w_post logit(p) + w_snr min(snr, 40) / 10 + w_per per
 *   smoothed causally: zs_k = z_k + hold (zs_{k-1} - z_k) when z_k > zs_{k-1} (a pause
 *   starts after the score has stayed high; speech onsets pass at once), then the score is
 *   sigmoid(zs_k), in [0, 1] like a posterior; silence when >= PHONE_SILENCE_THRESHOLD.
 *
 * No lookahead: window k's score uses samples up to 160 k + 400 and the past. The weights in
 * dnn_sil_default_config (bias 2, w_post 1, w_snr -0.5, w_per -1.5, rise 0.02 dB, hold 0) were
 * chosen on cathy's training split through the training noises (scripts/acoustic-silence-fit),
 * never on the cathy test split or GRID.
 * lib/ convention: 0 or a negative AVF_E* code; nothing is printed. */
#ifndef AVFACE_DNN_SILENCE_H
#define AVFACE_DNN_SILENCE_H

#include <stddef.h>

typedef struct {
    double bias, w_post, w_snr, w_per;
    double rise_db; /* noise floor rise per 10 ms frame, dB (0 .. 10) */
    double hold;    /* smoothing of rising scores (0 = none .. < 1) */
} dnn_sil_config_t;

/* The cues of one window (for tuning and --silence-trace). */
typedef struct {
    double post, snr_db, periodicity, energy_db, floor_db, score;
} dnn_sil_cues_t;

typedef struct dnn_sil dnn_sil_t;

/* The fitted default weights (see above). */
dnn_sil_config_t dnn_sil_default_config(void);

/* A scorer for 16 kHz audio. *out is the caller's (dnn_sil_free). AVF_EARG when a config value
 * is out of range or not finite (message in err), AVF_ENOMEM. */
int dnn_sil_new(dnn_sil_t **out, const dnn_sil_config_t *cfg, char *err, size_t errsz);
void dnn_sil_free(dnn_sil_t *s);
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

#endif
