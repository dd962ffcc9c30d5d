/* lib/augment: each perturbation measured on signals whose answer is known. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "augment/augment.h"
#include "check.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define RATE 16000

static float *sine(size_t n, double hz, double amp)
{
    float *x = malloc(n * sizeof *x);
    for (size_t i = 0; i < n; i++)
        x[i] = (float)(amp * sin(2 * M_PI * hz * (double)i / RATE));
    return x;
}

/* Frequency of a (near-)sinusoid from its upward zero crossings, first to last. */
static double zc_freq(const float *x, size_t n)
{
    long first = -1, last = -1, count = 0;
    for (size_t i = 1; i < n; i++)
        if (x[i - 1] < 0 && x[i] >= 0) {
            if (first < 0)
                first = (long)i;
            last = (long)i;
            count++;
        }
    return count > 1 ? (double)(count - 1) * RATE / (double)(last - first) : 0;
}

static double power(const float *x, size_t n)
{
    double e = 0;
    for (size_t i = 0; i < n; i++)
        e += (double)x[i] * x[i];
    return e / (double)n;
}

static void test_noise_snr(void)
{
    size_t n = 48000, n_ref = 32000; /* 2 s of "speech", then 1 s of gap */
    float *x = sine(n, 440, 0.3);
    memset(x + n_ref, 0, (n - n_ref) * sizeof *x);
    float *y = malloc(n * sizeof *y);
    double worst = 0;
    for (int pink = 0; pink <= 1; pink++)
        for (double snr = -5; snr <= 30; snr += 5) {
            memcpy(y, x, n * sizeof *y);
            rng_t r;
            rng_seed(&r, 42 + (uint64_t)snr);
            CHECK(augment_noise(y, n, n_ref, snr, pink, &r) == 0);
            double pn = 0, rho = 0;
            for (size_t i = 0; i < n; i++) {
                double d = (double)y[i] - x[i];
                pn += d * d;
                if (i)
                    rho += d * ((double)y[i - 1] - x[i - 1]);
            }
            rho /= pn;
            pn /= (double)n;
            double measured = 10 * log10(power(x, n_ref) / pn);
            CHECK_NEAR(measured, snr, 0.5);
            if (fabs(measured - snr) > worst)
                worst = fabs(measured - snr);
            /* pink noise is low-pass (neighbours correlated), white is not */
            if (pink)
                CHECK(rho > 0.5);
            else
                CHECK(fabs(rho) < 0.05);
        }
    printf("  noise: worst SNR error %.4f dB over -5..30 dB, white and pink\n", worst);
    rng_t r;
    rng_seed(&r, 1);
    float z[100] = {0};
    CHECK(augment_noise(z, 100, 100, 10, 0, &r) == AUGMENT_EINVAL); /* silent reference */
    free(x);
    free(y);
}

/* augment_noise_ref: the reference is the given range (a lead-in of zeros before it does not
 * count), and with ref_lo = 0 it is augment_noise exactly. augment_mix: the added signal is
 * the recorded noise, looped from the offset, at exactly the SNR over the whole signal. */
static void test_noise_ref_and_mix(void)
{
    size_t n = 24000, lead = 8000;
    float *x = sine(n, 300, 0.5), *y = malloc(n * sizeof *y), *z = malloc(n * sizeof *z);
    memset(x, 0, lead * sizeof *x);
    memcpy(y, x, n * sizeof *y);
    rng_t r;
    rng_seed(&r, 9);
    CHECK(augment_noise_ref(y, n, lead, n, 10, 0, &r) == 0);
    double pn = 0;
    for (size_t i = 0; i < n; i++)
        pn += ((double)y[i] - x[i]) * ((double)y[i] - x[i]);
    pn /= (double)n;
    CHECK_NEAR(10 * log10(power(x + lead, n - lead) / pn), 10, 1e-6);
    memcpy(y, x + lead, (n - lead) * sizeof *y);
    memcpy(z, x + lead, (n - lead) * sizeof *z);
    rng_t a, b;
    rng_seed(&a, 3);
    rng_seed(&b, 3);
    CHECK(augment_noise(y, n - lead, n - lead, 5, 1, &a) == 0);
    CHECK(augment_noise_ref(z, n - lead, 0, n - lead, 5, 1, &b) == 0);
    CHECK(memcmp(y, z, (n - lead) * sizeof *y) == 0);
    CHECK(augment_noise_ref(y, n, 10, 10, 5, 0, &a) == AUGMENT_EINVAL); /* empty range */
    CHECK(augment_noise_ref(x, n, 0, lead, 5, 0, &a) == AUGMENT_EINVAL); /* silent reference */

    /* A 7-sample noise pattern looped from offset 3. */
    const float pat[7] = {1, -2, 3, 0.5f, -1, 2, -0.25f};
    memcpy(y, x, n * sizeof *y);
    CHECK(augment_mix(y, n, lead, n, pat, 7, 3 + 7 * 100, 20) == 0);
    double ratio = ((double)y[0] - x[0]) / pat[3];
    double pp = 0;
    int ok = 1;
    for (size_t i = 0; i < n; i++) {
        double d = (double)y[i] - x[i];
        ok &= fabs(d - ratio * pat[(i + 3) % 7]) < 1e-5;
        pp += d * d;
    }
    CHECK(ok);
    CHECK_NEAR(10 * log10(power(x + lead, n - lead) / (pp / (double)n)), 20, 1e-4);
    const float silent[3] = {0, 0, 0};
    CHECK(augment_mix(y, n, lead, n, silent, 3, 0, 20) == AUGMENT_EINVAL);
    CHECK(augment_mix(y, n, lead, n, NULL, 0, 0, 20) == AUGMENT_EINVAL);
    free(x);
    free(y);
    free(z);
}

