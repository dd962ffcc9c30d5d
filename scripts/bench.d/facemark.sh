#!/usr/bin/env bash
# The real landmark detector (facemark's default: MediaPipe face detector + 468-point face mesh,
# tracked) feeding mlfit (paper Sec. 5.1), issue 5's benchmark lines:
#  - on the avsynth test actor of scripts/bench.d/fit.sh (identity seed 11, 640x480, 3 prompts,
#    a hand over the mouth 2.0-3.0 s), for --points 68 (point set 0, iBUG through the map) and
#    --points 468 (point set 1), mlfit with depth and colour-only: found rate on the render,
#    landmark reprojection error (px, the 68 landmark vertices of the fitted vs the true mesh,
#    clear frames), mouth-vertex Avd (cm, clear frames), pose errors, c^v clear vs occluded
#    (build/tests/test_fit --eval, the same figures as fit.sh's simulated-detector lines);
#    facemark and mlfit ms per frame on one core (taskset -c 0): wall time (all frames - the
#    first frame) / (frames - 1), so model loading is excluded, decoding/passing frames is not;
#    and mlfit --stats's fit CPU ms per frame (the tracker alone, every FIT frame); both
#    mlfit figures the least of 3 runs;
#  - on each real GRID clip (../shared/av-real, no depth) through
#    `kinect-grab --replay clip.mpg | facemark | mlfit --no-depth`: found-and-tracked rate
#    (LANDMARKS with score > 0 per COLOR frame), fraction of FIT frames tracked, facemark ms.
# Targets (issue 5): reprojection <= 3 px, Avd <= 0.25 cm, facemark <= 15 ms per frame, found
# >= 98 % of the real clips' frames. Skips (one JSON line saying so) without the models.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD
B=${BIN:-bin}
models=${AVFACE_MODELS:-build/models}
if [ ! -f "$models/face_landmark.tflite" ]; then
    echo '{"name":"facemark-real","skipped":"no face models (scripts/fetch-face-models)"}'
    exit 0
fi
make -s build/tests/test_fit >&2 || [ -x build/tests/test_fit ]
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
ms() { local s e; s=$(date +%s%N); taskset -c 0 "$@" >/dev/null; e=$(date +%s%N); echo $(((e - s) / 1000)); }
# first_video IN OUT: the stream up to (not including) its second COLOR frame, and an END
first_video() { "$B/framecat" --head 1:COLOR "$1" >"$2"; }
# found FRAMES: "colour_frames found_frames" (LANDMARKS with score > 0)
found() {
    "$B/framecat" --json "$1" | python3 -c "
import json, sys
c = f = 0
for l in sys.stdin:
    o = json.loads(l)
    c += o['type'] == 'COLOR'
    f += o['type'] == 'LANDMARKS' and o['score'] > 0
print(c, f)"
}
# tracked FRAMES: "fit_frames tracked_frames"
tracked() {
    "$B/framecat" --json "$1" | python3 -c "
import json, sys
n = t = 0
for l in sys.stdin:
    o = json.loads(l)
    if o['type'] == 'FIT':
        n += 1; t += o['tracked']
print(n, t)"
}

