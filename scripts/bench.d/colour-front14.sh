#!/usr/bin/env bash
# The colour-only front with facemark's refined lips and a c^v trained on the measured
# occlusion label (issues 10 and 9; session 14), decided on takes rendered after this rule was
# committed (the n14- takes of scripts/make-take).
#
# Why: session 13 (bench.d/colour-front13.sh) measured facemark --refine-lips with its own
# colour c^v (data/fit-cv-lips-colour13.txt) on the held-out n13- takes. Pooled, it was much
# better: clear visual mouth Avd 0.2298 -> 0.2126 cm, Cor 0.617 -> 0.717, fused all frames
# 0.2220 -> 0.2074, c^v clear 0.57-0.62 -> 0.69-0.79. It was not adopted because single takes
# failed that rule's per-take criteria: n13-acathy's clear visual Avd +0.036 cm and fused
# +0.0145 (its fitted identity carries a constant lip offset), and the window AUC of two takes
# fell (-0.069, -0.045). Since then (session 13, issue 14) the window AUC is known to be the
# wrong measure: each occluder window holds ~23 of 61 frames with the mouth fully in view, and
# c^v is right to trust them; test_fit --mouth-hidden measures the hidden frames instead, and
# against them c^v's AUC was 1.00 on every take. The colour c^v trained on that measured label
# (scripts/train-cv CV_LABEL=measured) raised clear c^v on the plain mesh 0.55-0.62 -> 0.66-0.70
# on the (spent) n13- takes. Hypothesis: refined lips + a colour c^v trained on the measured
# label through the refined points' own fits lower the fused colour mouth error (issue 9:
# pooled <= 0.20 cm; 0.208 today over the last four held-out sets) and the clear visual error
# (issue 10: <= 0.20), raise clear c^v toward issue 10's 0.7, and keep the hidden mouth found.
#
# Candidate: facemark --refine-lips | mlfit --no-depth --cv-model-lips
# data/fit-cv-lips-colour14.txt (its colour section trained by `FACEMARK_OPTS=--refine-lips
# CV_LABEL=measured CV_MODES=colour CV_OTHER=data/fit-cv-lips.txt scripts/train-cv FILE` on
# the 12 tuning renders' refined-lips colour fits; its RGB-D section data/fit-cv-lips.txt's
# verbatim, so nothing changes with depth). Base: facemark | mlfit --no-depth (today's
# colour-only front, scripts/demo --colour-only).
# Per take: colour-only from the H.264 take.mp4 (`kinect-grab --replay take.mp4 --fov`); the
# FIT scored by `test_fit --frames` and fit_summary.py with the measured label (`test_fit
# --mouth-hidden` on the take's RGB-D recording); the same stream through plp-extract |
# dnn-pspp | lipregress --tuned --no-depth | compose, scored by aveval (all, clear, occluded
# segments), and lipregress --visual-only --tuned for the clear-frame check.
# THE RULE (fixed before the n14- takes existed): the candidate becomes the colour-only front
# (scripts/demo --colour-only, scripts/live without depth, the README's colour commands) only
# if, on the six n14- takes (n14-lanm n14-nycm n14-gbf n14-acathy n14-gcathy n14b-acathy):
#   1. pooled (frame-weighted) clear-frame visual mouth Avd is lower with the candidate;
#   2. pooled all-frames fused mouth Avd (lipregress --tuned --no-depth) is lower;
#   3. per take, fused all frames: at most one take more than 0.01 cm higher, none more than
#      0.02 cm higher;
#   4. c^v still finds the hidden mouth: on every take the candidate's AUC of c^v separating
#      clear frames from measured-hidden ones (>= half the lip vertices hidden) is >= 0.95
#      (issue 10's target), and its pooled Brier score against "right and in view" is not
#      higher than the base's;
#   5. fused clear frames no worse than the candidate's own visual-only (the issue-9 target);
#   6. the neutral-at-rest bias target still holds (fit-rest.sh's take, seed 5203: every
#      mouth and jaw weight's mean over rest frames <= 0.05).
# What changed from session 13's rule, said here before the takes exist: the per-take clear
# visual criterion (no take +0.005) is gone and the fused one allows one take of six between
# +0.01 and +0.02 cm: the issue targets are pooled figures, and a candidate that wins the
# pooled fused error by ~0.015 cm with one face of six losing that much is a gain for users
# (session 13's candidate lost 0.0145 on one take; a fault on a class of faces would show on
# more than one take or by more). The window AUC is replaced by the measured-hidden AUC and
# the Brier score (issue 14's finding). Clear-frame figures, Cor and c^v per take are
# reported for the README either way.
# RESULT (2026-12-17 16:05, the programs of b751c9c from an exported tree, this script as
# refactored in 61737b7 — its first two takes' lines identical to b751c9c's —, n14-gbf's
# voice as a1f256d; six takes, 2647 frames): ADOPTED (d7140ce), every criterion met. Pooled,
# base -> candidate: clear visual mouth Avd 0.2429 -> 0.2121 cm (lower on every take: -0.004
# ... -0.057), Cor 0.619 -> 0.761, fused all frames 0.2245 -> 0.2071 (per take -0.0326 ...
# +0.0033, n14b-acathy the one higher), fused clear 0.2193 -> 0.2001, fused occluded 0.2574 ->
# 0.2515 (visual-only 0.3198 -> 0.3235), c^v clear 0.588 -> 0.770, measured-hidden AUC 0.999-1.000
# -> 1.000 on all six, hidden c^v <= 0.019, Brier 0.2282 -> 0.2035 (higher on n14-nycm,
# n14-acathy, n14b-acathy), rest target held. On the real GRID clips (not in any training or
# tuning) colour c^v 0.64-0.67 -> 0.79-0.84.
# Lines: colour-front14-take (take, variant), colour-front14-pooled (variant),
# colour-front14-rest (variant), colour-front14-decision.
# Environment: TAKES (default the six n14- takes; the decision line only for that set),
# COLOUR14_FACEMARK, COLOUR14_MLFIT (the candidate's options), COLOUR14_WORK
# (build/bench/colour14), BIN, TAKE_BIN, BUILD. Needs the MediaPipe models and
# build/avdb/default.avdb (`make avdb`). About 4 minutes a take after the takes exist.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
BD=${BUILD:-build}
. scripts/bench.d/needs.bash
needs_models colour-front14 || exit 0
needs_avdb colour-front14 || exit 0
needs_test_fit
W=${COLOUR14_WORK:-build/bench/colour14}
mkdir -p "$W"
deciding="n14-lanm n14-nycm n14-gbf n14-acathy n14-gcathy n14b-acathy"
read -r -a takes <<<"${TAKES:-$deciding}"
read -r -a fm_cand <<<"${COLOUR14_FACEMARK:---refine-lips}"
read -r -a ml_cand <<<"${COLOUR14_MLFIT:---cv-model-lips data/fit-cv-lips-colour14.txt}"
. scripts/bench.d/takes.bash
heldout_takes_ready colour-front14 "${takes[@]}" || exit 0
. scripts/bench.d/colour_front.bash
colour_front_takes colour-front14 "$W" 1 "${takes[@]}"
colour_front_rest colour-front14 "$W"
python3 - "$W" "$deciding" "${takes[@]}" <<'PY'
import json, sys
W, deciding, takes = sys.argv[1], sys.argv[2].split(), sys.argv[3:]
sys.path.insert(0, 'scripts/bench.d')
from colour_front_pool import take, pooled
js = lambda t, v: take(W, t, v)
P = {v: pooled(W, takes, v, measured=True) for v in ('base', 'cand')}
for v in ('base', 'cand'):
    print(json.dumps({'name': 'colour-front14-pooled', 'variant': v, 'takes': takes,
                      **{k: round(x, 4) for k, x in P[v].items()}}))
