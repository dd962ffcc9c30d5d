"""Shared by the visual-fit benchmarks (fit-heldout.sh, fit-lmoracle.sh): one JSON line of
figures from `test_fit --frames` output. Not a benchmark itself (scripts/bench runs bench.d/*.sh
only). Usage: fit_summary.py PF NAME CPU_MS COVERED(T0:T1[,T0:T1...] or -) [HIDDEN_TIMES or -]
[MOUTH_HIDDEN or -]; a non-empty $FIT_OPTS (the mlfit options the benchmark added) is recorded
as mlfit_options.
MOUTH_HIDDEN (`test_fit --mouth-hidden DIR`, issue 14, session 13): the measured occlusion
label, per frame the fraction of the true lip vertices behind something nearer than them by
2 cm (or without any depth reading around them: an occluder nearer than the sensor's range).
"covered" (a time range) and "occluded" (the recording's windows) are guesses about
where avsynth's occluder is; the windows also hold its approach and exit with the mouth fully
in view (on the n12- takes ~23 of each window's 61 frames), which the window AUC counts as
occluded whatever the fit. With the file: frames_mouth_hidden (>= half the lip vertices
hidden), their c^v and the AUC of c^v separating clear frames from them (auc_mouth_hidden);
the in-view frames inside the windows (none hidden: their count, c^v and share right, Avd <
0.25 cm), covered frames the measurement does not call hidden (covered_in_view: a wrong
covered label), and the Brier score of c^v against Eq. 2's meaning measured (right and in
view: Avd < 0.25 cm and under half the lips hidden) over all tracked frames."""
import json, os, sys
lines = open(sys.argv[1]).read().splitlines()
names = lines[0].split()[9:]
NE = len(names)
rows = [list(map(float, l.split())) for l in lines[1:] if l.strip()]
def mean(a): return sum(a) / len(a) if a else float('nan')
T, TR, OCC, CV, AVD, YAW, AVD0 = 0, 1, 2, 3, 4, 5, 7
clear = [r for r in rows if r[TR] > 0 and r[OCC] == 0]
occ = [r for r in rows if r[TR] > 0 and r[OCC] == 1]
cov_ranges = [tuple(map(float, p.split(':'))) for p in sys.argv[4].split(',')] if sys.argv[4] != '-' else []
cov = [r for r in occ if any(a <= r[T] <= b for a, b in cov_ranges)]
# hidden: frames where the RGB-D detector's depth test zeroes at least half of the 40 lip
# points (a direct measurement of the occluder over the mouth; the window also holds its
# approach and exit with the mouth in view)
hid_t = set()
if len(sys.argv) > 5 and sys.argv[5] != '-':
    hid_t = {round(float(x), 3) for x in open(sys.argv[5]).read().split()}
hid = [r for r in rows if r[TR] > 0 and round(r[T], 3) in hid_t]
# the measured label (test_fit --mouth-hidden): hidden fraction per frame time
mh = {}
if len(sys.argv) > 6 and sys.argv[6] != '-':
    for l in open(sys.argv[6]):
        if not l.startswith('#') and l.strip():
            x = l.split()
            mh[round(float(x[0]), 3)] = float(x[4])
hf = lambda r: mh.get(round(r[T], 3))
def auc(pos, neg):
    if not pos or not neg: return None
    s = sum(1 if p > n else 0.5 if p == n else 0 for p in pos for n in neg)
    return round(s / len(pos) / len(neg), 3)
def cor(rs):
    m = (len(rs[0]) - 8 - NE) // 2
    cs = []
    for k in range(m):
        a = [r[8 + NE + k] for r in rs]; b = [r[8 + NE + m + k] for r in rs]
        ma, mb = mean(a), mean(b)
        sab = sum((x - ma) * (y - mb) for x, y in zip(a, b))
        saa = sum((x - ma) ** 2 for x in a); sbb = sum((y - mb) ** 2 for y in b)
        if saa > 0 and sbb > 0: cs.append(sab / (saa * sbb) ** .5)
    return mean(cs)
