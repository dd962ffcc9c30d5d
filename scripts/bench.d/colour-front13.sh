#!/usr/bin/env bash
# The colour-only front with facemark's refined lips and their own c^v (issues 10 and 9;
# session 13), decided on takes rendered after this rule was committed.
#
# Why: session 12 (bench.d/fit-refine12.sh) measured facemark --refine-lips colour-only on the
# held-out n12- takes: the fit was better (clear mouth Avd 0.2181 -> 0.1960 cm, Cor 0.60 ->
# 0.67, no take worse) but it was not adopted because c^v, trained on the plain mesh's fits
# (data/fit-cv.txt), lost its calibration on the refined points (clear c^v 0.58 -> 0.51) and
# its separation of the occluder's window fell on four takes; fused colour stayed where it was
# (0.1877 -> 0.1889 cm) because the colour fusion leans on c^v. A c^v trained on the refined
# points' own fits (scripts/train-cv with FACEMARK_OPTS=--refine-lips, the same tuning renders
# as data/fit-cv.txt; leave-one-take-out on them: clear c^v 0.48 -> 0.74, window AUC 0.906 ->
# 0.908) restores the calibration. Hypothesis: with it, the refined lips lower the colour-only
# visual error and the fused colour mouth error (the issue-9 target, pooled 0.204 cm over the
# last three held-out sets against <= 0.20) without losing c^v's separation of occlusion.
#
# Candidate: facemark --refine-lips (its default map data/face-mediapipe-lips.map) | mlfit
# --no-depth --cv-model-lips data/fit-cv-lips-colour13.txt (point set 2's correspondence and
# colour output maps are mlfit's defaults for that set; the file's colour section is the
# refined points' c^v, its RGB-D section data/fit-cv.txt's, so nothing changes with depth).
# Base: facemark | mlfit --no-depth (today's colour-only front, scripts/demo --colour-only).
# Per take: colour-only from the H.264 take.mp4 (`kinect-grab --replay take.mp4 --fov`); the
# FIT scored by `test_fit --frames` and fit_summary.py as fit-heldout.sh (clear-frame mouth
# Avd, Cor, c^v, AUC over the occluder's window: clear vs covered); the same stream through
# plp-extract | dnn-pspp | lipregress --tuned --no-depth | compose, scored by aveval (all,
# clear, occluded segments), and lipregress --visual-only --tuned for the clear-frame check.
# THE RULE (fixed before the n13- takes existed): the candidate becomes the colour-only front
# (scripts/demo --colour-only, scripts/live without depth, the README's colour commands) only
# if, on the six n13- takes (n13-lanf n13-wmdf n13-acathy n13-gcathy n13b-acathy n13-nycf):
#   1. pooled (frame-weighted) clear-frame visual mouth Avd is lower with the candidate;
#   2. no take's clear-frame visual mouth Avd is more than 0.005 cm higher;
#   3. pooled all-frames fused mouth Avd (lipregress --tuned --no-depth) is lower, and no
#      take's is more than 0.01 cm higher;
#   4. c^v still separates the occluder: the frame-weighted mean of the takes' window AUCs
#      (clear vs covered) at most 0.01 lower, and no take's more than 0.03 lower;
#   5. fused clear frames no worse than the candidate's own visual-only (the issue-9 target);
#   6. the neutral-at-rest bias target still holds (fit-rest.sh's take, seed 5203: every
#      mouth and jaw weight's mean over rest frames <= 0.05).
# Criterion 4 is looser per take than session 12's (no take more than 0.01 lower) and adds the
# pooled mean: c^v is there for the fusion, which criterion 3 now measures directly, and one
# take's AUC moves by 0.01-0.05 between variants that fuse alike (session 12: -0.050 ... +0.123
# with fused colour within 0.001 cm). This is said here, before the takes were rendered.
# RESULT (2026-12-17 13:30, the programs at 443de69 from an exported tree; six takes, 2903
# frames): NOT ADOPTED. Pooled, the candidate is much better: clear visual mouth Avd 0.2298 ->
# 0.2126 cm, Cor 0.617 -> 0.717, fused all frames 0.2220 -> 0.2074 (Cor higher on every take),
# fused clear 0.2162 -> 0.2000, c^v clear 0.57-0.62 -> 0.69-0.79, the mean window AUC 0.911 ->
# 0.913, rest target held (largest rest weight 0.034). It fails criteria 2-4 on single takes:
# n13-acathy clear +0.036 cm and fused +0.0145; window AUC n13-lanf -0.069, n13-gcathy -0.045
# (n13b-acathy +0.068, n13-nycf +0.042, n13-wmdf +0.021, n13-acathy -0.016). Diagnosis on
# n13-acathy (spent by then): with the true identity (mlfit --w-id) the candidate wins there
# too (0.208 -> 0.168 cm); with its own fitted identity it carries a constant lip offset (y
# -0.07, z +0.10 cm: mouthFunnel/mouthPucker +0.06 at rest); --id-frames 10/30, --id-reg 1,
# --id-joint 8, --id-closed and a lower weight of the lips in the identity frames leave it at
# 0.21-0.25. But the true identity is no general cure: over the six takes (clear Avd, fitted
# -> true identity) it is worse for the candidate on three (n13-lanf 0.202 -> 0.218, n13-wmdf
# 0.149 -> 0.216, n13-nycf 0.188 -> 0.213) and for the base on four: the fitted identity
# absorbs part of the detector's bias. n13- is spent for this decision.
# Lines: colour-front13-take (take, variant), colour-front13-pooled (variant),
# colour-front13-rest (variant), colour-front13-decision.
# Environment: TAKES (default the six n13- takes; the decision line only for that set),
# COLOUR13_FACEMARK, COLOUR13_MLFIT (the candidate's options), COLOUR13_WORK
# (build/bench/colour13), BIN, TAKE_BIN, BUILD. Needs the MediaPipe models and
# build/avdb/default.avdb (`make avdb`). About 4 minutes a take after the takes exist.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
BD=${BUILD:-build}
. scripts/bench.d/needs.bash
needs_models colour-front13 || exit 0
needs_avdb colour-front13 || exit 0
needs_test_fit
W=${COLOUR13_WORK:-build/bench/colour13}
mkdir -p "$W"
deciding="n13-lanf n13-wmdf n13-acathy n13-gcathy n13b-acathy n13-nycf"
read -r -a takes <<<"${TAKES:-$deciding}"
read -r -a fm_cand <<<"${COLOUR13_FACEMARK:---refine-lips}"
read -r -a ml_cand <<<"${COLOUR13_MLFIT:---cv-model-lips data/fit-cv-lips-colour13.txt}"
. scripts/bench.d/takes.bash
heldout_takes_ready colour-front13 "${takes[@]}" || exit 0
. scripts/bench.d/colour_front.bash
colour_front_takes colour-front13 "$W" 0 "${takes[@]}"
colour_front_rest colour-front13 "$W"
python3 - "$W" "$deciding" "${takes[@]}" <<'PY'
import json, sys
W, deciding, takes = sys.argv[1], sys.argv[2].split(), sys.argv[3:]
sys.path.insert(0, 'scripts/bench.d')
from colour_front_pool import take, pooled
js = lambda t, v: take(W, t, v)
P = {v: pooled(W, takes, v) for v in ('base', 'cand')}
for v in ('base', 'cand'):
    print(json.dumps({'name': 'colour-front13-pooled', 'variant': v, 'takes': takes,
                      **{k: round(x, 4) for k, x in P[v].items()}}))
