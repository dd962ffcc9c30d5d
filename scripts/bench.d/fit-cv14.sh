#!/usr/bin/env bash
# RGB-D c^v trained on the measured occlusion label (issue 14's c^v AUC target; session 13,
# helper), decided on takes rendered after this rule was committed.
#
# Why (diagnosis on the six spent n12- takes, RGB-D `facemark --refine-lips | mlfit`, and
# test_fit --mouth-hidden, which measures per frame the share of the true lip vertices behind
# something 2 cm nearer than them): the failing figure, "AUC clear vs covered 0.85-0.96 per
# take", was measured with the whole occlusion window as "covered" (fit-refine12.sh passes
# the window as fit_summary.py's covered range). On the window's middle (u 0.3-0.7, where
# avsynth holds the occluder over the mouth) and on the frames measured hidden (>= half the
# lips) the AUC is already 1.000 on all six takes, every middle frame is measured hidden and no
# frame outside a window is. The window also holds ~23 frames (of 61) with the mouth wholly in
# view: ~11 on the way in (c^v 0.79-0.88, right on 18-100 % of them: the window AUC's
# misses) and ~12 on the way out (c^v 0.15-0.21 although 92-100 % of them are right: the
# recovery cue, which data/fit-cv.txt learned from a label calling every window frame wrong).
# Hypothesis: trained on the measured label (right = Avd < 0.25 cm on a frame with under half
# the lips hidden; scripts/train-cv CV_LABEL=measured), c^v follows Eq. 2's meaning (the
# probability that the mouth fit is right) better on all frames, the exit frames included,
# while still separating the hidden mouth.
#
# Candidate: mlfit --cv-model-lips data/fit-cv-lips-rgbd14.txt (point set 2's c^v: its RGB-D
# section trained by `FACEMARK_OPTS=--refine-lips CV_LABEL=measured CV_MODES=rgbd
# scripts/train-cv` on the 12 tuning renders only; its colour section data/fit-cv.txt's
# verbatim, so colour-only c^v cannot change). Base: mlfit's defaults then (set 2 fell back to
# data/fit-cv.txt; the script now passes --cv-model-lips data/fit-cv.txt for the base, the
# same fit, since the adopted candidate is the default). Per take, RGB-D as rendered: `kinect-grab --replay DIR | facemark
# --refine-lips | mlfit [--cv-model-lips FILE] --stats`, scored by test_fit --frames and
# fit_summary.py with the measured label (test_fit --mouth-hidden). Colour-only: the H.264
# take.mp4 through facemark --refine-lips and mlfit --no-depth with and without the candidate,
# compared byte for byte (plain facemark, point set 1, never reads the lips model).
# The measurement also found an occluder the depth test cannot see: tuning render train-2's
# box at 55 cm sits nearer than the sensor's range, so its windows read as holes, not as
# something in front (facemark's depth test zeroes no lip point there and mlfit's mouth-seen
# and front cues stay clear); Eq. 2 still counts a lip vertex without a reading as a miss, so
# c^v is 0.00 under it. test_fit --mouth-hidden counts a lip vertex with no reading in the
# 5 x 5 pixels around it as hidden (this rule's first version, 2d7fa0e, did not: it was
# revised and the candidate retrained before any n13c- take was rendered; the run was stopped
# while building).
# CHOSEN (tuning renders and spent takes only, before any n13c- take was rendered): the
# model trained on the 12 tuning renders (4298 RGB-D frames, 0.807 right and in view); on the
# six spent n12- takes, base -> candidate: Brier 0.122/0.050/0.098/0.074/0.061/0.057 ->
# 0.102/0.019/0.066/0.045/0.043/0.026 (n12-rp 029 acathy gcathy b-gcathy awb; pooled 0.074 ->
# 0.047), clear c^v 0.82-0.88 -> 0.91-0.94 (clear frames right 0.90-0.98), measured-hidden
# and covered AUC 1.000 -> 1.000, hidden c^v 0.000 -> 0.002-0.012, in-view window frames' c^v
# 0.46-0.54 -> 0.91-0.94 (right 0.59-1.00), whole-window AUC 0.85-0.96 -> 0.71-0.83, clear
# Avd within 0.0004 cm, hidden-frame Avd 0.290 -> 0.288, colour-only FIT identical on all six.
# The same cues trained on the window label (refined-lips fits) keep the recovery weight (6.1)
# that pulls the exit frames down; the measured label takes it to 0.07.
# THE RULE (fixed before the n13c- takes existed): the candidate becomes point set 2's default
# c^v (data/fit-cv-lips.txt, which mlfit --cv-model-lips reads by default) only if, on the four
# n13c- takes (n13c-scof n13c-wmdm n13c-029f n13c-rpf), RGB-D:
#   1. separation kept: every take's AUC of c^v, clear frames (outside the windows) against the
#      frames measured hidden (auc_mouth_hidden), and against the windows' middles
#      (auc_covered), at least 0.97 (issue 14's target) and at most 0.005 below the base's;
#   2. calibration better: the pooled (frame-weighted) Brier score of c^v against the measured
#      label (right and in view) over all tracked frames lower than the base's, and no take's
#      more than 0.005 higher;
#   3. issue 14's c^v targets on every take: clear c^v >= 0.7, c^v over the measured hidden
#      frames <= 0.3;
#   4. the fit not moved (c^v decides the last confident expression a hold keeps): every take's
#      clear mouth Avd within 0.002 cm of the base's, the pooled Avd over the measured hidden
#      frames at most 0.01 cm higher;
#   5. colour-only FIT byte-identical on every take.
# RESULT (2026-12-17 13:47, the programs at 1257e7b from an exported tree, load ~5.2 on 2
# cores; four n13c- takes, RGB-D): ADOPTED (every criterion): data/fit-cv-lips.txt (the
# candidate's weights) is point set 2's default c^v. Base -> candidate, n13c-scof / wmdm /
# 029f / rpf: Brier (measured label) 0.068/0.058/0.057/0.069 -> 0.051/0.037/0.025/0.038
# (pooled 0.063 -> 0.038); AUC clear vs measured hidden and vs the windows' middles 1.000 ->
# 1.000 on all four; clear c^v 0.837/0.873/0.866/0.889 -> 0.931/0.925/0.927/0.939 (clear
# frames right 0.958/0.963/0.975/0.954); c^v on measured-hidden frames 0.000 -> 0.006/0.008/
# 0.007/0.006; clear Avd unchanged (0.133/0.120/0.117/0.141 cm, within 0.0001); hidden-frame
# Avd pooled 0.303 -> 0.299; colour-only FIT identical on all four. Reported: whole-window AUC
# 0.951/0.916/0.856/0.942 -> 0.832/0.772/0.742/0.837 and the mean c^v over the whole window
# 0.17-0.21 -> 0.36-0.41 (above the 0.3 that figure was held to: the window's 21-24 in-view
# frames, 77-100 % right, now get c^v 0.92-0.94 instead of 0.46-0.53); mlfit 1.87-2.01 ->
# 1.91-1.99 ms a frame. Fused RGB-D (lipregress --tuned, aveval; not part of the rule), all
# frames 0.1219/0.1361/0.1422/0.1370 -> 0.1171/0.1326/0.1349/0.1359 cm, the occluded segment
# 0.214/0.285/0.281/0.224 -> 0.180/0.263/0.243/0.214, clear within +0.0003.
# Reported, not deciding: the whole-window AUC (the old figure; the candidate is expected to
# lower it, since the exit frames, mouth in view and fit right, get their c^v back), c^v and
# the share right on the windows' in-view frames, mlfit's CPU ms a frame (issue 14: <= 2.5).
# Lines: fit-cv14-take (take, variant), fit-cv14-colour (take, identical), fit-cv14-decision.
# Environment: TAKES (default the four n13c- takes; the decision line only for that set; the
# spent n12- takes are at build/fusion12/takes), CV14_CAND (the candidate model file),
# CV14_WORK (build/bench/cv14), BIN, TAKE_BIN, BUILD. Needs the MediaPipe models. About 2
# minutes a take after the takes exist (each take's render: 1-2 min).
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
BD=${BUILD:-build}
. scripts/bench.d/needs.bash
needs_models fit-cv14 || exit 0
needs_test_fit
W=${CV14_WORK:-build/bench/cv14}
cand=${CV14_CAND:-data/fit-cv-lips-rgbd14.txt}
[ -s "$cand" ] || { echo "{\"name\":\"fit-cv14\",\"skipped\":\"no candidate model $cand\"}"; exit 0; }
mkdir -p "$W"
deciding="n13c-scof n13c-wmdm n13c-029f n13c-rpf"
read -r -a takes <<<"${TAKES:-$deciding}"
. scripts/bench.d/takes.bash
heldout_takes_ready fit-cv14 "${takes[@]}" || exit 0
for t in "${takes[@]}"; do
    dir=$(take_dir "$t")
    occ=$(awk '$1 == "occlude" {printf "%s%s:%s", s, $2, $3; s = ","}' "$dir/recording.txt")
    mid=$(awk '$1 == "occlude" {printf "%s%.4f:%.4f", s, $2 + 0.3 * ($3 - $2), $2 + 0.7 * ($3 - $2); s = ","}' "$dir/recording.txt")
    "$BD/tests/test_fit" --mouth-hidden "$dir" >"$W/$t.mh"
    "$B/kinect-grab" --replay "$dir" | "$B/facemark" --refine-lips >"$W/$t.lm"
    for v in base cand; do
        # base: data/fit-cv.txt for set 2, mlfit's default when the rule was decided (since
        # then its default is data/fit-cv-lips.txt, the candidate)
        opts=(--cv-model-lips data/fit-cv.txt); [ $v = cand ] && opts=(--cv-model-lips "$cand")
        f=$W/$t-rgbd-$v
        "$B/mlfit" ${opts[@]+"${opts[@]}"} --drop-input --stats <"$W/$t.lm" >"$f.fit" 2>"$f.stats"
        cpu=$(sed -n 's/.*fit \([0-9.]*\) ms per frame.*/\1/p' "$f.stats")
        "$BD/tests/test_fit" --frames "$dir" "$f.fit" "$occ" >"$f.pf"
        python3 scripts/bench.d/fit_summary.py "$f.pf" fit-cv14-take "${cpu:-0}" "$mid" - "$W/$t.mh" |
            python3 -c 'import json, sys; j = json.load(sys.stdin); j.update(take=sys.argv[1], variant=sys.argv[2], load=float(open("/proc/loadavg").read().split()[0])); print(json.dumps(j))' "$t" $v |
            tee "$f.json"
        rm -f "$f.fit"
    done
    rm -f "$W/$t.lm"
    "$B/kinect-grab" --replay "$dir/take.mp4" --fov "$(cat "$dir/fov.txt")" 2>/dev/null |
        "$B/facemark" --refine-lips >"$W/$t.clm"
    "$B/mlfit" --no-depth --drop-input --cv-model-lips data/fit-cv.txt <"$W/$t.clm" >"$W/$t-colour-base.fit"
    "$B/mlfit" --no-depth --drop-input --cv-model-lips "$cand" <"$W/$t.clm" >"$W/$t-colour-cand.fit"
    same=false; cmp -s "$W/$t-colour-base.fit" "$W/$t-colour-cand.fit" && same=true
    echo "{\"name\":\"fit-cv14-colour\",\"take\":\"$t\",\"identical\":$same}" | tee "$W/$t-colour.json"
    rm -f "$W/$t.clm" "$W/$t-colour-base.fit" "$W/$t-colour-cand.fit"
