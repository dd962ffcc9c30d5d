#!/usr/bin/env bash
# Visual tracking on a held-out avsynth actor (issues 10 and 14; seed 5101, a seed the lib/fit
# defaults were not tuned on: they were tuned on seeds 4711 and 4712), with the real detector
# (facemark's default, 468 points): 12 s of the awb voice reading CMU ARCTIC prompts 1081-1083,
# head yaw up to +-35 deg, a hand passing over the mouth 4.0-6.0 s (over it fully 4.6-5.4 s,
# "covered"), 640x480.
#  - RGB-D: `kinect-grab --replay DIR | facemark | mlfit`;
#  - colour-only as a webcam delivers it: color/*.png to H.264 (crf 28, 30 fps), replayed with
#    the camera's field of view, `| facemark | mlfit --no-depth`.
# Per mode one JSON line ($BUILD/tests/test_fit --frames gives the per-frame figures against the
# truth, lips on the neutral identity): clear-frame mouth Avd (cm, mean over the 49 lip
# vertices) and Cor (Pearson correlation over time of each lip coordinate, mean), the fraction
# of clear frames whose Avd is below 0.25 cm ("right"), mean c^v on clear frames (all, |yaw| <
# 15 deg, |yaw| >= 15), over the occlusion range and the covered part, the AUC of c^v separating
# clear frames from covered ones and from the whole range, mouth Avd over the range and the
# covered part with a neutral face's for comparison, the largest mean left/right lean of a mouth
# pair (fitted minus true of X_L minus that of X_R), and the reliability curve of c^v: per bin
# of width 0.1, [bin start, frames, fraction with Avd < 0.25 cm, fraction with Avd < 0.25 cm
# outside the occlusion windows] (Eq. 2's meaning: c^v = the probability that the mouth fit is
# right; the last is the label the learned c^v, data/fit-cv.txt, was trained on). "hidden"
# frames: those where the RGB-D detector's depth test zeroes at least half of the 40 lip
# points (the occluder measured over the mouth; the window also holds its approach with the
# mouth still in view): c^v, AUC against clear frames, Avd (and a neutral face's) there, the
# same set for both modes. "mouth hidden" frames (issue 14, session 13): those where at least
# half the true lip vertices lie behind something nearer than them by 2 cm or have no depth
# reading at all (test_fit --mouth-hidden: the occluder measured against the truth, not from
# the detector); the AUC of
# c^v separating clear frames from them, c^v on the windows' frames with the mouth wholly in
# view and their share right, and the Brier score of c^v against "right and in view"
# (fit_summary.py). Also mlfit's CPU ms per frame (--stats).
# FIT_OPTS="..." adds mlfit options to every fit (to measure an option against the defaults).
# Targets: issue 14 (RGB-D): clear Avd <= 0.18 cm, Cor >= 0.65, c^v >= 0.7 clear and <= 0.3
# occluded, AUC >= 0.97, covered Avd no worse than a neutral face's (<= 0.40 cm), <= 2.5 ms;
# issue 10 (colour-only): clear Avd <= 0.20 cm, Cor >= 0.6, c^v >= 0.7 clear, <= 0.3
# occluded, AUC >= 0.95. Then the same figures (fit-take-NAME-MODE; "covered" the middle of
# each window) on the fusion benchmarks' three held-out takes (scripts/make-take awb-hand,
# cathy-box, awb-far),
# and on the real GRID clips (fit-grid: tracked frames, mean c^v, target >= 0.7, and the
# Pearson r of the fitted lip opening with the detector's inner-lip gap: does the fitted mouth
# follow the real one). Skips (one JSON line) without the face models or ffmpeg.
set -euo pipefail
. "$(dirname "$0")/face-video.bash"
bench_face_video fit-heldout
prompts=${AVFACE_SHARED:-../shared}/speech/cmuarctic.data
[ -f "$prompts" ] || prompts=/work/shared/speech/cmuarctic.data
if [ ! -f "$prompts" ]; then
    echo '{"name":"fit-heldout","skipped":"no CMU ARCTIC prompts (shared/speech/cmuarctic.data)"}'
    exit 0
