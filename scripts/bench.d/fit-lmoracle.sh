#!/usr/bin/env bash
# Which of the detector's points the visual fit loses its accuracy on (issues 10 and 14): the
# fit on a take's real facemark landmarks (468 points) against the same fit with some points
# replaced by where a perfect detector would put them (the face-mesh map's points on the true
# mesh, projected: `test_fit --true-points DIR`; scripts/bench.d/fit_lmsub.py): the 40 lip
# points true ("true_lips"), every point but the lips true ("true_rest"), every point true
# ("true_all"), and the detected points less the take's own mean detector offset
# ("own_offset_removed": non-causal, what any static landmark correction could at best
# recover). Confidences stay the detector's. Per take and mode (RGB-D: `kinect-grab --replay
# DIR | facemark | mlfit`; colour-only: DIR/take.mp4 as fit-heldout.sh) one JSON line, each
# variant's clear-frame mouth Avd (cm) and Cor with test_fit --frames and fit_summary.py as in
# fit-heldout.sh. TAKES="name ..." (default the held-out alt-hand alt-box awb-hand) under
# TAKE_ROOT (default $AVFACE_TAKES or build/bench/takes; a missing one is made by
# scripts/make-take), or TAKE_DIRS="dir ..." for any avsynth recordings with take.mp4 and
# fov.txt (e.g. scripts/fit-takes' look-N); FIT_OPTS adds mlfit options to every run.
# Skips (one JSON line) without the face models or ffmpeg. About 2 minutes a take.
set -euo pipefail
. "$(dirname "$0")/face-video.bash"
. "$(dirname "$0")/fit-takes.bash"
bench_face_video fit-lmoracle
BD=${BUILD:-build}
make -s BUILD="$BD" "$BD/tests/test_fit" >&2 || [ -x "$BD/tests/test_fit" ]
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fit_take_dirs fit-lmoracle "alt-hand alt-box awb-hand"
read -r -a fopts <<<"${FIT_OPTS:-}"
for d in "${dirs[@]}"; do
    k=$(basename "$d")
    occ=$(awk '$1 == "occlude" {printf "%s%s:%s", s, $2, $3; s = ","}' "$d/recording.txt")
    "$BD/tests/test_fit" --true-points "$d" >"$tmp/true.txt"
    for mode in rgbd colour; do
        if [ $mode = rgbd ]; then
            "$B/kinect-grab" --replay "$d" | "$B/facemark" >"$tmp/lm"
            opt=()
        else
            "$B/kinect-grab" --replay "$d/take.mp4" --fov "$(cat "$d/fov.txt")" 2>/dev/null |
                "$B/facemark" >"$tmp/lm"
            opt=(--no-depth)
        fi
        : >"$tmp/lines"
        for v in detected lips rest all unbiased; do
            if [ $v = detected ]; then
                in=$tmp/lm
            else
                python3 scripts/bench.d/fit_lmsub.py $v "$tmp/true.txt" "$tmp/lm" "$d/recording.txt" >"$tmp/lm.$v"
                in=$tmp/lm.$v
            fi
            "$B/mlfit" "${opt[@]}" ${fopts[@]+"${fopts[@]}"} --drop-input <"$in" >"$tmp/fit"
            rm -f "$tmp/lm.$v"
            "$BD/tests/test_fit" --frames "$d" "$tmp/fit" "$occ" >"$tmp/pf"
            python3 scripts/bench.d/fit_summary.py "$tmp/pf" "$v" 0 - - >>"$tmp/lines"
        done
        python3 - "fit-lmoracle-$k-$mode" "${FIT_OPTS:-}" "$tmp/lines" <<'PY'
import json, sys
name, opts, path = sys.argv[1:4]
key = {'detected': 'detected', 'lips': 'true_lips', 'rest': 'true_rest', 'all': 'true_all',
       'unbiased': 'own_offset_removed'}
out = {'name': name, 'mlfit_options': opts, 'figures': 'clear-frame mouth [Avd cm, Cor]'}
for l in open(path):
    j = json.loads(l)
    out[key[j['name']]] = [j['avd_clear_cm'], j['cor_clear']]
print(json.dumps(out))
PY
    done
done