done
python3 - "$W" "$deciding" "${takes[@]}" <<'PY'
import json, sys
W, deciding, takes = sys.argv[1], sys.argv[2].split(), sys.argv[3:]
js = lambda t, v: json.load(open('%s/%s-rgbd-%s.json' % (W, t, v)))
def rows(t, v):
    lines = open('%s/%s-rgbd-%s.pf' % (W, t, v)).read().splitlines()
    return [list(map(float, l.split()[:8])) for l in lines[1:] if l.strip()]
def hidden(t):
    return {round(float(l.split()[0]), 3): float(l.split()[4]) for l in open('%s/%s.mh' % (W, t)) if not l.startswith('#')}
def pooled(v):
    n = b = nh = ah = 0
    for t in takes:
        mh = hidden(t)
        for r in rows(t, v):
            h = mh.get(round(r[0], 3))
            if r[1] <= 0 or h is None: continue
            y = 1.0 if r[4] < .25 and h < 0.5 else 0.0
            n += 1; b += (r[3] - y) ** 2
            if h >= 0.5: nh += 1; ah += r[4]
    return b / n, (ah / nh if nh else float('nan'))
P = {v: pooled(v) for v in ('base', 'cand')}
out = {'name': 'fit-cv14-pooled', 'takes': takes,
       'pooled_brier_measured': {v: round(P[v][0], 4) for v in P},
       'pooled_avd_mouth_hidden_cm': {v: round(P[v][1], 4) for v in P}}