fi
BD=${BUILD:-build}
make -s BUILD="$BD" "$BD/tests/test_fit" >&2 || [ -x "$BD/tests/test_fit" ]
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
rec=$tmp/rec
"$B/avsynth" -q --out "$rec" --count 3 --seed 5101 --render --yaw 35 --occlude 4:6 --voice awb \
    --prompts "$prompts" --first 1080
fov=$(python3 -c "import json, math; c = json.load(open('$rec/camera.json')); print(2 * math.degrees(math.atan(c['width'] / 2 / c['fx'])))")
ffmpeg -loglevel error -y -framerate 30 -i "$rec/color/%06d.png" -i "$rec/audio.wav" \
    -c:v libx264 -crf 28 -pix_fmt yuv420p "$tmp/take.mp4"
# summary PF NAME CPU_MS COVERED(T0:T1 or -) HIDDEN: one JSON line from test_fit --frames output
# (scripts/bench.d/fit_summary.py).
summary() {
    python3 scripts/bench.d/fit_summary.py "$@"
}
# hidden_times LANDMARKS OUT: the times (s) of the frames whose RGB-D landmarks have at least
# 20 of the 40 lip points zeroed by facemark's depth test.
hidden_times() {
    "$B/framecat" --json --only LANDMARKS "$1" | python3 scripts/bench.d/hidden_lips.py >"$2"
}
"$BD/tests/test_fit" --mouth-hidden "$rec" >"$tmp/mh"
for mode in rgbd colour; do
    if [ $mode = rgbd ]; then
        "$B/kinect-grab" --replay "$rec" | "$B/facemark" >"$tmp/lm"
        hidden_times "$tmp/lm" "$tmp/hidden"
        opt=""
    else
        "$B/kinect-grab" --replay "$tmp/take.mp4" --fov "$fov" 2>/dev/null | "$B/facemark" >"$tmp/lm"
        opt="--no-depth"
    fi
    "$B/mlfit" $opt ${FIT_OPTS:-} --drop-input --stats <"$tmp/lm" >"$tmp/fit" 2>"$tmp/stats"
    cpu=$(sed -n 's/.*fit \([0-9.]*\) ms per frame.*/\1/p' "$tmp/stats")
    "$BD/tests/test_fit" --frames "$rec" "$tmp/fit" 4:6 >"$tmp/pf"
    summary "$tmp/pf" "fit-heldout-640x480-$mode" "${cpu:-0}" 4.6:5.4 "$tmp/hidden" "$tmp/mh"
done

