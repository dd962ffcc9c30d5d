#include "augment.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "audio/resample.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- FFT: in-place iterative radix-2 on interleaved complex doubles, n a power of 2. ---- */
static void fft(double *re, double *im, size_t n, int inverse)
{
    for (size_t i = 1, j = 0; i < n; i++) {
        size_t bit = n >> 1;
        for (; j & bit; bit >>= 1)
            j ^= bit;
        j ^= bit;
        if (i < j) {
            double t = re[i];
            re[i] = re[j];
            re[j] = t;
            t = im[i];
            im[i] = im[j];
            im[j] = t;
        }
    }
    for (size_t len = 2; len <= n; len <<= 1) {
        double ang = (inverse ? 2 : -2) * M_PI / (double)len;
        double wr = cos(ang), wi = sin(ang);
        for (size_t i = 0; i < n; i += len) {
            double cr = 1, ci = 0;
            for (size_t k = 0; k < len / 2; k++) {
                size_t a = i + k, b = a + len / 2;
                double xr = re[b] * cr - im[b] * ci, xi = re[b] * ci + im[b] * cr;
                re[b] = re[a] - xr;
                im[b] = im[a] - xi;
                re[a] += xr;
                im[a] += xi;
                double t = cr * wr - ci * wi;
                ci = cr * wi + ci * wr;
                cr = t;
            }
        }
    }
    if (inverse)
        for (size_t i = 0; i < n; i++) {
            re[i] /= (double)n;
            im[i] /= (double)n;
        }
}

static size_t pow2_at_least(size_t n)
{
    size_t p = 1;
    while (p < n)
        p <<= 1;
    return p;
}

/* Resample by in_rate -> out_rate (only their ratio matters): audio_resample's one soxr
 * one-shot, its errors mapped onto this module's two codes. */
static int resample(const float *x, size_t n, double in_rate, double out_rate, float **y,
                    size_t *ny)
{
    char err[256];
    int rc = audio_resample(x, n, in_rate, out_rate, y, ny, err, sizeof err);
    return rc == AVF_EARG ? AUGMENT_EINVAL : rc ? AUGMENT_ENOMEM : 0;
}

int augment_speed(const float *x, size_t n, double factor, float **y, size_t *ny)
{
    if (!(factor >= 0.25 && factor <= 4) || n == 0)
        return AUGMENT_EINVAL;
    return resample(x, n, 16000.0 * factor, 16000.0, y, ny);
}

/* ---- WSOLA ---- */
int augment_time_stretch(const float *x, size_t n, int rate, float *y, size_t n_out)
{
    if (n == 0 || n_out == 0 || rate <= 0)
        return AUGMENT_EINVAL;
    double ratio = (double)n / (double)n_out;
    if (!(ratio >= 0.25 && ratio <= 4))
        return AUGMENT_EINVAL;
    size_t w = pow2_at_least((size_t)(0.032 * rate)); /* 512 at 16 kHz */
    size_t hs = w / 2;
    long tol = (long)(0.008 * rate);
    double *win = malloc(w * sizeof *win);
    double *acc = calloc(n_out + w, sizeof *acc), *norm = calloc(n_out + w, sizeof *norm);
    if (!win || !acc || !norm) {
        free(win);
        free(acc);
        free(norm);
        return AUGMENT_ENOMEM;
    }
    for (size_t i = 0; i < w; i++)
        win[i] = 0.5 - 0.5 * cos(2 * M_PI * (double)i / (double)w); /* periodic Hann */
    /* input sample at index i, zero outside [0, n) */
#define XS(i) ((i) >= 0 && (i) < (long)n ? (double)x[(i)] : 0.0)
    long prev = 0; /* input start of the previous segment */
    for (size_t k = 0; k * hs < n_out; k++) {
        long nominal = (long)llround((double)(k * hs) * ratio);
        long best = nominal;
        if (k > 0) {
            /* the natural continuation of the last segment is what the new one should match */
            long target = prev + (long)hs;
            double best_c = -INFINITY;
            for (long d = -tol; d <= tol; d++) {
                long c0 = nominal + d;
                if (c0 < 0 || c0 >= (long)n)
                    continue;
                double c = 0, e = 1e-12;
                for (size_t i = 0; i < hs; i++) {
                    double a = XS(c0 + (long)i), b = XS(target + (long)i);
                    c += a * b;
                    e += a * a;
                }
                c /= sqrt(e);
                if (c > best_c) {
                    best_c = c;
                    best = c0;
                }
            }
        }
        for (size_t i = 0; i < w; i++) {
            acc[k * hs + i] += win[i] * XS(best + (long)i);
            norm[k * hs + i] += win[i];
        }
        prev = best;
    }
#undef XS
    for (size_t i = 0; i < n_out; i++)
        y[i] = (float)(norm[i] > 1e-3 ? acc[i] / norm[i] : acc[i]);
    free(win);
    free(acc);
    free(norm);
    return 0;
}

