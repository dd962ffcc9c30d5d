/* Streaming PLP extractor: see plp.h for the analysis chain and its conventions. */
#include "plp.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define FFT_N 512            /* real FFT length: next power of two above the 400-sample window */
#define FFT_HALF (FFT_N / 2) /* computed as a 256-point complex FFT of packed even/odd samples */
#define NBINS (FFT_HALF + 1) /* power spectrum bins 0 .. Nyquist */
#define NBANDS 21            /* critical bands 0 .. Bark(8 kHz) = 19.7, about 1 Bark apart */
#define PREEMPH 0.97
#define LOUDNESS_EXP 0.33    /* Hermansky 1990: intensity-loudness power law */

typedef struct {
    int lo, n; /* first bin, bin count (offset into weights at off) */
    int off;
} band_t;

struct plp {
    int norm_window;

    /* Analysis state. */
    double prev_x;          /* last raw sample, for pre-emphasis across pushes */
    double buf[PLP_WINDOW]; /* pre-emphasised samples of the window being filled */
    int have;               /* samples in buf */
    uint64_t samples;       /* consumed since open/reset */
    int64_t next_index;     /* index of the next window to complete */
    int pending;
    plp_frame_t out;

    /* Tables built once at open (so the per-frame work is multiply-adds). */
    double hamming[PLP_WINDOW];
    double tw256_re[FFT_HALF / 2], tw256_im[FFT_HALF / 2]; /* e^{-2 pi i j / 256} */
    double tw512_re[NBINS], tw512_im[NBINS];               /* e^{-2 pi i k / 512} */
    uint16_t bitrev[FFT_HALF];
    band_t band[NBANDS];
    double *weights; /* concatenated masking-curve weights of every band */
    double loudness[NBANDS];
    double idft[PLP_ORDER + 1][NBANDS];

    /* Normalisation: ring of the last norm_window raw frames and their running sums. */
    double *ring;    /* norm_window * PLP_NCEPS */
    int ring_pos, ring_count, since_resum;
    double sum[PLP_NCEPS], sumsq[PLP_NCEPS];
    int warmup; /* P of the warm start (plp.h) */
    double c0_offset; /* D of the c0 floor rule (plp.h); 0 = off */
    double c0_floor;  /* lowest raw c0 since open/reset */
};

/* Printed by scripts/plp-prior (8 flite/espeak-ng voices x 150 ARCTIC training prompts and 150
 * of cathy's training utterances, raw cepstra, 3 s windows). c0: mean unused; its variance is
 * set to 1.0 rather than measured, between read speech without pauses (0.55) and synthetic
 * speech with digitally silent gaps (4-8); the warm start is insensitive to it (cathy test
 * split phone accuracy within 0.3 points for 0.5..2). */
const double plp_prior_mean[PLP_NCEPS] = {
    0,           -0.476911,   -0.186347,    -0.00694033, -0.25308,
    -0.0884405,  -0.0890774,  -0.0344216,   -0.00859625, -0.0120348,
    -0.00646652, -0.00723849, 0.0124593};
const double plp_prior_var[PLP_NCEPS] = {
    1.0,        0.10707,    0.0362124,  0.0215019,   0.0166397,   0.0107593,  0.00438473,
    0.00487711, 0.00296376, 0.00162915, 0.00101237,  0.000682294, 0.000460699};

plp_config_t plp_default_config(void)
{
    plp_config_t c = {PLP_DEFAULT_NORM_WINDOW, PLP_DEFAULT_WARMUP};
    return c;
}

const char *plp_strerror(int rc)
{
    switch (rc) {
    case PLP_OK: return "ok";
    case PLP_EINVAL: return "invalid argument";
    case PLP_ENOMEM: return "out of memory";
    case PLP_ENONFINITE: return "sample is NaN or infinite";
    default: return "unknown error";
    }
}

static double hz_to_bark(double f) { return 6.0 * asinh(f / 600.0); }
static double bark_to_hz(double z) { return 600.0 * sinh(z / 6.0); }

/* Hermansky 1990, critical-band analysis: the masking curve Psi(dz), the spread of a masker to
 * a frequency dz Bark away from it (after Schroeder 1977): rising 25 dB/Bark below the masker,
 * a 1 Bark flat top, falling 10 dB/Bark above, zero outside [-1.3, 2.5]. */
