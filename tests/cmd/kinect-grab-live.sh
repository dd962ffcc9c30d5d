# Program tests for kinect-grab's live capture through the fakes (AVFACE_FAKE_DEVICES, see
# kinect-grab.sh): --record replaying frame for frame, the pixel formats (YUYV, MJPEG, Z16),
# the microphone's drift correction, and the merge of several devices.
. "$(dirname "$0")/lib.sh"
K="$BIN/kinect-grab" FC="$BIN/framecat"
export AVFACE_FAKE_DEVICES

# Frames of a raw stream (the header of lib/frame/frame.h, payloads of schemas/), for checks
# on pixels: framecat --json summarises images.
cat >"$T/frames.py" <<'PY'
import struct, sys
TYPES = {1: "AUDIO", 4: "COLOR", 5: "DEPTH"}
def frames(path):
    d = open(path, "rb").read(); o = 0
    while o + 32 <= len(d):
        typ, n = struct.unpack_from("<HI", d, o + 6)
        t, = struct.unpack_from("<q", d, o + 24)
        p = d[o + 32:o + 32 + n]; o += 32 + n
        k = TYPES.get(typ)
        if k in ("COLOR", "DEPTH"):
            w, h = struct.unpack_from("<II", p); fx, = struct.unpack_from("<f", p, 8)
            px = p[24:] if k == "COLOR" else struct.unpack_from("<%dH" % (w * h), p, 24)
            yield k, t, dict(w=w, h=h, fx=fx, px=px)
        elif k == "AUDIO":
            yield k, t, dict(n=struct.unpack_from("<I", p, 4)[0])
PY
# --record, then --replay: the same frames, byte for byte (images lossless, audio.txt keeps
# the chunk times, 16-bit samples exactly).
AVFACE_FAKE_DEVICES='kinect,alsa:+250' "$K" --duration 0.4 --record "$T/rec" >"$T/live.frames"
check kg_record_exit test $? -eq 0
check kg_record_layout test -s "$T/rec/camera.json" -a -s "$T/rec/video.txt" -a -s "$T/rec/audio.wav" -a -s "$T/rec/audio.txt"
"$K" --replay "$T/rec" >"$T/replay.frames"
check kg_record_replays_exactly cmp -s "$T/live.frames" "$T/replay.frames"
AVFACE_FAKE_DEVICES='v4l2:mjpeg' "$K" --device /dev/video0 --size 320x240 --duration 0.5 --record "$T/cam" >"$T/cam.frames"
check kg_record_no_depth grep -q "^0 [0-9]* color/000000.png -$" "$T/cam/video.txt"
check kg_record_no_sound test ! -e "$T/cam/audio.wav" -a ! -e "$T/cam/audio.txt"
"$K" --replay "$T/cam" >"$T/camr.frames"
check kg_record_webcam_exactly cmp -s "$T/cam.frames" "$T/camr.frames"
AVFACE_FAKE_DEVICES='kinect' expect_error kg_record_no_overwrite 1 "never overwritten" -- "$K" --duration 0.2 --record "$T/rec"
# A depth camera's Z16 node, alone (depth-only lines, colour '-', its intrinsics kept in its
# EXR) and beside a colour node and a microphone (each DEPTH paired with the COLOR of its time,
# else a line of its own): every frame recorded, replayed byte for byte. (Before, a DEPTH
# without a COLOR of its time was not recorded.)
AVFACE_FAKE_DEVICES='v4l2:z16' "$K" --device /dev/video0 --size 32x24 --duration 0.3 --no-audio \
    --record "$T/zrec" >"$T/zlive.frames"
check kg_record_z16_alone grep -q "^0 [0-9]* - depth/000000.exr$" "$T/zrec/video.txt"
"$K" --replay "$T/zrec" >"$T/zreplay.frames"
check kg_record_z16_replays_exactly cmp -s "$T/zlive.frames" "$T/zreplay.frames"
AVFACE_FAKE_DEVICES='v4l2,v4l2:z16,alsa' "$K" --device /dev/video0 --device /dev/video1 \
    --device alsa:default --size 32x24 --duration 0.5 --record "$T/mrec" >"$T/mlive.frames"
