# Sourced (not run: scripts/bench runs only *.sh) by the bench.d scripts that run the face
# detector on video takes: fit-heldout.sh, fit-lmscale.sh, occlusion.sh.
# bench_face_video NAME: cd to the tree's root (AVFACE_ROOT, exported), set B (the programs,
# $BIN or bin) and models ($AVFACE_MODELS or build/models); without the face models or ffmpeg,
# print NAME's one skip line and exit 0.
bench_face_video() {
    cd "${AVFACE_ROOT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
    export AVFACE_ROOT=$PWD
    B=${BIN:-bin}
    models=${AVFACE_MODELS:-build/models}
    if [ ! -f "$models/face_landmark.tflite" ] || ! command -v ffmpeg >/dev/null; then
        echo "{\"name\":\"$1\",\"skipped\":\"no face models (scripts/fetch-face-models) or no ffmpeg\"}"
        exit 0
    fi
}