static double masking_curve(double dz)
{
    if (dz < -1.3 || dz > 2.5)
        return 0.0;
    if (dz < -0.5)
        return pow(10.0, 2.5 * (dz + 0.5));
    if (dz <= 0.5)
        return 1.0;
    return pow(10.0, -1.0 * (dz - 0.5));
}

/* Hermansky 1990, equal-loudness pre-emphasis: the equal-loudness curve (hearing's sensitivity
 * at about 40 dB), w in rad/s, with the extra term Hermansky gives for Nyquist frequencies
 * above 5 kHz (a steep fall of sensitivity beyond 5 kHz). That last factor is written
 * 9.58e26 / (w^6 + 9.58e26) rather than 1 / (w^6 + 9.58e26), so that it is 1 at low frequency:
 * this only shifts c0 by a constant and keeps it in a readable range. */
static double equal_loudness(double f)
{
    double w2 = (2.0 * M_PI * f) * (2.0 * M_PI * f);
    double w4 = w2 * w2, w6 = w4 * w2;
    return (w2 + 56.8e6) * w4 / ((w2 + 6.3e6) * (w2 + 6.3e6) * (w2 + 0.38e9)) *
           (9.58e26 / (w6 + 9.58e26));
}

static int build_tables(plp_t *p)
{
    for (int n = 0; n < PLP_WINDOW; n++)
        p->hamming[n] = 0.54 - 0.46 * cos(2.0 * M_PI * n / (PLP_WINDOW - 1));
    for (int j = 0; j < FFT_HALF / 2; j++) {
        p->tw256_re[j] = cos(2.0 * M_PI * j / FFT_HALF);
        p->tw256_im[j] = -sin(2.0 * M_PI * j / FFT_HALF);
    }
    for (int k = 0; k < NBINS; k++) {
        p->tw512_re[k] = cos(2.0 * M_PI * k / FFT_N);
        p->tw512_im[k] = -sin(2.0 * M_PI * k / FFT_N);
    }
    int bits = 0;
    while ((1 << bits) < FFT_HALF)
        bits++;
    for (int i = 0; i < FFT_HALF; i++) {
        int r = 0;
        for (int b = 0; b < bits; b++)
            if (i & (1 << b))
                r |= 1 << (bits - 1 - b);
        p->bitrev[i] = (uint16_t)r;
    }

    /* Critical bands evenly spaced in Bark from 0 to Nyquist (Hermansky: about 1 Bark apart).
     * Each band keeps only its nonzero weights, a contiguous run of bins. */
    double zmax = hz_to_bark(PLP_SAMPLE_RATE / 2.0);
    double tmp[NBANDS][NBINS];
    int total = 0;
    for (int i = 0; i < NBANDS; i++) {
        double zc = zmax * i / (NBANDS - 1);
        int lo = -1, hi = -1;
        for (int k = 0; k < NBINS; k++) {
            double z = hz_to_bark((double)k * PLP_SAMPLE_RATE / FFT_N);
            /* Hermansky convolves, Theta(zc) = sum_z P(z) Psi(zc - z): a band gathers
             * bins up to 2.5 Bark below its centre (upward spread) and 1.3 Bark above. */
            tmp[i][k] = masking_curve(zc - z);
            if (tmp[i][k] > 0) {
                if (lo < 0)
                    lo = k;
                hi = k;
            }
        }
        p->band[i].lo = lo < 0 ? 0 : lo;
        p->band[i].n = lo < 0 ? 0 : hi - lo + 1;
        p->band[i].off = total;
        total += p->band[i].n;
        p->loudness[i] = equal_loudness(bark_to_hz(zc));
    }
    p->weights = malloc(sizeof(double) * (size_t)(total ? total : 1));
    if (!p->weights)
        return PLP_ENOMEM;
    for (int i = 0; i < NBANDS; i++)
        for (int j = 0; j < p->band[i].n; j++)
            p->weights[p->band[i].off + j] = tmp[i][p->band[i].lo + j];

    /* Inverse DFT of the auditory spectrum even-extended to 2 (NBANDS - 1) = 40 points: the
     * autocorrelation of the all-pole model (Hermansky 1990, autoregressive modelling).
     * Interior bands appear twice in the extension, the two ends once. */
    const int m_ext = 2 * (NBANDS - 1);
    for (int m = 0; m <= PLP_ORDER; m++)
        for (int i = 0; i < NBANDS; i++) {
            double mult = (i == 0 || i == NBANDS - 1) ? 1.0 : 2.0;
            p->idft[m][i] = mult * cos(2.0 * M_PI * m * i / m_ext) / m_ext;
        }
    return PLP_OK;
}