int augment_pitch(float *x, size_t n, int rate, double semitones)
{
    if (!(semitones >= -12 && semitones <= 12) || n == 0 || rate <= 0)
        return AUGMENT_EINVAL;
    if (semitones == 0)
        return 0;
    double r = pow(2.0, semitones / 12.0);
    float *y;
    size_t ny;
    int rc = resample(x, n, (double)rate * r, (double)rate, &y, &ny);
    if (rc)
        return rc;
    if (ny == 0) {
        free(y);
        return AUGMENT_EINVAL;
    }
    rc = augment_time_stretch(y, ny, rate, x, n);
    free(y);
    return rc;
}

/* ---- VTLP: envelope warp in the STFT domain ---- */
#define LPC_MAX 48
int augment_vtlp(float *x, size_t n, int rate, double alpha)
{
    if (!(alpha >= 0.7 && alpha <= 1.4) || n == 0 || rate <= 0)
        return AUGMENT_EINVAL;
    if (alpha == 1)
        return 0;
    size_t N = pow2_at_least((size_t)(0.032 * rate)), hop = N / 4, half = N / 2;
    size_t order = 2 + (size_t)rate / 1000; /* two poles per kHz: one per formant */
    if (order > LPC_MAX)
        order = LPC_MAX;
    double *win = malloc(N * sizeof *win), *re = malloc(N * sizeof *re),
           *im = malloc(N * sizeof *im), *cr = malloc(N * sizeof *cr),
           *ci = malloc(N * sizeof *ci), *env = malloc((half + 1) * sizeof *env),
           *src = malloc((half + 1) * sizeof *src), *frame = malloc(N * sizeof *frame);
    size_t total = n + 2 * N;
    double *acc = calloc(total, sizeof *acc), *norm = calloc(total, sizeof *norm);
    int rc = 0;
    if (!win || !re || !im || !cr || !ci || !env || !src || !frame || !acc || !norm) {
        rc = AUGMENT_ENOMEM;
        goto done;
    }
    for (size_t i = 0; i < N; i++)
        win[i] = 0.5 - 0.5 * cos(2 * M_PI * (double)i / (double)N);
    /* source bin for each output bin: the piecewise-linear warp, inverted */
    double knee = 0.8 * (alpha < 1 ? alpha : 1) * (double)half; /* in output bins */
    for (size_t k = 0; k <= half; k++) {
        double f = (double)k;
        double g = f <= knee ? f / alpha
                             : knee / alpha + (f - knee) * ((double)half - knee / alpha) /
                                                  ((double)half - knee);
        src[k] = g < 0 ? 0 : g > (double)half ? (double)half : g;
    }
    /* frames start at -N so every sample is covered by 4 windows */
    for (long start = -(long)N; start < (long)n; start += (long)hop) {
        double energy = 0;
        for (size_t i = 0; i < N; i++) {
            long j = start + (long)i;
            re[i] = frame[i] = (j >= 0 && j < (long)n ? x[j] : 0.0) * win[i];
            im[i] = 0;
            energy += re[i] * re[i];
        }
        if (energy > 1e-20) {
            fft(re, im, N, 0);
            /* LPC envelope of the frame: autocorrelation, Levinson-Durbin, -log|A| */
            double rr[LPC_MAX + 1], a[LPC_MAX + 1], tmp[LPC_MAX + 1];
            for (size_t l = 0; l <= order; l++) {
                rr[l] = 0;
                for (size_t i = 0; i + l < N; i++)
                    rr[l] += frame[i] * frame[i + l];
            }
            rr[0] *= 1 + 1e-9; /* white-noise floor keeps the recursion stable */
            rr[0] += 1e-20;
            for (size_t i = 0; i <= order; i++)
                a[i] = 0;
            a[0] = 1;
            double err = rr[0];
            for (size_t i = 1; i <= order && err > 0; i++) {
                double acc = rr[i];
                for (size_t j = 1; j < i; j++)
                    acc += a[j] * rr[i - j];
                double k = -acc / err;
                for (size_t j = 0; j <= i; j++)
                    tmp[j] = a[j];
                for (size_t j = 1; j < i; j++)
                    a[j] = tmp[j] + k * tmp[i - j];
                a[i] = k;
                err *= 1 - k * k;
            }
            for (size_t q = 0; q < N; q++) {
                cr[q] = q <= order ? a[q] : 0;
                ci[q] = 0;
            }
            fft(cr, ci, N, 0);
            for (size_t k = 0; k <= half; k++)
                env[k] = -0.5 * log(cr[k] * cr[k] + ci[k] * ci[k] + 1e-30);
            for (size_t k = 0; k <= half; k++) {
                size_t k0 = (size_t)src[k];
                double fr = src[k] - (double)k0;
                double e = k0 < half ? env[k0] * (1 - fr) + env[k0 + 1] * fr : env[half];
                double gain = exp(e - env[k]);
                re[k] *= gain;
                im[k] *= gain;
                if (k > 0 && k < half) { /* keep the spectrum Hermitian */
                    re[N - k] = re[k];
                    im[N - k] = -im[k];
                }
            }
            fft(re, im, N, 1);
        } else {
            for (size_t i = 0; i < N; i++)
                re[i] = 0;
        }
        for (size_t i = 0; i < N; i++) {
            long j = start + (long)i + (long)N; /* acc index shifted by N */
            acc[j] += re[i] * win[i];
            norm[j] += win[i] * win[i];
        }
    }
    for (size_t i = 0; i < n; i++) {
        double d = norm[i + N];
        x[i] = (float)(d > 1e-6 ? acc[i + N] / d : 0.0);
    }
done:
    free(win);
    free(re);
    free(im);
    free(cr);
    free(ci);
    free(env);
    free(src);
    free(frame);
    free(acc);
    free(norm);
    return rc;
}

