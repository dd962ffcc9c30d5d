#!/usr/bin/env bash
# Visual tracking (paper Sec. 5.1) on an avsynth test actor (identity seed 11, not the default
# actor 1) at 640x480, 3 prompts, a hand over the mouth 2.0-3.0 s, with the simulated detector
# (facemark-sim: ground-truth landmarks + 1 px noise; the real detector's lines are
# scripts/bench.d/facemark.sh's). Figures: landmark reprojection error (px, all 68 points,
# fitted vs true mesh, clear frames), mouth-vertex Avd (cm, mean over the lip vertices of
# |v_fit - v_true| on the neutral identity, clear frames), pose errors, mean c^v clear vs
# occluded, and ms per frame on one core (taskset -c 0) of mlfit and facemark-sim: wall
# time, (time for all frames - time for the first frame) / (frames - 1), so start-up (model
# load) is excluded but decoding and passing on the 640x480 COLOR and DEPTH frames is not;
# and mlfit's own CPU time in the fit (mlfit --stats: fit_tracker_frame only, the identity
# frames included after the first).
# Targets (issue 5): reprojection <= 3 px, Avd <= 0.25 cm, mlfit <= 2 ms per frame.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
B=${BIN:-bin}
make -s build/tests/test_fit >&2 || [ -x build/tests/test_fit ]
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
rec=$tmp/rec
taskset -c 0 "$B/avsynth" -q --out "$rec" --count 3 --render --identity-seed 11 --occlude 2.0:3.0
"$B/kinect-grab" --replay "$rec" >"$tmp/in"
# the first video frame alone (with the audio before it), ending in END as every program
# requires of a finished stream (framecat adds one)
"$B/framecat" --head 1:COLOR "$tmp/in" >"$tmp/in1"
ms() { local s e; s=$(date +%s%N); taskset -c 0 "$@" >/dev/null; e=$(date +%s%N); echo $(((e - s) / 1000)); }
nf=$(grep -vc '^#' "$rec/video.txt")
fm_all=$(ms "$B/facemark-sim" "$rec" <"$tmp/in")
fm_one=$(ms "$B/facemark-sim" "$rec" <"$tmp/in1")
"$B/facemark-sim" "$rec" <"$tmp/in" >"$tmp/lm"
"$B/facemark-sim" "$rec" <"$tmp/in1" >"$tmp/lm1"
for mode in rgbd colour; do
    opt=""; [ $mode = colour ] && opt="--no-depth"
    fit_all=$(ms "$B/mlfit" $opt <"$tmp/lm")
    fit_one=$(ms "$B/mlfit" $opt <"$tmp/lm1")
    "$B/mlfit" $opt --stats <"$tmp/lm" >"$tmp/fit" 2>"$tmp/stats"
    fit_cpu=$(sed -n 's/.*fit \([0-9.]*\) ms per frame.*/\1/p' "$tmp/stats")
    fig=$(build/tests/test_fit --eval "$rec" "$tmp/fit" 2.0:3.0)
    awk -v m="$mode" -v f="$fig" -v a="$fit_all" -v o="$fit_one" -v fa="$fm_all" -v fo="$fm_one" -v n="$nf" -v cpu="$fit_cpu" 'BEGIN {
        sub(/^\{/, "", f);
        printf "{\"name\":\"fit-simulated-640x480-%s\",\"detector\":\"facemark-sim (1 px noise)\",\"mlfit_ms_per_frame\":%.3f,\"mlfit_fit_cpu_ms_per_frame\":%.3f,\"facemark_sim_ms_per_frame\":%.3f,%s\n",
               m, (a - o) / (n - 1) / 1000, cpu, (fa - fo) / (n - 1) / 1000, f }'
done
