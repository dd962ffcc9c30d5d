#!/usr/bin/env bash
# Live capture through lib/capture on the scripted fake devices (no hardware here): a
# 10-minute session of a 30 fps camera (64x48 YUYV, small so the pipe is not the bottleneck)
# and a microphone whose clock runs 300 ppm fast, on the virtual clock. Reports frames lost
# (COLOR against 30 x 600), frames out of order, audio samples against 16 kHz x 600 s, the
# largest audio stamp error against the card's true sample times (drift corrected) and what
# nominal-rate stamps would be off by, and the wall-clock throughput of the merge loop. Then
# --record of 20 s of a fake Kinect (640x480 COLOR + DEPTH) and its replay: ms per frame pair
# recorded and whether the replay is byte-identical. One JSON line each.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
BIN=${BIN:-bin}
if [ ! -x "$BIN/kinect-grab" ]; then
    echo '{"name":"capture-fake-10min","error":"no kinect-grab"}'
    exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
start=$(date +%s.%N)
AVFACE_FAKE_DEVICES='v4l2,alsa:+300' "$BIN/kinect-grab" --device /dev/video0 --device alsa:hw:0 \
    --size 64x48 --duration 600 >"$tmp/s.frames"
end=$(date +%s.%N)
python3 - "$tmp/s.frames" "$start" "$end" <<'PY'
import json, struct, sys
d = open(sys.argv[1], "rb").read(); o = 0
n = {}; last = -1; reordered = 0; samples = 0; worst = 0.0
rate = 16000 * (1 + 300e-6)
while o + 32 <= len(d):
    typ, ln = struct.unpack_from("<HI", d, o + 6); t, = struct.unpack_from("<q", d, o + 24)
    if typ != 6:  # END's t is the stream's end
        if t < last: reordered += 1
        last = t
    if typ == 1:
        worst = max(worst, abs(t - samples / rate * 1e6))
        samples += struct.unpack_from("<I", d, o + 36)[0]
    n[typ] = n.get(typ, 0) + 1; o += 32 + ln
wall = float(sys.argv[3]) - float(sys.argv[2])
frames = sum(n.values())
print(json.dumps({"name": "capture-fake-10min", "color_frames": n.get(4, 0),
                  "color_lost": 30 * 600 - n.get(4, 0), "reordered": reordered,
                  "audio_samples": samples, "audio_samples_expected": round(rate * 600),
                  "audio_stamp_max_error_us": round(worst, 1),
                  "nominal_rate_stamp_error_us": round(samples / 16000 * 1e6 - samples / rate * 1e6),
                  "frames_per_s_wall": round(frames / wall), "wall_s": round(wall, 2)}))
PY
start=$(date +%s.%N)
AVFACE_FAKE_DEVICES='kinect,alsa' "$BIN/kinect-grab" --duration 20 --record "$tmp/rec" >"$tmp/live.frames"
end=$(date +%s.%N)
"$BIN/kinect-grab" --replay "$tmp/rec" >"$tmp/replay.frames"
same=false
cmp -s "$tmp/live.frames" "$tmp/replay.frames" && same=true
pairs=$(grep -vc '^#' "$tmp/rec/video.txt")
python3 -c "
import json
print(json.dumps({'name': 'capture-record-kinect', 'pairs': $pairs,
                  'ms_per_pair_recorded': round(($end - $start) * 1000 / $pairs, 1),
                  'replay_identical': '$same' == 'true'}))"