static void test_gain_exact(void)
{
    size_t n = 1000;
    float *x = sine(n, 300, 0.5), *y = malloc(n * sizeof *y);
    const double db[] = {20, -20, 0, 6.0205999132796239};
    for (int k = 0; k < 4; k++) {
        memcpy(y, x, n * sizeof *y);
        augment_gain(y, n, db[k]);
        float g = (float)pow(10.0, db[k] / 20);
        for (size_t i = 0; i < n; i++)
            CHECK(y[i] == x[i] * g);
        CHECK_NEAR(10 * log10(power(y, n) / power(x, n)), db[k], 1e-4);
    }
    free(x);
    free(y);
}

static void test_speed_duration(void)
{
    size_t n = 32000;
    float *x = sine(n, 250, 0.5);
    const double f[] = {0.5, 0.8, 0.9, 1.1, 1.25, 2.0};
    for (int k = 0; k < 6; k++) {
        float *y;
        size_t ny;
        CHECK(augment_speed(x, n, f[k], &y, &ny) == 0);
        CHECK_NEAR((double)ny, (double)n / f[k], 2);
        /* like a tape played faster: frequencies scale by the factor too */
        CHECK_NEAR(zc_freq(y + 400, ny - 800), 250 * f[k], 0.5);
        free(y);
    }
    float *y;
    size_t ny;
    CHECK(augment_speed(x, n, 5, &y, &ny) == AUGMENT_EINVAL);
    free(x);
}

static void test_time_stretch_keeps_pitch(void)
{
    size_t n = 16000;
    float *x = sine(n, 200, 0.5);
    const size_t outs[] = {12000, 16000, 20000, 24000};
    for (int k = 0; k < 4; k++) {
        float *y = malloc(outs[k] * sizeof *y);
        CHECK(augment_time_stretch(x, n, RATE, y, outs[k]) == 0);
        CHECK_NEAR(zc_freq(y + 600, outs[k] - 1200), 200, 2);
        /* level kept too: a sine's power is amp^2/2 */
        CHECK_NEAR(power(y + 600, outs[k] - 1200), 0.125, 0.125 * 0.1);
        free(y);
    }
    free(x);
}

static void test_pitch_shift(void)
{
    size_t n = 16000;
    const double st[] = {12, 3, -5};
    for (int k = 0; k < 3; k++) {
        float *x = sine(n, 200, 0.5);
        CHECK(augment_pitch(x, n, RATE, st[k]) == 0);
        double want = 200 * pow(2, st[k] / 12);
        CHECK_NEAR(zc_freq(x + 600, n - 1200), want, want * 0.01);
        free(x);
    }
}

/* A vowel-like signal: a 125 Hz pulse train through one resonance at 1 kHz. */
static float *vowel(size_t n)
{
    float *x = malloc(n * sizeof *x);
    double r = exp(-M_PI * 100.0 / RATE), th = 2 * M_PI * 1000.0 / RATE;
    double a1 = 2 * r * cos(th), a2 = -r * r, y1 = 0, y2 = 0;
    for (size_t i = 0; i < n; i++) {
        double e = i % (RATE / 125) == 0 ? 1.0 : 0.0;
        double y = e + a1 * y1 + a2 * y2;
        y2 = y1;
        y1 = y;
        x[i] = (float)(0.05 * y);
    }
    return x;
}

