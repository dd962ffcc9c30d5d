#!/usr/bin/python3
"""Independent NumPy reference for lib/plp (Hermansky 1990 PLP, no normalisation).

Writes tests/data/plp_ref_NAME.txt for a few deterministic 16 kHz signals: the float32 input
samples and the reference cepstra c0..c12 of every complete 25 ms window (10 ms hop), which
tests/unit/test_plp.c compares with the C extractor.

Same definitions as lib/plp/plp.h (they are the spec), different arithmetic where it can be:
numpy's rfft instead of the C radix-2 FFT, a filterbank matrix product, numpy's irfft for the
autocorrelation, a dense Toeplitz solve instead of Levinson-Durbin, and the cepstrum from a
long FFT of ln|1/A| instead of the LPC recursion.

Run with Debian's python3 (it has numpy):  /usr/bin/python3 tests/ref/plp_ref.py
"""
import os
import sys

import numpy as np

FS = 16000
WIN = 400
HOP = 160
NFFT = 512
NBANDS = 21
ORDER = 12
POWER_FLOOR = 1e-12
DURATION_S = 0.4


def bark(f):
    return 6.0 * np.arcsinh(f / 600.0)


def masking(dz):
    """Hermansky's critical-band masking curve Psi."""
    dz = np.asarray(dz, dtype=np.float64)
    out = np.zeros_like(dz)
    lo = (dz >= -1.3) & (dz < -0.5)
    mid = (dz >= -0.5) & (dz <= 0.5)
    hi = (dz > 0.5) & (dz <= 2.5)
    out[lo] = 10.0 ** (2.5 * (dz[lo] + 0.5))
    out[mid] = 1.0
    out[hi] = 10.0 ** (-(dz[hi] - 0.5))
    return out


def equal_loudness(f):
    """Hermansky equal-loudness curve with the >5 kHz term, normalised to 1 at low frequency."""
    w2 = (2 * np.pi * f) ** 2
    return ((w2 + 56.8e6) * w2 ** 2 / ((w2 + 6.3e6) ** 2 * (w2 + 0.38e9))
            * 9.58e26 / (w2 ** 3 + 9.58e26))


def plp(x):
    """x: float32 samples. Returns (n_frames, 13) float64 cepstra."""
    x = x.astype(np.float64)
    y = x - 0.97 * np.concatenate(([0.0], x[:-1]))
    n_frames = 0 if len(y) < WIN else 1 + (len(y) - WIN) // HOP
    win = np.hamming(WIN)
    centres = np.linspace(0.0, bark(FS / 2.0), NBANDS)
    bins = bark(np.arange(NFFT // 2 + 1) * FS / NFFT)
    fbank = masking(centres[:, None] - bins[None, :])          # (21, 257)
    eql = equal_loudness(600.0 * np.sinh(centres / 6.0))
    out = np.zeros((n_frames, ORDER + 1))
    for k in range(n_frames):
        seg = y[k * HOP:k * HOP + WIN] * win
        power = np.abs(np.fft.rfft(seg, NFFT)) ** 2 + POWER_FLOOR
        phi = (eql * (fbank @ power)) ** 0.33
        phi[0], phi[-1] = phi[1], phi[-2]
        r = np.fft.irfft(phi, n=2 * (NBANDS - 1))[:ORDER + 1]
        toeplitz = r[np.abs(np.subtract.outer(np.arange(ORDER), np.arange(ORDER)))]
        a = np.linalg.solve(toeplitz, -r[1:])
        gain = r[0] + a @ r[1:]
        # ln(1/A(z)) = sum_n c_n z^-n; its real part -ln|A| has real cepstrum c_n / 2.
        big = 8192
        spec = np.fft.rfft(np.concatenate(([1.0], a)), big)
        ceps = np.fft.irfft(-np.log(np.abs(spec)), big)
        out[k, 0] = np.log(gain)
        out[k, 1:] = 2.0 * ceps[1:ORDER + 1]
    return out


def signals():
    n = int(DURATION_S * FS)
    t = np.arange(n) / FS
    sigs = {}
    # Linear sine sweep 100 Hz -> 7 kHz.
    f0, f1 = 100.0, 7000.0
    sigs["sweep"] = 0.5 * np.sin(2 * np.pi * (f0 * t + (f1 - f0) * t ** 2 / (2 * DURATION_S)))
    # Vowel-like: 120 Hz harmonics shaped by /a/-like formant resonances, fixed phases.
    formants = [(700.0, 130.0), (1220.0, 70.0), (2600.0, 160.0)]
    v = np.zeros(n)
    for h in range(1, int(7500 / 120) + 1):
        fh = 120.0 * h
        amp = sum(1.0 / (1.0 + ((fh - fc) / bw) ** 2) for fc, bw in formants) / h ** 0.5
        v += amp * np.sin(2 * np.pi * fh * t + 0.7 * h * h)
    sigs["vowel"] = 0.6 * v / np.max(np.abs(v))
    # White noise, fixed seed.
    sigs["noise"] = 0.1 * np.random.default_rng(20150101).standard_normal(n)
    return {k: s.astype(np.float32) for k, s in sigs.items()}


def main():
    outdir = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data")
    for name, x in signals().items():
        ceps = plp(x)
        assert np.all(np.isfinite(ceps))
        path = os.path.join(outdir, "plp_ref_%s.txt" % name)
        with open(path, "w") as f:
            f.write("# PLP reference (no normalisation) for signal '%s', written by "
                    "tests/ref/plp_ref.py; regenerate, do not edit.\n" % name)
            f.write("samples %d\n" % len(x))
            for v in x:
                f.write(np.format_float_scientific(v, unique=True, trim="-") + "\n")
            f.write("frames %d %d\n" % ceps.shape)
            for row in ceps:
                f.write(" ".join("%.17g" % v for v in row) + "\n")
        print("wrote %s (%d samples, %d frames)" % (os.path.normpath(path), len(x), len(ceps)),
              file=sys.stderr)


if __name__ == "__main__":
    main()