/* plp_open's failures: the code's plp_strerror text in err, then NULL. */
static plp_t *open_fail(int rc, char *err, size_t errsz)
{
    err_set(err, errsz, "%s", plp_strerror(rc));
    return NULL;
}

plp_t *plp_open(const plp_config_t *cfg, char *err, size_t errsz)
{
    plp_config_t c = cfg ? *cfg : plp_default_config();
    if (c.norm_window < 0 || c.norm_window > PLP_MAX_NORM_WINDOW || c.warmup_frames < 0 ||
        c.warmup_frames > PLP_MAX_NORM_WINDOW)
        return open_fail(PLP_EINVAL, err, errsz);
    plp_t *p = calloc(1, sizeof *p);
    if (!p)
        return open_fail(PLP_ENOMEM, err, errsz);
    p->norm_window = c.norm_window;
    p->warmup = c.warmup_frames;
    p->c0_offset = PLP_DEFAULT_C0_FLOOR;
    if (build_tables(p)) {
        plp_close(p);
        return open_fail(PLP_ENOMEM, err, errsz);
    }
    if (c.norm_window) {
        p->ring = malloc(sizeof(double) * PLP_NCEPS * (size_t)c.norm_window);
        if (!p->ring) {
            plp_close(p);
            return open_fail(PLP_ENOMEM, err, errsz);
        }
    }
    plp_reset(p);
    return p;
}

void plp_close(plp_t *p)
{
    if (!p)
        return;
    free(p->weights);
    free(p->ring);
    free(p);
}

void plp_reset(plp_t *p)
{
    if (!p)
        return;
    p->prev_x = 0.0;
    p->have = 0;
    p->samples = 0;
    p->next_index = 0;
    p->pending = 0;
    p->ring_pos = p->ring_count = p->since_resum = 0;
    memset(p->sum, 0, sizeof p->sum);
    memset(p->sumsq, 0, sizeof p->sumsq);
    p->c0_floor = INFINITY;
}

int plp_set_c0_floor(plp_t *p, double offset)
{
    if (!p || !(offset >= 0 && offset <= PLP_MAX_C0_FLOOR))
        return PLP_EINVAL;
    p->c0_offset = offset;
    return PLP_OK;
}

uint64_t plp_samples(const plp_t *p) { return p ? p->samples : 0; }

/* In-place radix-2 decimation-in-time complex FFT of FFT_HALF points. */
static void fft256(const plp_t *p, double *re, double *im)
{
    for (int i = 0; i < FFT_HALF; i++) {
        int j = p->bitrev[i];
        if (j > i) {
            double t = re[i]; re[i] = re[j]; re[j] = t;
            t = im[i]; im[i] = im[j]; im[j] = t;
        }
    }
    for (int len = 2; len <= FFT_HALF; len <<= 1) {
        int half = len >> 1, step = FFT_HALF / len;
        for (int s = 0; s < FFT_HALF; s += len) {
            for (int j = 0; j < half; j++) {
                double wr = p->tw256_re[j * step], wi = p->tw256_im[j * step];
                int a = s + j, b = a + half;
                double xr = re[b] * wr - im[b] * wi;
                double xi = re[b] * wi + im[b] * wr;
                re[b] = re[a] - xr;
                im[b] = im[a] - xi;
                re[a] += xr;
                im[a] += xi;
            }
        }
    }
}

/* Power spectrum |X[k]|^2, k = 0..256, of the 512-point real sequence x (the window, zero-
 * padded): packed as z[n] = x[2n] + i x[2n+1], one 256-point complex FFT, then split into the
 * even- and odd-sample spectra and recombined with the 512-point twiddles. */