if sorted(takes) == sorted(deciding):
    rest = json.load(open('%s/rest-cand.json' % W))
    b, c = P['base'], P['cand']
    clear = {t: js(t, 'cand')['avd_clear_cm'] - js(t, 'base')['avd_clear_cm'] for t in takes}
    fused = {t: js(t, 'cand')['fused_all_avd_cm'] - js(t, 'base')['fused_all_avd_cm'] for t in takes}
    hid = {t: js(t, 'cand')['auc_mouth_hidden'] for t in takes}
    c1 = c['fit_clear_avd_cm'] < b['fit_clear_avd_cm']
    c2 = c['fused_all_avd_cm'] < b['fused_all_avd_cm']
    c3 = sum(d > 0.01 for d in fused.values()) <= 1 and max(fused.values()) <= 0.02
    c4 = all(a is not None and a >= 0.95 for a in hid.values()) and c['brier_measured'] <= b['brier_measured']
    c5 = c['fused_clear_avd_cm'] <= c['visual_clear_avd_cm']
    c6 = rest['rest_frames'] > 0 and all(x <= 0.05 for _, x in rest['largest_mean_mouth_weights'])
    print(json.dumps({'name': 'colour-front14-decision',
                      'pooled_clear_lower': c1,
                      'clear_change_per_take_cm': {t: round(d, 4) for t, d in clear.items()},
                      'pooled_fused_lower': c2,
                      'fused_change_per_take_cm': {t: round(d, 4) for t, d in fused.items()},
                      'fused_per_take_ok': c3,
                      'cand_auc_mouth_hidden_per_take': hid,
                      'hidden_mouth_found_and_brier_kept': c4,
                      'fused_clear_not_worse_than_visual': c5, 'rest_target': c6,
                      'adopt': c1 and c2 and c3 and c4 and c5 and c6}))
PY
