#!/usr/bin/env bash
# Where the colour-only fit loses the mouth's scale (issue 10 item 1: on unfamiliar looks every
# fitted mouth weight is too small): the detector's lip contour against the truth's. Per take,
# on the clear frames (0.3 s or more from an occlusion window), the iBUG 68 landmarks that
# facemark gives on the take's H.264 colour (`kinect-grab --replay DIR/take.mp4 --fov |
# facemark --points 68`, each the mesh point the map names for it) against the true landmark
# vertices projected with the frame's intrinsics (`facemark-sim DIR --noise-px 0`
# on the recording): for the outer and inner mouth width (iBUG 48-54, 60-64),
# the outer and inner opening (51-57, 62-66) and, as controls that do not move with the mouth,
# the eye corners (36-45) and nose tip to chin (30-8), in pixels: the mean true and detected
# lengths, their ratio, the slope of the detected length on the true one over time (1 = the
# detector follows the motion at its scale; below 1 it compresses it) and the correlation.
# A slope well below 1 for the opening or the width on a take is scale the landmarks have lost
# before the fit sees them (mlfit cannot put it back: fitting more freely, --exp-reg-2d 0.2,
# only adds the detector's noise). One JSON line per take; TAKES="name ..." (default the
# held-out takes awb-hand cathy-box awb-far) under TAKE_ROOT (default $AVFACE_TAKES or
# build/bench/takes; a missing one is made by scripts/make-take), or TAKE_DIRS="dir ..." for
# any avsynth recordings with a take.mp4 and fov.txt (e.g. scripts/fit-takes' look-N).
# Skips (one JSON line) without the face models or ffmpeg.
set -euo pipefail
. "$(dirname "$0")/face-video.bash"
. "$(dirname "$0")/fit-takes.bash"
bench_face_video fit-lmscale
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fit_take_dirs fit-lmscale "awb-hand cathy-box awb-far"
for d in "${dirs[@]}"; do
    k=$(basename "$d")
    "$B/kinect-grab" --replay "$d" | "$B/facemark-sim" "$d" --noise-px 0 |
        "$B/framecat" --json --only LANDMARKS >"$tmp/true.json"
    "$B/kinect-grab" --replay "$d/take.mp4" --fov "$(cat "$d/fov.txt")" 2>/dev/null |
        "$B/facemark" --points 68 | "$B/framecat" --json --only LANDMARKS >"$tmp/det.json"
    python3 - "fit-lmscale-$k" "$tmp/true.json" "$tmp/det.json" "$d/recording.txt" <<'PY'
import json, math, sys
name, tpath, dpath, rpath = sys.argv[1:5]
def load(p):
    d = {}
    for l in open(p):
        j = json.loads(l)
        if j.get('n_points') == 68 and j['score'] > 0:
            d[j['t_us']] = j['points']
    return d
T, D = load(tpath), load(dpath)
occ = [(float(r[1]), float(r[2])) for r in (l.split() for l in open(rpath)) if r and r[0] == 'occlude']
feats = {'mouth_width_outer': (48, 54), 'mouth_width_inner': (60, 64),
         'mouth_open_outer': (51, 57), 'mouth_open_inner': (62, 66),
         'eye_corners': (36, 45), 'nose_chin': (30, 8)}
def length(p, a, b): return math.hypot(p[2 * a] - p[2 * b], p[2 * a + 1] - p[2 * b + 1])
ts = [t for t in sorted(T) if t in D and not any(a - 0.3 <= t / 1e6 <= b + 0.3 for a, b in occ)]
out = {'name': name, 'detector': 'facemark (468 points, iBUG stand-ins)', 'clear_frames': len(ts)}
for f, (a, b) in feats.items():
    tr = [length(T[t], a, b) for t in ts]; de = [length(D[t], a, b) for t in ts]
    if len(ts) < 3:
        out[f] = None; continue
    mt, md = sum(tr) / len(tr), sum(de) / len(de)
    sxy = sum((x - mt) * (y - md) for x, y in zip(tr, de))
    sxx = sum((x - mt) ** 2 for x in tr); syy = sum((y - md) ** 2 for y in de)
    out[f] = {'true_px': round(mt, 2), 'detected_px': round(md, 2), 'ratio': round(md / mt, 3),
              'slope': round(sxy / sxx, 3) if sxx > 0 else None,
              'r': round(sxy / math.sqrt(sxx * syy), 3) if sxx > 0 and syy > 0 else None}
print(json.dumps(out))
PY
done