check kg_record_z16_beside_colour python3 -c "
import sys
rows = [l.split() for l in open('$T/mrec/video.txt') if l[0] != '#']
both = sum(r[2] != '-' and r[3] != '-' for r in rows)
colour = sum(r[2] != '-' and r[3] == '-' for r in rows)
depth = sum(r[2] == '-' and r[3] != '-' for r in rows)
# the fake nodes share one clock: frames of one time pair up, every one is kept
sys.exit(not (depth + both == 15 and colour + both == 15))"
"$K" --replay "$T/mrec" >"$T/mreplay.frames"
check kg_record_z16_colour_replays_exactly cmp -s "$T/mlive.frames" "$T/mreplay.frames"

# Pixel formats: the fake draws R = x*255/(w-1), G = y*255/(h-1), B = 8*frame; YUYV and MJPEG
# come back close to it (chroma subsampling, JPEG); Z16 depth exactly.
for fmt in yuyv:6 mjpeg:12; do
    f=${fmt%:*} tol=${fmt#*:}
    AVFACE_FAKE_DEVICES="v4l2:$f" "$K" --device v4l2:/dev/video0 --size 64x48 --duration 0.1 --fov 90 >"$T/$f.frames"
    python3 -c "
import sys; sys.path.insert(0, '$T'); from frames import frames
for k, t, c in frames('$T/$f.frames'):
    if k != 'COLOR': continue
    w, h, px = c['w'], c['h'], c['px']
    # frame 1 of the fake: B = 8 (the first frame is frame 0: B = 0)
    err = max(abs(px[3 * (y * w + x) + ch] - [x * 255 // (w - 1), y * 255 // (h - 1), 0][ch])
              for y in range(2, h - 2) for x in range(2, w - 2) for ch in range(3))
    ok = (w, h) == (64, 48) and abs(c['fx'] - 32) < 1e-3 and err <= $tol
    print('size', w, h, 'fx', c['fx'], 'max error', err); sys.exit(0 if ok else 1)
sys.exit(1)" >"$T/$f.chk"
    check "kg_format_$f" test $? -eq 0
    echo "# $f: $(cat "$T/$f.chk")"
done
AVFACE_FAKE_DEVICES='v4l2:z16' "$K" --device /dev/video0 --size 32x24 --duration 0.1 --no-audio >"$T/z.frames"
check kg_format_z16 python3 -c "
import sys; sys.path.insert(0, '$T'); from frames import frames
d = [c for k, t, c in frames('$T/z.frames') if k == 'DEPTH'][0]
want = tuple(0 if (x + y) % 17 == 0 else 600 + (x + y) % 400 for y in range(24) for x in range(32))
sys.exit(d['px'] != want)"

# The microphone's clock: a card 400 ppm fast over 120 s. Its stamps stay within 1 ms of the
# true capture times (nominal-rate stamps would drift 48 ms); the video is not stretched.
AVFACE_FAKE_DEVICES='alsa:+400' "$K" --device alsa:hw:0 --duration 120 >"$T/drift.frames"
python3 -c "
import sys; sys.path.insert(0, '$T'); from frames import frames
rate = 16000 * (1 + 400e-6); idx = 0; worst = 0; nominal = 0
for k, t, a in frames('$T/drift.frames'):
    if k != 'AUDIO': continue
    worst = max(worst, abs(t - idx / rate * 1e6))
    nominal = max(nominal, abs(idx / 16000 * 1e6 - idx / rate * 1e6))
    idx += a['n']
print('worst %.0f us, nominal-rate stamps %.0f us, %d samples' % (worst, nominal, idx))
sys.exit(not (worst < 1000 and nominal > 40000))" >"$T/drift.chk"
check kg_drift_corrected test $? -eq 0
echo "# drift +400 ppm over 120 s: $(cat "$T/drift.chk")"

# Merged by time across sources: a colour node, a depth node and a microphone.
AVFACE_FAKE_DEVICES='v4l2,v4l2:z16,alsa' "$K" --device /dev/video0 --device /dev/video1 \
    --device alsa:default --size 32x24 --duration 0.5 >"$T/m.frames"
python3 -c "
import sys; sys.path.insert(0, '$T'); from frames import frames
f = list(frames('$T/m.frames')); n = {}
for k, t, c in f: n[k] = n.get(k, 0) + 1
ts = [t for k, t, c in f]
print(sorted(n.items()), 'ordered' if ts == sorted(ts) else 'UNORDERED')" >"$T/m.chk"
check kg_merge_three grep -qx "\[('AUDIO', 50), ('COLOR', 15), ('DEPTH', 15)\] ordered" "$T/m.chk"