rec=$tmp/rec
taskset -c 0 "$B/avsynth" -q --out "$rec" --count 3 --render --identity-seed 11 --occlude 2.0:3.0
"$B/kinect-grab" --replay "$rec" >"$tmp/in"
first_video "$tmp/in" "$tmp/in1"
for pts in 68 468; do
    all=$(ms "$B/facemark" --points $pts <"$tmp/in")
    one=$(ms "$B/facemark" --points $pts <"$tmp/in1")
    "$B/facemark" --points $pts <"$tmp/in" >"$tmp/lm"
    first_video "$tmp/lm" "$tmp/lm1"
    read -r nc nfound < <(found "$tmp/lm")
    for mode in rgbd colour; do
        opt=""; [ $mode = colour ] && opt="--no-depth"
        # mlfit's times, the least of 3 runs: on the shared 2-core machine one run's figure
        # moved by up to 40 % with the others' load (fit CPU 1.9 to 2.7 ms within minutes,
        # 468 points RGB-D, 1d56cc0)
        cpu="" fit_all="" fit_one=""
        for rep in 1 2 3; do
            "$B/mlfit" $opt --stats <"$tmp/lm" >"$tmp/fit" 2>"$tmp/stats"
            c=$(sed -n 's/.*fit \([0-9.]*\) ms per frame.*/\1/p' "$tmp/stats")
            # whole program on one core, as fit.sh's mlfit_ms_per_frame: (all - the first
            # frame) / (frames - 1), so loading the model is excluded, reading and writing
            # frames is not
            a=$(ms "$B/mlfit" $opt <"$tmp/lm")
            o=$(ms "$B/mlfit" $opt <"$tmp/lm1")
            cpu=$(awk -v x="$c" -v m="$cpu" 'BEGIN { print (m == "" || x + 0 < m + 0) ? x : m }')
            if [ -z "$fit_all" ] || [ "$a" -lt "$fit_all" ]; then fit_all=$a; fi
            if [ -z "$fit_one" ] || [ "$o" -lt "$fit_one" ]; then fit_one=$o; fi
        done
        fig=$(build/tests/test_fit --eval "$rec" "$tmp/fit" 2.0:3.0)
        awk -v p=$pts -v m=$mode -v f="$fig" -v a="$all" -v o="$one" -v n="$nc" -v k="$nfound" -v cpu="$cpu" -v fa="$fit_all" -v fo="$fit_one" 'BEGIN {
            sub(/^\{/, "", f);
            printf "{\"name\":\"fit-real-detector-640x480-%s-%s\",\"detector\":\"facemark --points %s\",\"found_rate\":%.4f,\"facemark_ms_per_frame\":%.3f,\"mlfit_ms_per_frame\":%.3f,\"mlfit_fit_cpu_ms_per_frame\":%.3f,%s\n",
                   p, m, p, k / n, (a - o) / (n - 1) / 1000, (fa - fo) / (n - 1) / 1000, cpu, f }'
    done
done

AV=${AV_REAL:-${AVFACE_SHARED:-../shared}/av-real}
[ -d "$AV" ] || AV=/work/shared/av-real
for clip in "$AV"/*.mpg; do
    [ -f "$clip" ] || { echo '{"name":"facemark-real-grid","skipped":"no GRID clips"}'; break; }
    name=$(basename "$clip" .mpg)
    "$B/kinect-grab" --replay "$clip" 2>/dev/null >"$tmp/g"
    first_video "$tmp/g" "$tmp/g1"
    all=$(ms "$B/facemark" --points 68 <"$tmp/g")
    one=$(ms "$B/facemark" --points 68 <"$tmp/g1")
    "$B/facemark" --points 68 <"$tmp/g" >"$tmp/glm"
    read -r nc nfound < <(found "$tmp/glm")
    "$B/mlfit" --no-depth <"$tmp/glm" >"$tmp/gfit"
    read -r nf nt < <(tracked "$tmp/gfit")
    "$B/facemark" --points 468 <"$tmp/g" | "$B/mlfit" --no-depth >"$tmp/gfit468"
    read -r nf4 nt4 < <(tracked "$tmp/gfit468")
    awk -v c="$name" -v n="$nc" -v k="$nfound" -v nf="$nf" -v nt="$nt" -v nf4="$nf4" -v nt4="$nt4" -v a="$all" -v o="$one" 'BEGIN {
        printf "{\"name\":\"facemark-real-grid-%s\",\"colour_frames\":%d,\"found_rate\":%.4f,\"mlfit_colour_tracked_rate_68\":%.4f,\"mlfit_colour_tracked_rate_468\":%.4f,\"facemark_ms_per_frame_360x288\":%.3f}\n",
               c, n, k / n, nt / nf, nt4 / nf4, (a - o) / (n - 1) / 1000 }'
done
