"""Shared by the colour-only front decisions (colour-front13.sh, colour-front14.sh; not a
benchmark itself): the per-take JSON lines and test_fit rows colour_front.bash left in a work
directory, pooled over takes (frame-weighted)."""
import functools
import json


# (read once each: pooled() asks for the same take's figures once per key; callers only read)
@functools.lru_cache(maxsize=None)
def take(W, t, v):
    return json.load(open('%s/%s-%s.json' % (W, t, v)))


@functools.lru_cache(maxsize=None)
def clear_rows(W, t, v):
    """test_fit --frames rows of the tracked frames outside the occluder's windows."""
    lines = open('%s/%s-%s.pf' % (W, t, v)).read().splitlines()
    rows = [list(map(float, l.split())) for l in lines[1:] if l.strip()]
    return [r for r in rows if r[1] > 0 and r[2] == 0]


def pooled(W, takes, v, measured=False):
    out = {}
    n = s = 0; cor = cvc = 0.0; na = sa = 0
    for t in takes:
        j = take(W, t, v)
        clear = clear_rows(W, t, v)
        n += len(clear); s += sum(r[4] for r in clear); cor += len(clear) * j['cor_clear']
        cvc += len(clear) * j['c_visual_clear']
        if j['auc_covered'] is not None:
            na += len(clear); sa += len(clear) * j['auc_covered']
    out['fit_clear_avd_cm'] = s / n  # test_fit's clear frames (fit-heldout.sh's figures)
    out['fit_clear_cor'] = cor / n
    out['auc_window_mean'] = sa / na if na else float('nan')
    if measured:  # fit_summary.py's figures against test_fit --mouth-hidden
        out['c_visual_clear'] = cvc / n
        tr = sum(take(W, t, v)['tracked'] for t in takes)
        out['brier_measured'] = sum(take(W, t, v)['tracked'] * take(W, t, v)['brier_measured'] for t in takes) / tr
        out['auc_mouth_hidden_min'] = min(take(W, t, v)['auc_mouth_hidden'] if take(W, t, v)['auc_mouth_hidden'] is not None
                                          else float('nan') for t in takes)
    for m in ('fused', 'visual'):
        for seg in ('all', 'clear', 'occluded'):
            k = sum(take(W, t, v)['%s_%s_frames' % (m, seg)] for t in takes)
            a = sum(take(W, t, v)['%s_%s_frames' % (m, seg)] * (take(W, t, v)['%s_%s_avd_cm' % (m, seg)] or 0) for t in takes)
            out['%s_%s_avd_cm' % (m, seg)] = a / k if k else float('nan')
    return out