for key in ('auc_occluded', 'auc_covered', 'auc_mouth_hidden', 'c_visual_clear', 'c_visual_mouth_hidden',
            'c_visual_window_in_view', 'right_fraction_window_in_view', 'avd_clear_cm', 'brier_measured',
            'mlfit_fit_cpu_ms_per_frame'):
    out[key] = {t: [js(t, 'base')[key], js(t, 'cand')[key]] for t in takes}
print(json.dumps(out))
if sorted(takes) == sorted(deciding):
    c1 = all(js(t, 'cand')[k] is not None and js(t, 'cand')[k] >= 0.97 and
             js(t, 'cand')[k] >= js(t, 'base')[k] - 0.005
             for t in takes for k in ('auc_mouth_hidden', 'auc_covered'))
    c2 = P['cand'][0] < P['base'][0] and all(
        js(t, 'cand')['brier_measured'] <= js(t, 'base')['brier_measured'] + 0.005 for t in takes)
    c3 = all(js(t, 'cand')['c_visual_clear'] >= 0.7 and js(t, 'cand')['c_visual_mouth_hidden'] <= 0.3
             for t in takes)
    def clear_avd(t, v):
        a = [r[4] for r in rows(t, v) if r[1] > 0 and r[2] == 0]
        return sum(a) / len(a)
    dav = {t: clear_avd(t, 'cand') - clear_avd(t, 'base') for t in takes}
    c4 = all(abs(d) <= 0.002 for d in dav.values()) and P['cand'][1] <= P['base'][1] + 0.01
    c5 = all(json.load(open('%s/%s-colour.json' % (W, t)))['identical'] for t in takes)
    print(json.dumps({'name': 'fit-cv14-decision', 'separation_kept': c1, 'calibration_better': c2,
                      'cv_targets': c3, 'clear_avd_change_cm': {t: round(d, 4) for t, d in dav.items()},
                      'fit_not_moved': c4, 'colour_identical': c5,
                      'adopt': c1 and c2 and c3 and c4 and c5}))
PY
