#!/usr/bin/env bash
# The alt- held-out takes (scripts/make-take alt-hand, alt-box): actors with another
# coarticulation model (avsynth --coart gestural), speaking style and look than every
# database actor and every other take; held-out prompts and real held-out speech. Never tuned
# on. Per take x camera (RGB-D as rendered; colour-only from take.mp4, H.264, as a webcam
# delivers it) x mode, one line per aveval segment (all, clear, occluded, silent, extreme):
#   {"name":"alt-take","take":T,"camera":C,"mode":M,"segment":S,"frames":N,"avd_cm":..,"cor":..}
# modes: visual-only (lipregress --visual-only --tuned | compose: mlfit's own mouth, the
# same figures as scoring its FIT frames), visual-knn, fused (lipregress --tuned | compose,
# what the demo runs), audio-only (--audio-only --tuned). The pipeline commands of fusion.sh.
# ALT_TAKES may name other takes too (e.g. awb-hand) to compare with the same binaries.
# Environment: ALT_TAKES (default "alt-hand alt-box"), ALT_WORK (default build/bench/alt).
# About 10 minutes on 2 cores once the takes exist (each take's render: ~5 min).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
export OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
[ -s build/models/face_landmark.tflite ] || . scripts/bench.d/needs.bash
needs_models alt-take || exit 0
scripts/build-avdb >&2
W=${ALT_WORK:-build/bench/alt}
mkdir -p "$W"
read -r -a takes <<<"${ALT_TAKES:-alt-hand alt-box}"
for t in "${takes[@]}"; do
    d=build/bench/takes/$t
    scripts/make-take "$t" "$d" >&2
    for cam in rgbd colour; do
        if [ $cam = rgbd ]; then
            "$B/kinect-grab" --replay "$d" | "$B/facemark" | "$B/mlfit" --drop-input |
                "$B/plp-extract" | "$B/dnn-pspp" >"$W/$t-$cam.front"
        else
            "$B/kinect-grab" --replay "$d/take.mp4" --fov "$(cat "$d/fov.txt")" 2>/dev/null |
                "$B/facemark" | "$B/mlfit" --no-depth --drop-input | "$B/plp-extract" |
                "$B/dnn-pspp" >"$W/$t-$cam.front"
        fi
        ev=("$B/aveval" --truth "$d/truth.frames" --recording "$d" --json)
        for m in visual-only visual-knn fused audio-only; do
            o=(--tuned); [ $m != fused ] && o+=("--$m")
            "$B/lipregress" "${o[@]}" <"$W/$t-$cam.front" | "$B/compose" | "${ev[@]}" >"$W/$t-$cam-$m.json"
        done
        for m in visual-only visual-knn fused audio-only; do
            python3 -c '
import json, sys
t, c, m = sys.argv[2:5]
for l in open(sys.argv[1]):
    j = json.loads(l)
    print(json.dumps({"name": "alt-take", "take": t, "camera": c, "mode": m,
                      "segment": j["segment"], "frames": j["frames"],
                      "avd_cm": j.get("avd_cm"), "cor": j.get("cor")}))' \
                "$W/$t-$cam-$m.json" "$t" "$cam" "$m"
        done
    done
done