/* Amplitude of frequency hz in x (a single DFT bin, Hann-windowed). */
static double amp_at(const float *x, size_t n, double hz)
{
    double re = 0, im = 0;
    for (size_t i = 0; i < n; i++) {
        double w = 0.5 - 0.5 * cos(2 * M_PI * (double)i / (double)n);
        re += w * x[i] * cos(2 * M_PI * hz * (double)i / RATE);
        im -= w * x[i] * sin(2 * M_PI * hz * (double)i / RATE);
    }
    return sqrt(re * re + im * im);
}

/* The strongest harmonic of 125 Hz between 250 and 3000 Hz: where the formant is. */
static double formant(const float *x, size_t n)
{
    double best = 0, f = 0;
    for (double h = 250; h <= 3000; h += 125) {
        double a = amp_at(x, n, h);
        if (a > best) {
            best = a;
            f = h;
        }
    }
    return f;
}

/* F0 from the autocorrelation peak over lags 2.5 .. 12 ms. */
static double f0(const float *x, size_t n)
{
    double best = -1;
    int lag = 0;
    for (int l = RATE / 400; l <= RATE / 80; l++) {
        double c = 0;
        for (size_t i = 0; i + (size_t)l < n; i++)
            c += (double)x[i] * x[i + (size_t)l];
        if (c > best) {
            best = c;
            lag = l;
        }
    }
    return (double)RATE / lag;
}

static void test_vtlp_moves_formant_keeps_f0(void)
{
    size_t n = 16000, a = 3000, m = 8000; /* measure the middle, away from the edges */
    float *x = vowel(n);
    CHECK_NEAR(formant(x + a, m), 1000, 1);
    CHECK_NEAR(f0(x + a, m), 125, 1);
    const double alpha[] = {1.2, 0.85};
    for (int k = 0; k < 2; k++) {
        float *y = vowel(n);
        CHECK(augment_vtlp(y, n, RATE, alpha[k]) == 0);
        double fm = formant(y + a, m), p = f0(y + a, m);
        printf("  vtlp %.2f: formant 1000 -> %.0f Hz (want %.0f), F0 125 -> %.1f Hz\n", alpha[k],
               fm, 1000 * alpha[k], p);
        CHECK_NEAR(fm, 1000 * alpha[k], 130); /* harmonics are 125 Hz apart */
        CHECK_NEAR(p, 125, 2);
        free(y);
    }
    CHECK(augment_vtlp(x, n, RATE, 2.0) == AUGMENT_EINVAL);
    free(x);
}

static void test_reverb_tail_decays(void)
{
    size_t n = RATE; /* an impulse, then 1 s of nothing: the output is the room response */
    const double rt60s[] = {0.3, 0.6};
    for (int k = 0; k < 2; k++) {
        float *x = calloc(n, sizeof *x);
        x[0] = 1;
        rng_t r;
        rng_seed(&r, 9);
        CHECK(augment_reverb(x, n, RATE, rt60s[k], 0.5, &r) == 0);
        /* energy per 20 ms window from 10 ms on, in dB; least-squares slope */
        size_t win = RATE / 50;
        double sx = 0, sy = 0, sxx = 0, sxy = 0, prev = INFINITY;
        int m = 0;
        for (size_t s = RATE / 100; s + win <= (size_t)(rt60s[k] * 0.75 * RATE); s += win) {
            double e = 10 * log10(power(x + s, win));
            double t = (double)s / RATE;
            if (m >= 2)
                CHECK(e < prev + 3); /* never louder than before, give or take the noise */
            prev = e;
            sx += t;
            sy += e;
            sxx += t * t;
            sxy += t * e;
            m++;
        }
        double slope = (m * sxy - sx * sy) / (m * sxx - sx * sx); /* dB/s */
        double rt60 = -60 / slope;
        printf("  reverb: asked RT60 %.2f s, measured %.3f s from the tail's decay\n", rt60s[k],
               rt60);
        CHECK_NEAR(rt60, rt60s[k], rt60s[k] * 0.1);
        /* the same seed gives the same room */
        float *z = calloc(n, sizeof *z);
        z[0] = 1;
        rng_seed(&r, 9);
        CHECK(augment_reverb(z, n, RATE, rt60s[k], 0.5, &r) == 0);
        CHECK(memcmp(x, z, n * sizeof *x) == 0);
        free(x);
        free(z);
    }
}

int main(void)
{
    RUN(test_noise_snr);
    RUN(test_gain_exact);
    RUN(test_speed_duration);
    RUN(test_time_stretch_keeps_pitch);
    RUN(test_noise_ref_and_mix);
    RUN(test_pitch_shift);
    RUN(test_vtlp_moves_formant_keeps_f0);
    RUN(test_reverb_tail_decays);
    CHECK_EXIT();
}