static void power_spectrum(const plp_t *p, const double *x, double *pow_out)
{
    double re[FFT_HALF], im[FFT_HALF];
    for (int n = 0; n < FFT_HALF; n++) {
        re[n] = x[2 * n];
        im[n] = x[2 * n + 1];
    }
    fft256(p, re, im);
    pow_out[0] = (re[0] + im[0]) * (re[0] + im[0]);
    pow_out[FFT_HALF] = (re[0] - im[0]) * (re[0] - im[0]);
    for (int k = 1; k < FFT_HALF; k++) {
        int j = FFT_HALF - k;
        double er = 0.5 * (re[k] + re[j]), ei = 0.5 * (im[k] - im[j]); /* even samples */
        double or_ = 0.5 * (im[k] + im[j]), oi = -0.5 * (re[k] - re[j]); /* odd samples */
        double wr = p->tw512_re[k], wi = p->tw512_im[k];
        double xr = er + or_ * wr - oi * wi;
        double xi = ei + or_ * wi + oi * wr;
        pow_out[k] = xr * xr + xi * xi;
    }
}

/* Raw PLP cepstra of the window in p->buf. */
static void analyse(const plp_t *p, double c[PLP_NCEPS])
{
    double x[FFT_N];
    for (int n = 0; n < PLP_WINDOW; n++)
        x[n] = p->buf[n] * p->hamming[n];
    memset(x + PLP_WINDOW, 0, sizeof(double) * (FFT_N - PLP_WINDOW));
    double P[NBINS];
    power_spectrum(p, x, P);

    /* Critical-band integration (Hermansky 1990), with the silence floor added to every
     * bin so that each band, and hence r0 and the prediction error, is strictly positive. */
    /* The 0 Bark and Nyquist samples are unreliable (the masking curve is cut off there, and
     * E(0) = 0): Hermansky replaces them by their neighbours, so they are not computed. */
    double phi[NBANDS];
    for (int i = 1; i < NBANDS - 1; i++) {
        const band_t *b = &p->band[i];
        const double *w = p->weights + b->off;
        const double *pk = P + b->lo;
        double acc = 0.0, wsum = 0.0;
        for (int j = 0; j < b->n; j++) {
            acc += w[j] * pk[j];
            wsum += w[j];
        }
        acc += wsum * PLP_POWER_FLOOR;
        /* Equal-loudness pre-emphasis, then cube-root intensity-loudness compression. */
        phi[i] = pow(p->loudness[i] * acc, LOUDNESS_EXP);
    }
    phi[0] = phi[1];
    phi[NBANDS - 1] = phi[NBANDS - 2];

    double r[PLP_ORDER + 1];
    for (int m = 0; m <= PLP_ORDER; m++) {
        double acc = 0.0;
        for (int i = 0; i < NBANDS; i++)
            acc += p->idft[m][i] * phi[i];
        r[m] = acc;
    }

    /* Levinson-Durbin for A(z) = 1 + sum a_j z^-j. The floor makes r positive definite, but a
     * reflection coefficient reaching |k| >= 1 through rounding would make the model unstable
     * and the log gain undefined: the recursion then stops at the order reached. */
    double a[PLP_ORDER + 1] = {1.0}, t[PLP_ORDER + 1];
    double e = r[0];
    for (int i = 1; i <= PLP_ORDER; i++) {
        double acc = r[i];
        for (int j = 1; j < i; j++)
            acc += a[j] * r[i - j];
        double k = -acc / e;
        if (!(fabs(k) < 1.0))
            break;
        for (int j = 1; j < i; j++)
            t[j] = a[j] + k * a[i - j];
        for (int j = 1; j < i; j++)
            a[j] = t[j];
        a[i] = k;
        e *= 1.0 - k * k;
    }

    /* Cepstrum of the all-pole model: c0 = ln G^2 = ln e; c_n of ln(1 / A(z)) by the standard
     * recursion c_n = -a_n - sum_{k=1}^{n-1} (k / n) c_k a_{n-k}. No liftering. */
    c[0] = log(e);
    for (int n = 1; n <= PLP_ORDER; n++) {
        double acc = -a[n];
        for (int k = 1; k < n; k++)
            acc -= (double)k / n * c[k] * a[n - k];
        c[n] = acc;
    }
}