/* ---- reverberation ---- */
/* Build the impulse response augment_reverb uses: h gets nh samples (nh >= 1). */
static void augment_reverb_ir(float *h, size_t nh, int rate, double rt60, double wet, rng_t *rng)
{
    size_t pre = (size_t)(0.005 * rate);
    double tail = 0;
    for (size_t i = 0; i < nh; i++) {
        h[i] = 0;
        if (i < pre)
            continue;
        double t = (double)(i - pre) / rate;
        /* amplitude 10^(-3 t / rt60): energy falls 60 dB in rt60 */
        h[i] = (float)(rng_normal(rng) * pow(10.0, -3.0 * t / rt60));
        tail += (double)h[i] * h[i];
    }
    double s = tail > 0 ? sqrt(wet / tail) : 0;
    for (size_t i = pre; i < nh; i++)
        h[i] = (float)(h[i] * s);
    h[0] = 1;
}

static double rms(const float *x, size_t n)
{
    double e = 0;
    for (size_t i = 0; i < n; i++)
        e += (double)x[i] * x[i];
    return n ? sqrt(e / (double)n) : 0;
}

int augment_reverb(float *x, size_t n, int rate, double rt60, double wet, rng_t *rng)
{
    if (!(rt60 >= 0.05 && rt60 <= 2) || !(wet >= 0 && wet <= 10) || n == 0 || rate <= 0)
        return AUGMENT_EINVAL;
    size_t nh = (size_t)(rt60 * rate) + (size_t)(0.005 * rate) + 1;
    size_t N = pow2_at_least(n + nh);
    float *h = malloc(nh * sizeof *h);
    double *ar = calloc(N, sizeof *ar), *ai = calloc(N, sizeof *ai), *br = calloc(N, sizeof *br),
           *bi = calloc(N, sizeof *bi);
    if (!h || !ar || !ai || !br || !bi) {
        free(h);
        free(ar);
        free(ai);
        free(br);
        free(bi);
        return AUGMENT_ENOMEM;
    }
    augment_reverb_ir(h, nh, rate, rt60, wet, rng);
    double before = rms(x, n);
    for (size_t i = 0; i < n; i++)
        ar[i] = x[i];
    for (size_t i = 0; i < nh; i++)
        br[i] = h[i];
    fft(ar, ai, N, 0);
    fft(br, bi, N, 0);
    for (size_t k = 0; k < N; k++) {
        double r = ar[k] * br[k] - ai[k] * bi[k], im = ar[k] * bi[k] + ai[k] * br[k];
        ar[k] = r;
        ai[k] = im;
    }
    fft(ar, ai, N, 1);
    for (size_t i = 0; i < n; i++)
        x[i] = (float)ar[i];
    double after = rms(x, n);
    if (after > 0 && before > 0)
        for (size_t i = 0; i < n; i++)
            x[i] = (float)(x[i] * before / after);
    free(h);
    free(ar);
    free(ai);
    free(br);
    free(bi);
    return 0;
}

