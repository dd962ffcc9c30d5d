# Sourced by the visual-fit decisions (fit-colour11.sh, fit-refine12.sh, colour-front13.sh; not a
# benchmark itself: scripts/bench runs bench.d/*.sh only). The neutral-at-rest take of
# fit-rest.sh: a held-out avsynth actor (seed 5203, never tuned on) reading 2 prompts with 2.5 s
# pauses and no non-speech mouth motion, 640x480, and its colour video as a webcam delivers it
# (H.264 crf 28).
# rest_take DIR: renders it into DIR unless DIR/take.mp4 exists ($B = the programs); prints the
# camera's horizontal field of view (degrees, for kinect-grab --replay --fov).
rest_take() {
    local rec=$1 prompts=${AVFACE_SHARED:-../shared}/speech/cmuarctic.data
    [ -f "$prompts" ] || prompts=/work/shared/speech/cmuarctic.data
    if [ ! -s "$rec/take.mp4" ]; then
        rm -rf "$rec"
        "$B/avsynth" -q --out "$rec" --count 2 --seed 5203 --identity-seed 5203 --render \
            --pause 2.5:2.6 --no-silent-motion --voice awb --prompts "$prompts" --first 1090
        ffmpeg -loglevel error -y -framerate 30 -i "$rec/color/%06d.png" -i "$rec/audio.wav" \
            -c:v libx264 -crf 28 -pix_fmt yuv420p "$rec/take.mp4"
    fi
    python3 -c "import json, math, sys; c = json.load(open(sys.argv[1])); print(2 * math.degrees(math.atan(c['width'] / 2 / c['fx'])))" "$rec/camera.json"
}