/* Causal rolling mean-variance normalisation: raw c in, normalised out (in place). */
static void normalise(plp_t *p, double c[PLP_NCEPS])
{
    const int W = p->norm_window;
    double *slot = p->ring + (size_t)p->ring_pos * PLP_NCEPS;
    if (p->ring_count == W) {
        for (int j = 0; j < PLP_NCEPS; j++) {
            p->sum[j] -= slot[j];
            p->sumsq[j] -= slot[j] * slot[j];
        }
    } else {
        p->ring_count++;
    }
    for (int j = 0; j < PLP_NCEPS; j++) {
        slot[j] = c[j];
        p->sum[j] += c[j];
        p->sumsq[j] += c[j] * c[j];
    }
    p->ring_pos = p->ring_pos + 1 == W ? 0 : p->ring_pos + 1;
    /* Adding and subtracting leaves rounding residue that would drift over hours: re-sum the
     * ring exactly once per window length (cheap, and as deterministic as the rest). */
    if (++p->since_resum >= W) {
        p->since_resum = 0;
        memset(p->sum, 0, sizeof p->sum);
        memset(p->sumsq, 0, sizeof p->sumsq);
        for (int f = 0; f < p->ring_count; f++) {
            const double *v = p->ring + (size_t)f * PLP_NCEPS;
            for (int j = 0; j < PLP_NCEPS; j++) {
                p->sum[j] += v[j];
                p->sumsq[j] += v[j] * v[j];
            }
        }
    }
    double n = p->ring_count;
    /* Warm start (plp.h): a prior worth w frames, fading out as the window fills. */
    double w = p->ring_count < W ? p->warmup * (double)(W - p->ring_count) / W : 0;
    double inv_n = 1.0 / (n + w);
    if (c[0] < p->c0_floor)
        p->c0_floor = c[0];
    double c0_mu0 = p->sum[0] / n;
    double lift = p->c0_offset * (1.0 - n / PLP_C0_FLOOR_FADE);
    if (lift > 0 && p->c0_floor + lift > c0_mu0)
        c0_mu0 = p->c0_floor + lift;
    for (int j = 0; j < PLP_NCEPS; j++) {
        double mu0 = j == 0 ? c0_mu0 : plp_prior_mean[j];
        double mean = (p->sum[j] + w * mu0) * inv_n;
        double var = (p->sumsq[j] + w * (plp_prior_var[j] + mu0 * mu0)) * inv_n - mean * mean;
        if (!(var >= PLP_VAR_FLOOR))
            var = PLP_VAR_FLOOR;
        c[j] = (c[j] - mean) / sqrt(var);
    }
}

static void complete_window(plp_t *p)
{
    double c[PLP_NCEPS];
    analyse(p, c);
    if (p->norm_window)
        normalise(p, c);
    p->out.index = p->next_index++;
    p->out.normalised = p->norm_window ? 1 : 0;
    for (int j = 0; j < PLP_NCEPS; j++)
        p->out.coeffs[j] = (float)c[j];
    p->pending = 1;
    /* Slide by one hop: the next window shares the last 240 samples. */
    memmove(p->buf, p->buf + PLP_HOP, sizeof(double) * (PLP_WINDOW - PLP_HOP));
    p->have = PLP_WINDOW - PLP_HOP;
}

int plp_push(plp_t *p, const float *x, size_t n, size_t *consumed)
{
    if (!consumed)
        return PLP_EINVAL;
    *consumed = 0;
    if (!p || (!x && n))
        return PLP_EINVAL;
    size_t i = 0;
    int rc = PLP_OK;
    while (i < n && !p->pending) {
        size_t room = (size_t)(PLP_WINDOW - p->have);
        size_t take = n - i < room ? n - i : room;
        double prev = p->prev_x;
        double *dst = p->buf + p->have;
        size_t j = 0;
        for (; j < take; j++) {
            double v = x[i + j];
            if (!isfinite(v)) {
                rc = PLP_ENONFINITE;
                break;
            }
            dst[j] = v - PREEMPH * prev;
            prev = v;
        }
        p->prev_x = prev;
        p->have += (int)j;
        p->samples += j;
        i += j;
        if (rc)
            break;
        if (p->have == PLP_WINDOW)
            complete_window(p);
    }
    *consumed = i;
    return rc;
}

int plp_pull(plp_t *p, plp_frame_t *out)
{
    if (!p || !out || !p->pending)
        return 0;
    *out = p->out;
    p->pending = 0;
    return 1;
}
