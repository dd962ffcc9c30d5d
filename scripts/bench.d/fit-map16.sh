#!/usr/bin/env bash
# The colour-only output map for point set 2 retrained on more takes (issue 10; session 15),
# decided on the n16- takes of scripts/make-take, rendered after this rule was committed.
#
# Why: the colour-only mouth is mlfit's 2D fit through a linear output map, w + M (w - r)
# (lib/fit/outmap.c, scripts/train-fit-map). The shipped set-2 map, data/fit-map-2d-lips.txt,
# was ridge-fitted (lambda 10) on 4258 clear frames of the 14 tuning renders. The spent
# held-out takes of sessions 8-14 (49 takes: bench/takes' alt-box alt-hand awb-far awb-hand
# cathy-box, n10-, n11-, n11v-/n11w-, n12-, n13-, n13c-, n14-; every decision they made is
# made) hold another 20 158 clear frames of other faces, voices, looks and distances. Fitted
# the same way (facemark --refine-lips | mlfit --no-depth --exp-map-2d-lips none) and scored
# leave-one-set-out (train on the tuning renders and the other seven sets, score the eighth;
# the lip-vector vertex distance train-fit-map's lambda was chosen with), pooled clear-frame
# mouth error: no map 0.2570 cm, the shipped tuning-only map (refitted on these fits) 0.2016,
# all takes lambda 10 0.1867, lambda 3 0.1811, lambda 1 0.1788, lambda 0.01 0.1769; lower on
# every one of the eight sets (e.g. n14- 0.2114 -> 0.1844, n13- 0.2124 -> 0.1933). With 24 416
# frames for ~40 x 40 numbers the ridge barely matters; lambda 1 is kept for a little shrinkage.
# (Features |w - r| beside w - r gave 0.1748 more: a code change, not tried here.)
# HYPOTHESIS: the map trained on all 63 takes (data/fit-map-2d-lips16.txt, lambda 1) lowers
# the colour-only clear-frame mouth error on faces it never saw.
# Candidate: facemark --refine-lips | mlfit --no-depth --exp-map-2d-lips
# data/fit-map-2d-lips16.txt. Base: facemark --refine-lips | mlfit --no-depth (today's colour
# front, data/fit-map-2d-lips.txt). Both through plp-extract | dnn-pspp | lipregress --tuned
# --no-depth (and --visual-only --tuned) | compose | aveval (bench.d/colour_front.bash).
# THE RULE (fixed before the n16- takes existed): the candidate becomes mlfit's default set-2
# map only if, on the six n16- takes (n16-lanm n16-scom n16-nycm n16-acathy n16-gcathy
# n16b-acathy),
#   1. the pooled clear-frame visual mouth Avd (test_fit's clear frames) is lower;
#   2. the pooled all-frames fused Avd (lipregress --tuned --no-depth) is no higher;
#   3. no take's clear-frame visual Avd is more than 0.01 cm higher;
#   4. the pooled clear-frame Cor is not lower by more than 0.02;
#   5. the neutral-at-rest take (rest-take.bash) keeps every mouth weight's mean <= 0.05;
#   6. c^v is untouched (it reads the fit's own weights, not the map's): pooled clear c^v and
#      the measured-hidden AUC within 0.005 of the base's.
# Reported either way, also on TAKES=n15-... (never used for the map: its second held-out
# set; not part of the decision).
# Lines: fit-map16-take (take, variant: fit_summary.py's figures and the aveval segments),
# fit-map16-rest, fit-map16-pooled (variant), fit-map16-decision.
# Environment: TAKES (default the six n16- takes; the decision line only for that set),
# MAP16_WORK (build/bench/map16), MAP16_MLFIT (the candidate's mlfit options), BIN, BUILD,
# TAKE_BIN. Needs the MediaPipe models, build/avdb/default.avdb (`make avdb`) and
# build/tests/test_fit. About 3 minutes a take after the takes exist.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
BD=${BUILD:-build}
. scripts/bench.d/needs.bash
needs_models fit-map16 || exit 0
needs_avdb fit-map16 || exit 0
needs_test_fit
W=${MAP16_WORK:-build/bench/map16}
mkdir -p "$W"
deciding="n16-lanm n16-scom n16-nycm n16-acathy n16-gcathy n16b-acathy"
read -r -a takes <<<"${TAKES:-$deciding}"
fm_base=(--refine-lips)
fm_cand=(--refine-lips)
read -r -a ml_cand <<<"${MAP16_MLFIT:---exp-map-2d-lips data/fit-map-2d-lips16.txt}"
. scripts/bench.d/takes.bash
heldout_takes_ready fit-map16 "${takes[@]}" || exit 0
. scripts/bench.d/colour_front.bash
colour_front_takes fit-map16 "$W" 1 "${takes[@]}"
colour_front_rest fit-map16 "$W"
python3 - "$W" "$deciding" "${takes[@]}" <<'PY'
import json, sys
W, deciding, takes = sys.argv[1], sys.argv[2].split(), sys.argv[3:]
sys.path.insert(0, 'scripts/bench.d')
from colour_front_pool import take, pooled
js = lambda t, v: take(W, t, v)
P = {v: pooled(W, takes, v, measured=True) for v in ('base', 'cand')}
for v in ('base', 'cand'):
    print(json.dumps({'name': 'fit-map16-pooled', 'variant': v, 'takes': takes,
                      **{k: round(x, 4) for k, x in P[v].items()}}))
if sorted(takes) == sorted(deciding):
    rest = json.load(open('%s/rest-cand.json' % W))
    b, c = P['base'], P['cand']
    clear = {t: js(t, 'cand')['avd_clear_cm'] - js(t, 'base')['avd_clear_cm'] for t in takes}
    c1 = c['fit_clear_avd_cm'] < b['fit_clear_avd_cm']
    c2 = c['fused_all_avd_cm'] <= b['fused_all_avd_cm']
    c3 = max(clear.values()) <= 0.01
    c4 = c['fit_clear_cor'] >= b['fit_clear_cor'] - 0.02
    c5 = rest['rest_frames'] > 0 and all(x <= 0.05 for _, x in rest['largest_mean_mouth_weights'])
    c6 = (abs(c['c_visual_clear'] - b['c_visual_clear']) <= 0.005 and
          abs(c['auc_mouth_hidden_min'] - b['auc_mouth_hidden_min']) <= 0.005)
    print(json.dumps({'name': 'fit-map16-decision',
                      'pooled_clear_lower': c1,
                      'clear_change_per_take_cm': {t: round(d, 4) for t, d in clear.items()},
                      'pooled_fused_not_higher': c2, 'no_take_clear_worse': c3,
                      'cor_kept': c4, 'rest_target': c5, 'c_visual_untouched': c6,
                      'adopt': c1 and c2 and c3 and c4 and c5 and c6}))
PY
