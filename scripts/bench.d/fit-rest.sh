#!/usr/bin/env bash
# Mouth weights at rest (issue 10: "no expression weight stuck or biased, mean over a
# neutral-at-rest take <= 0.05 for every mouth shape"): a held-out avsynth actor (seed 5203,
# never tuned on) reads 2 prompts with 2.5 s pauses and no non-speech mouth motion, rendered
# 640x480; rest frames = the true lips within 0.045 cm of the neutral face's (avsynth's rest
# pose). Per mode (RGB-D recording; colour-only H.264 crf 28 with the camera's field of view),
# one JSON line: rest frames, the four largest mean fitted mouth/jaw weights over them, mean
# c^v and mouth Avd there. Skips without the face models or ffmpeg.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD
B=${BIN:-bin}
BD=${BUILD:-build}
models=${AVFACE_MODELS:-build/models}
prompts=${AVFACE_SHARED:-../shared}/speech/cmuarctic.data
[ -f "$prompts" ] || prompts=/work/shared/speech/cmuarctic.data
if [ ! -f "$models/face_landmark.tflite" ] || ! command -v ffmpeg >/dev/null || [ ! -f "$prompts" ]; then
    echo '{"name":"fit-rest","skipped":"no face models, ffmpeg or CMU ARCTIC prompts"}'
    exit 0
fi
make -s BUILD="$BD" "$BD/tests/test_fit" >&2 || [ -x "$BD/tests/test_fit" ]
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
rec=$tmp/rec
"$B/avsynth" -q --out "$rec" --count 2 --seed 5203 --identity-seed 5203 --render --pause 2.5:2.6 \
    --no-silent-motion --voice awb --prompts "$prompts" --first 1090
fov=$(python3 -c "import json, math; c = json.load(open('$rec/camera.json')); print(2 * math.degrees(math.atan(c['width'] / 2 / c['fx'])))")
ffmpeg -loglevel error -y -framerate 30 -i "$rec/color/%06d.png" -i "$rec/audio.wav" \
    -c:v libx264 -crf 28 -pix_fmt yuv420p "$tmp/take.mp4"
for mode in rgbd colour; do
    if [ $mode = rgbd ]; then
        "$B/kinect-grab" --replay "$rec" | "$B/facemark" | "$B/mlfit" --drop-input >"$tmp/fit"
    else
        "$B/kinect-grab" --replay "$tmp/take.mp4" --fov "$fov" 2>/dev/null | "$B/facemark" |
            "$B/mlfit" --no-depth --drop-input >"$tmp/fit"
    fi
    "$BD/tests/test_fit" --frames "$rec" "$tmp/fit" >"$tmp/pf"
    "$B/framecat" --json --only FIT "$tmp/fit" >"$tmp/fit.json"
    python3 - "$tmp/pf" "$tmp/fit.json" "$mode" <<'PY'
import json, sys
lines = open(sys.argv[1]).read().splitlines()
names = lines[0].split()[9:]
rows = [l.split() for l in lines[1:] if l.strip()]
rest = {round(float(r[0]), 4): r for r in rows if int(r[1]) and float(r[7]) < 0.045}
fits = [f for f in map(json.loads, open(sys.argv[2])) if round(f['t_us'] / 1e6, 4) in rest]
n = len(fits)
mean = lambda a: sum(a) / len(a) if a else None
top = sorted(((mean([f['w_exp'][i] for f in fits]), nm) for i, nm in enumerate(names)
              if nm.startswith(('mouth', 'jaw'))), reverse=True)[:4] if n else []
print(json.dumps({'name': 'fit-rest-640x480-' + sys.argv[3], 'rest_frames': n,
                  'largest_mean_mouth_weights': [[nm, round(v, 3)] for v, nm in top],
                  'c_visual_rest': round(mean([f['c_visual'] for f in fits]), 3) if n else None,
                  'avd_rest_cm': round(mean([float(r[4]) for r in rest.values()]), 3) if n else None}))
PY
done