if sorted(takes) == sorted(deciding):
    rest = json.load(open('%s/rest-cand.json' % W))
    b, c = P['base'], P['cand']
    clear = {t: js(t, 'cand')['avd_clear_cm'] - js(t, 'base')['avd_clear_cm'] for t in takes}
    fused = {t: js(t, 'cand')['fused_all_avd_cm'] - js(t, 'base')['fused_all_avd_cm'] for t in takes}
    auc = {t: (js(t, 'cand')['auc_covered'] or 0) - (js(t, 'base')['auc_covered'] or 0) for t in takes}
    c1 = c['fit_clear_avd_cm'] < b['fit_clear_avd_cm']
    c2 = max(clear.values()) <= 0.005
    c3 = c['fused_all_avd_cm'] < b['fused_all_avd_cm'] and max(fused.values()) <= 0.01
    c4 = c['auc_window_mean'] >= b['auc_window_mean'] - 0.01 and min(auc.values()) >= -0.03
    c5 = c['fused_clear_avd_cm'] <= c['visual_clear_avd_cm']
    c6 = rest['rest_frames'] > 0 and all(x <= 0.05 for _, x in rest['largest_mean_mouth_weights'])
    print(json.dumps({'name': 'colour-front13-decision',
                      'pooled_clear_lower': c1,
                      'clear_change_per_take_cm': {t: round(d, 4) for t, d in clear.items()},
                      'no_take_worse': c2,
                      'fused_change_per_take_cm': {t: round(d, 4) for t, d in fused.items()},
                      'fused_lower': c3,
                      'auc_window_change_per_take': {t: round(d, 3) for t, d in auc.items()},
                      'auc_kept': c4, 'fused_clear_not_worse_than_visual': c5, 'rest_target': c6,
                      'adopt': c1 and c2 and c3 and c4 and c5 and c6}))
PY
