#!/usr/bin/env bash
# Does the MediaPipe face mesh's relative depth z carry the mouth's motion along the camera
# axis (issue 10)? The colour-only fit under-fits pucker, funnel and stretch even with every
# 2D landmark true (fit-lmoracle.sh's true_all); the mesh predicts a z per point that
# LANDMARKS frames drop. Per take, facemark's mesh (`facemark --mesh-trace`) on the take's
# colour against the true mesh (`test_fit --true-points3d DIR`), the lips' depth relative to
# the stable points over the clear frames: along the camera axis, along the head's forward
# axis (the mesh de-rotated by the true pose, and by its own rigid alignment), and that after
# removing what the 2D mouth shape predicts; correlation, slope, noise and jitter in mm
# (scripts/bench.d/fit_meshz.py says what each is). One JSON line per take, and with
# ORACLE=1 a second, "-oracle", with the true points projected in place of the mesh: the
# check of the measurement itself (every r near 1). SOURCE=mp4 (default: DIR/take.mp4 with
# DIR/fov.txt, the webcam case, as fit-heldout.sh's colour mode) or png (the lossless
# render, `kinect-grab --replay DIR`). TAKES="name ..." (default the held-out alt-hand
# alt-box awb-hand) under TAKE_ROOT (default $AVFACE_TAKES or build/bench/takes; a missing
# one is made by scripts/make-take), or TAKE_DIRS="dir ..." for any avsynth recordings with
# truth (e.g. build/fusion9/takes/n9-mid). Skips (one JSON line) without the face models or
# ffmpeg. About 30 s a take.
# Session 10's finding (held-out alt-hand, alt-box, awb-hand, n9-mid, n9b-gdim): not useful;
# the gate for a mesh-z fit term was r >= 0.5 along the head axis on two takes.
set -euo pipefail
. "$(dirname "$0")/face-video.bash"
. "$(dirname "$0")/fit-takes.bash"
bench_face_video fit-meshz
BD=${BUILD:-build}
make -s BUILD="$BD" "$BD/tests/test_fit" >&2 || [ -x "$BD/tests/test_fit" ]
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fit_take_dirs fit-meshz "alt-hand alt-box awb-hand"
src=${SOURCE:-mp4}
for d in "${dirs[@]}"; do
    k=$(basename "$d")
    if [ "$src" = png ]; then
        "$B/kinect-grab" --replay "$d" | "$B/facemark" --mesh-trace "$tmp/mesh" >/dev/null
    else
        "$B/kinect-grab" --replay "$d/take.mp4" --fov "$(cat "$d/fov.txt")" 2>/dev/null |
            "$B/facemark" --mesh-trace "$tmp/mesh" >/dev/null
    fi
    "$BD/tests/test_fit" --true-points3d "$d" >"$tmp/true"
    python3 scripts/bench.d/fit_meshz.py "fit-meshz-$k-$src" "$tmp/mesh" "$tmp/true" \
        "$d/recording.txt" "$d/camera.json"
    if [ "${ORACLE:-0}" = 1 ]; then
        python3 scripts/bench.d/fit_meshz.py "fit-meshz-$k-oracle" "$tmp/mesh" "$tmp/true" \
            "$d/recording.txt" "$d/camera.json" --oracle
    fi
done