/* ---- noise and gain ---- */
int augment_noise(float *x, size_t n, size_t n_ref, double snr_db, int pink, rng_t *rng)
{
    return augment_noise_ref(x, n, 0, n_ref, snr_db, pink, rng);
}

int augment_noise_ref(float *x, size_t n, size_t ref_lo, size_t ref_hi, double snr_db, int pink,
                      rng_t *rng)
{
    if (ref_hi > n || ref_lo >= ref_hi || !isfinite(snr_db))
        return AUGMENT_EINVAL;
    double p_ref = rms(x + ref_lo, ref_hi - ref_lo);
    p_ref *= p_ref;
    if (p_ref <= 0)
        return AUGMENT_EINVAL;
    double *re, *im;
    size_t N = pink ? pow2_at_least(n) : n;
    re = malloc(N * sizeof *re);
    im = pink ? calloc(N, sizeof *im) : NULL;
    if (!re || (pink && !im)) {
        free(re);
        free(im);
        return AUGMENT_ENOMEM;
    }
    for (size_t i = 0; i < N; i++)
        re[i] = rng_normal(rng);
    if (pink) {
        /* shape white noise to 1/f power: amplitude 1/sqrt(f), DC removed */
        fft(re, im, N, 0);
        re[0] = im[0] = 0;
        for (size_t k = 1; k <= N / 2; k++) {
            double g = 1.0 / sqrt((double)k);
            re[k] *= g;
            im[k] *= g;
            if (k < N / 2) {
                re[N - k] = re[k];
                im[N - k] = -im[k];
            }
        }
        fft(re, im, N, 1);
    }
    double p_noise = 0;
    for (size_t i = 0; i < n; i++)
        p_noise += re[i] * re[i];
    p_noise /= (double)n;
    double s = p_noise > 0 ? sqrt(p_ref / pow(10.0, snr_db / 10.0) / p_noise) : 0;
    for (size_t i = 0; i < n; i++)
        x[i] = (float)(x[i] + re[i] * s);
    free(re);
    free(im);
    return 0;
}

int augment_mix(float *x, size_t n, size_t ref_lo, size_t ref_hi, const float *noise, size_t nn,
                size_t offset, double snr_db)
{
    if (ref_hi > n || ref_lo >= ref_hi || !noise || nn == 0 || !isfinite(snr_db))
        return AUGMENT_EINVAL;
    double p_ref = rms(x + ref_lo, ref_hi - ref_lo);
    p_ref *= p_ref;
    if (p_ref <= 0)
        return AUGMENT_EINVAL;
    double p_noise = 0;
    for (size_t i = 0, j = offset % nn; i < n; i++, j = j + 1 == nn ? 0 : j + 1)
        p_noise += (double)noise[j] * noise[j];
    p_noise /= (double)n;
    if (p_noise <= 0)
        return AUGMENT_EINVAL;
    double g = sqrt(p_ref / pow(10.0, snr_db / 10.0) / p_noise);
    for (size_t i = 0, j = offset % nn; i < n; i++, j = j + 1 == nn ? 0 : j + 1)
        x[i] = (float)(x[i] + g * noise[j]);
    return 0;
}

void augment_gain(float *x, size_t n, double db)
{
    float g = (float)pow(10.0, db / 20.0);
    for (size_t i = 0; i < n; i++)
        x[i] *= g;
}
