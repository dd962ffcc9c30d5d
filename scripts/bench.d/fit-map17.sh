#!/usr/bin/env bash
# The colour-only output map for point set 2 retrained on more takes, with the pause frames of
# neutral-at-rest tuning takes in its fit (issue 10; session 15), decided on the n17- takes of
# scripts/make-take, rendered after this rule was committed.
#
# Why: fit-map16.sh's candidate (the set-2 map refitted, lambda 1, on the 14 tuning renders
# and the 49 spent held-out takes) lowered the clear-frame error on every n16- take (pooled
# 0.2042 -> 0.1864 cm) and failed only the rest criterion: jawOpen 0.034 -> 0.068 on the
# neutral-at-rest take. Diagnosis on tuning data only: four new neutral-at-rest tuning takes
# (scripts/make-take rest-a ... rest-d: other faces, database voices and prompts) reproduce it
# (the lambda-1 map gives jawOpen 0.069-0.078 at their pauses; the shipped map 0.039-0.056,
# the fit itself 0.033-0.047): the map's jawOpen gain (1.31) and its cross terms carry a
# face's own rest offset of the fit into an open jaw. A mirror-symmetric map and a per-stream
# rest tracker did not help (leave-one-set-out). Weighting the rest takes' pause frames in the
# fit does (scripts/train-fit-map --rest-take DIR --rest-weight W). Chosen by a rule on the
# tuning data: the lowest leave-one-set-out clear error (the spent sets, as in fit-map16.sh)
# among lambda in {1, 3, 10, 30} and W in {1, 5, 20, 50, 100, 200, 500} whose
# leave-one-rest-take-out rest figure (the largest mean mouth/jaw weight at the pauses) is
# within +0.005 of the shipped map's on each of the four rest takes: lambda 10, W 50
# (leave-one-set-out 0.1880 cm, against 0.2016 for the shipped-like map and 0.1788 for
# fit-map16's; rest 0.056 / 0.038 / 0.043 / 0.043 against 0.056 / 0.043 / 0.045 / 0.039).
# HYPOTHESIS: data/fit-map-2d-lips17.txt (that map) lowers the colour-only clear-frame mouth
# error on faces it never saw and keeps the rest.
# Candidate: facemark --refine-lips | mlfit --no-depth --exp-map-2d-lips
# data/fit-map-2d-lips17.txt. Base: today's colour front (data/fit-map-2d-lips.txt).
# THE RULE (fixed before the n17- takes existed; fit_map_rule.bash, as fit-map16.sh's): the
# candidate becomes mlfit's default set-2 map only if, on the six n17- takes (n17-rpm n17-029m
# n17-wmdm n17-acathy n17-gcathy n17b-acathy),
#   1. the pooled clear-frame visual mouth Avd (test_fit's clear frames) is lower;
#   2. the pooled all-frames fused Avd (lipregress --tuned --no-depth) is no higher;
#   3. no take's clear-frame visual Avd is more than 0.01 cm higher;
#   4. the pooled clear-frame Cor is not lower by more than 0.02;
#   5. the neutral-at-rest take (rest-take.bash, seed 5203) keeps every mouth weight's mean
#      <= 0.05;
#   6. c^v is untouched: pooled clear c^v and the measured-hidden AUC within 0.005.
# Reported either way, also on TAKES=n15-... and TAKES=n16-... (not part of the decision).
# RESULT (2026-12-17 20:00, the programs of cde1348 from an exported tree; 2987 frames):
# ADOPTED (data/fit-map-2d-lips.txt = this candidate since the next commit). Clear visual
# mouth Avd 0.2005 -> 0.1882 cm pooled (per take -0.025 ... +0.007), Cor 0.715 -> 0.753,
# fused all frames 0.1857 -> 0.1825 (clear 0.1819 -> 0.1786, occluded 0.2135 -> 0.2110),
# visual-only all frames 0.2108 -> 0.1990; c^v identical (clear 0.777, hidden AUC 1.000),
# Brier 0.190 -> 0.169; the neutral-at-rest take's largest mean mouth weight 0.034 -> 0.031.
# Not deciding, same programs: n15- (never used for any map; 2026-12-17 session 15) clear
# 0.1924 -> 0.1798, Cor 0.745 -> 0.772, fused 0.1781 -> 0.1727 (n15-nycm +0.013, the others
# lower); n16- (it decided fit-map16.sh, never in a map's fit; session 16, 20:25-20:37 on a new
# machine, base figures reproducing session 15's exactly) clear 0.2042 -> 0.1926 (per take
# -0.021 ... 0.000), Cor 0.658 -> 0.713, fused 0.1860 -> 0.1844, occluded fused 0.2317 ->
# 0.2324, c^v identical (0.765), rest 0.034 -> 0.031.
# Since the adoption the base (mlfit's default map) IS the candidate: to compare the two again,
# run this from a tree of cde1348 (git archive cde1348, build/ and bin/ linked to these).
# Lines: fit-map17-take, fit-map17-rest, fit-map17-pooled (variant), fit-map17-decision.
# Environment: TAKES (default the six n17- takes; the decision line only for that set),
# MAP17_WORK (build/bench/map17), MAP17_MLFIT (the candidate's mlfit options), BIN, BUILD,
# TAKE_BIN. Needs the MediaPipe models, build/avdb/default.avdb (`make avdb`) and
# build/tests/test_fit. About 3 minutes a take after the takes exist.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
BD=${BUILD:-build}
NAME=fit-map17
W=${MAP17_WORK:-build/bench/map17}
DECIDING="n17-rpm n17-029m n17-wmdm n17-acathy n17-gcathy n17b-acathy"
read -r -a ml_cand <<<"${MAP17_MLFIT:---exp-map-2d-lips data/fit-map-2d-lips17.txt}"
. scripts/bench.d/fit_map_rule.bash
fit_map_rule