# The held-out fusion takes (scripts/make-take: awb-hand, cathy-box, awb-far; identities,
# voice and prompts never tuned on), both modes, the occlusion window from recording.txt
# (it includes the occluder's entry and exit, when the mouth is still visible).
# TAKES="name ..." (default the three above) picks takes under TAKE_ROOT (default
# $AVFACE_TAKES or build/bench/takes): a take that exists there is used as it is (e.g. the
# lead's new held-out takes, alt-*), one that does not is made by scripts/make-take.
takes=${TAKE_ROOT:-${AVFACE_TAKES:-build/bench/takes}}
for k in ${TAKES:-awb-hand cathy-box awb-far}; do
    d=$takes/$k
    if ! { [ -s "$d/take.mp4" ] && [ -s "$d/truth.frames" ]; }; then
        scripts/make-take "$k" "$d" >&2 || { echo "{\"name\":\"fit-take-$k\",\"skipped\":\"make-take failed\"}"; continue; }
    fi
    occ=$(awk '$1 == "occlude" {printf "%s%s:%s", s, $2, $3; s = ","}' "$d/recording.txt")
    # covered: the middle of each window (u 0.3-0.7 of its pass, cmd/avsynth/video.c's
    # occluder_offset holds it over the mouth there), as 4.6:5.4 of 4:6 above
    mid=$(awk '$1 == "occlude" {printf "%s%.4f:%.4f", s, $2 + 0.3 * ($3 - $2), $2 + 0.7 * ($3 - $2); s = ","}' "$d/recording.txt")
    "$BD/tests/test_fit" --mouth-hidden "$d" >"$tmp/mh"
    for mode in rgbd colour; do
        if [ $mode = rgbd ]; then
            "$B/kinect-grab" --replay "$d" | "$B/facemark" >"$tmp/lm"
            hidden_times "$tmp/lm" "$tmp/hidden"
            "$B/mlfit" ${FIT_OPTS:-} --drop-input <"$tmp/lm" >"$tmp/fit"
        else
            "$B/kinect-grab" --replay "$d/take.mp4" --fov "$(cat "$d/fov.txt")" 2>/dev/null |
                "$B/facemark" | "$B/mlfit" --no-depth ${FIT_OPTS:-} --drop-input >"$tmp/fit"
        fi
        "$BD/tests/test_fit" --frames "$d" "$tmp/fit" "$occ" >"$tmp/pf"
        summary "$tmp/pf" "fit-take-$k-$mode" 0 "${mid:--}" "$tmp/hidden" "$tmp/mh"
    done
done

# Real GRID clips (no 3D truth), colour-only: frames tracked, mean c^v, and whether the
# fitted mouth follows the real one: Pearson r of the fitted lip opening (aveval's inner-lip
# pair on the FIT lip vector) with the detector's inner-lip gap (MediaPipe points 13, 14, px).
shared=${AVFACE_SHARED:-../shared}
[ -d "$shared/av-real" ] || shared=/work/shared
for clip in "$shared"/av-real/*.mpg; do
    [ -f "$clip" ] || continue
    c=$(basename "$clip" .mpg)
    "$B/kinect-grab" --replay "$clip" 2>/dev/null | "$B/facemark" >"$tmp/glm"
    "$B/mlfit" --no-depth ${FIT_OPTS:-} --drop-input <"$tmp/glm" >"$tmp/gfit"
    "$B/aveval" --type fit --reference "$tmp/gfit" --csv "$tmp/g.csv" <"$tmp/gfit" >/dev/null
    cat "$tmp/glm" "$tmp/gfit" | "$B/framecat" --json --only LANDMARKS,FIT >"$tmp/g.json"
    python3 - "$c" "$tmp/g.json" "$tmp/g.csv" <<'PY'
import csv, json, sys
lm, fits = {}, []
for l in open(sys.argv[2]):
    j = json.loads(l)
    if j['type'] == 'LANDMARKS' and j['n_points'] == 468:
        lm[j['t_us']] = j['points'][2 * 14 + 1] - j['points'][2 * 13 + 1]
    elif j['type'] == 'FIT':
        fits.append(j)
opening = {int(r['t_us']): float(r['open_est_cm']) for r in csv.DictReader(open(sys.argv[3]))}
pairs = [(lm[t], opening[t]) for t in opening if t in lm]
def r(p):
    n = len(p); mx = sum(a for a, _ in p) / n; my = sum(b for _, b in p) / n
    sxy = sum((a - mx) * (b - my) for a, b in p)
    sxx = sum((a - mx) ** 2 for a, _ in p); syy = sum((b - my) ** 2 for _, b in p)
    return sxy / (sxx * syy) ** .5 if sxx > 0 and syy > 0 else None
tr = [f for f in fits if f['tracked']]
print(json.dumps({'name': 'fit-grid', 'clip': sys.argv[1], 'frames': len(fits), 'tracked': len(tr),
                  'c_visual_mean': round(sum(f['c_visual'] for f in fits) / max(1, len(fits)), 3),
                  'r_fitted_opening_vs_detector_gap': None if len(pairs) < 3 else round(r(pairs), 3)}))
PY
done
