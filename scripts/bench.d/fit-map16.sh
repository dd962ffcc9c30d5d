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
# RESULT (2026-12-17 19:45, the programs of 2162053 from an exported tree; 2693 frames): NOT
# ADOPTED — every criterion but the rest one met: clear visual Avd 0.2042 -> 0.1864 cm pooled
# (per take -0.053 ... 0.000), Cor 0.658 -> 0.734, fused all frames 0.1857 -> 0.1796, c^v and
# the hidden-mouth AUC identical (0.765, 1.000), Brier 0.193 -> 0.172; but on the
# neutral-at-rest take jawOpen's mean went 0.034 -> 0.068 (> 0.05; mouthSmile_L/R 0.042). The
# lambda of train-fit-map had been chosen under a rest limit; this candidate's was not.
# Followed by fit-map17.sh (rest frames of other faces in the fit).
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
BD=${BUILD:-build}
NAME=fit-map16
W=${MAP16_WORK:-build/bench/map16}
DECIDING="n16-lanm n16-scom n16-nycm n16-acathy n16-gcathy n16b-acathy"
read -r -a ml_cand <<<"${MAP16_MLFIT:---exp-map-2d-lips data/fit-map-2d-lips16.txt}"
. scripts/bench.d/fit_map_rule.bash
fit_map_rule