tracked = [r for r in rows if r[TR] > 0]
rel = []
for k in range(10):
    b = [r for r in tracked if k / 10 <= r[CV] < (k + 1) / 10 or (k == 9 and r[CV] >= 1)]
    if b: rel.append([k / 10, len(b), round(mean([r[AVD] < .25 for r in b]), 3),
                      round(mean([r[AVD] < .25 and r[OCC] == 0 for r in b]), 3)])
lean = 0
for i, n in enumerate(names):
    if n.startswith('mouth') and n.endswith('_L') and n[:-2] + '_R' in names:
        j = names.index(n[:-2] + '_R')
        lean = max(lean, abs(mean([r[8 + i] - r[8 + j] for r in clear])))
r3 = lambda x: None if x != x else round(x, 3)
measured = {}
if mh:
    mhid = [r for r in tracked if (hf(r) or 0) >= 0.5]
    wview = [r for r in occ if hf(r) == 0]
    lab = [(r[CV], 1.0 if r[AVD] < .25 and hf(r) < 0.5 else 0.0) for r in tracked if hf(r) is not None]
    measured = {
        'frames_mouth_hidden': len(mhid), 'c_visual_mouth_hidden': r3(mean([r[CV] for r in mhid])),
        'auc_mouth_hidden': auc([r[CV] for r in clear], [r[CV] for r in mhid]),
        'avd_mouth_hidden_cm': r3(mean([r[AVD] for r in mhid])),
        'avd_neutral_face_mouth_hidden_cm': r3(mean([r[AVD0] for r in mhid])),
        'frames_window_in_view': len(wview), 'c_visual_window_in_view': r3(mean([r[CV] for r in wview])),
        'right_fraction_window_in_view': r3(mean([r[AVD] < .25 for r in wview])),
        'covered_in_view': sum(1 for r in cov if (hf(r) or 0) < 0.5),
        'hidden_outside_windows': sum(1 for r in clear if (hf(r) or 0) >= 0.5),
        'brier_measured': None if not lab else round(mean([(p - y) ** 2 for p, y in lab]), 4)}
opts = {'mlfit_options': os.environ['FIT_OPTS']} if os.environ.get('FIT_OPTS') else {}
print(json.dumps({
    'name': sys.argv[2], 'detector': 'facemark (468 points)', **opts,
    'frames': len(rows), 'tracked': len(tracked),
    'avd_clear_cm': r3(mean([r[AVD] for r in clear])), 'cor_clear': r3(cor(clear)),
    'right_fraction_clear': r3(mean([r[AVD] < .25 for r in clear])),
    'c_visual_clear': r3(mean([r[CV] for r in clear])),
    'c_visual_frontal': r3(mean([r[CV] for r in clear if abs(r[YAW]) < 15])),
    'c_visual_turned': r3(mean([r[CV] for r in clear if abs(r[YAW]) >= 15])),
    'c_visual_occluded': r3(mean([r[CV] for r in occ])), 'c_visual_covered': r3(mean([r[CV] for r in cov])),
    'auc_occluded': auc([r[CV] for r in clear], [r[CV] for r in occ]),
    'auc_covered': auc([r[CV] for r in clear], [r[CV] for r in cov]),
    'frames_hidden': len(hid), 'c_visual_hidden': r3(mean([r[CV] for r in hid])),
    'auc_hidden': auc([r[CV] for r in clear], [r[CV] for r in hid]),
    'avd_hidden_cm': r3(mean([r[AVD] for r in hid])),
    'avd_neutral_face_hidden_cm': r3(mean([r[AVD0] for r in hid])),
    'avd_occluded_cm': r3(mean([r[AVD] for r in occ])), 'avd_covered_cm': r3(mean([r[AVD] for r in cov])),
    'avd_neutral_face_covered_cm': r3(mean([r[AVD0] for r in cov])),
    **measured,
    'max_left_right_lean': r3(lean),
    'reliability_avd_below_0.25cm_and_clear': rel,
    'mlfit_fit_cpu_ms_per_frame': float(sys.argv[3])}))
