# Program tests for view: the pass-through, the headless MP4 (pictures and sound), what the
# pictures show (input, landmarks, the mesh over the face, the bars, the animated face), the
# window under Xvfb (a screenshot), and the one-line errors.
. "$(dirname "$0")/lib.sh"

expect_ok help -- "$BIN/view" --help
check help_usage grep -q '^Usage: view' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$BIN/view" --bogus
expect_error no_window_no_out 2 "give --out" -- "$BIN/view" --no-window
expect_error bad_size 2 "--size wants WxH" -- "$BIN/view" --size 641x480 --out "$T/x.mp4"
expect_error size_odd 2 "--size wants WxH, even.*got '641x480': width 641 is odd" -- "$BIN/view" --size 641x480 --out "$T/x.mp4"
expect_error size_overflow 2 "got '99999999999x2': width 99999999999 is over 4096" -- "$BIN/view" --size 99999999999x2 --out "$T/x.mp4"
expect_error size_zero 2 "width 0 is below 16" -- "$BIN/view" --size 0x480 --out "$T/x.mp4"
expect_error size_garbage 2 "'640x480 ' is not WxH" -- "$BIN/view" --size "640x480 " --out "$T/x.mp4"
expect_error sound_without_out 2 "give --out" -- "$BIN/view" --sound "$T/none"
expect_error no_display 1 "no display.*--out FILE.mp4" -- env -u DISPLAY "$BIN/view"

model="$AVFACE_ROOT/data/face.model"
if [ ! -f "$model" ]; then skip view_with_model "no face model $model (make face-model)"; exit 0; fi
command -v ffmpeg >/dev/null && command -v ffprobe >/dev/null ||
    { skip view_mp4 "no ffmpeg/ffprobe (apt-get install ffmpeg)"; exit 0; }
ni=$("$BIN/mlshape" --list -m "$model" | awk '$1 == "id" && NF == 2 {print $2; exit}')
ne=$("$BIN/mlshape" --list -m "$model" | awk '$1 == "exp" && NF == 2 {print $2; exit}')

# Six video times at 30 fps, 320x240 blue COLOR, three landmarks (the third of low
# confidence), a tracked FIT 55 cm in front of the camera with c^v 0.8, MOUTH c^a 0.3,
# PSPP silence 0.25, FACE, and 440 Hz sound; written by the independent Python writer.
PYTHONPATH="$AVFACE_ROOT/tests" python3 - "$T/in" "$ni" "$ne" <<'EOF'
import math, struct, sys
from frames import frame, audio, end
out, ni, ne = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
W, H = 320, 240
def color(t):
    return struct.pack('<II4f', W, H, 262.5, 262.5, 160, 120) + bytes([20, 40, 200]) * (W * H)
def landmarks():
    pts = [60, 40, 260, 40, 160, 200]
    return struct.pack('<If4fI', 0, 1.0, 40, 20, 240, 200, 3) + struct.pack('<6f', *pts) + \
        struct.pack('<3f', 1.0, 1.0, 0.2)
def pose():
    return struct.pack('<4f3f', 1, 0, 0, 0, 0, -2, -55)
def fit():
    return struct.pack('<I', 1) + pose() + struct.pack('<ff', 0.8, 0.1) + \
        struct.pack('<I%df' % ni, ni, *([0.0] * ni)) + struct.pack('<I%df' % ne, ne, *([0.0] * ne)) + \
        struct.pack('<I', 0)
def mouth():
    return struct.pack('<fffII', 0.3, 0.8, 1.0, 0, ne) + struct.pack('<%df' % ne, *([0.0] * ne))
def pspp():
    return struct.pack('<fI2f', 0.25, 2, 0.25, 0.75)
def face():
    return pose() + struct.pack('<I%df' % ne, ne, *([0.0] * ne))
fr, seq = [], 0
def add(kind, t, p):
    global seq
    fr.append(frame(kind, seq, t, p)); seq += 1
for k in range(6):
    t = k * 33333
    n0, n1 = round(t * 16000 / 1e6), round((k + 1) * 33333 * 16000 / 1e6)
    add('AUDIO', t, audio([0.3 * math.sin(2 * math.pi * 440 * (n0 + i) / 16000) for i in range(n1 - n0)]))
    add('COLOR', t, color(t)); add('LANDMARKS', t, landmarks()); add('FIT', t, fit())
    add('PSPP', t + 2500, pspp()); add('MOUTH', t, mouth()); add('FACE', t, face())
add('END', 6 * 33333, end(seq))
open(out, 'wb').write(b''.join(fr))
EOF

env -u DISPLAY "$BIN/view" --out "$T/v.mp4" <"$T/in" >"$T/pass" 2>"$T/err"
check mp4_exit_ok test $? -eq 0
check mp4_quiet test ! -s "$T/err"
check pass_through_identical cmp -s "$T/in" "$T/pass"
check no_temporaries bash -c "[ \$(ls '$T' | grep -c 'v.mp4.') -eq 0 ]"
ffprobe -v error -show_entries stream=codec_type,codec_name,width,height,nb_frames,sample_rate \
    -of compact=p=0 "$T/v.mp4" >"$T/probe" 2>&1
check mp4_video grep -q '^codec_name=h264|codec_type=video|width=640|height=296|.*nb_frames=6$' "$T/probe"
check mp4_sound grep -q '^codec_name=aac|codec_type=audio|sample_rate=16000' "$T/probe"
# the sound is the stream's: its loudest frequency is the 440 Hz tone
ffmpeg -v error -i "$T/v.mp4" -f f32le -ac 1 -ar 16000 "$T/sound.raw"
check mp4_sound_is_the_tone python3 -c "
import array, cmath, math
a = array.array('f', open('$T/sound.raw', 'rb').read())[1000:3000]
def mag(f): return abs(sum(x * cmath.exp(-2j * math.pi * f * i / 16000) for i, x in enumerate(a)))
assert len(a) == 2000 and mag(440) > 20 * mag(1000) and mag(440) > 100, (len(a), mag(440), mag(1000))
"
# picture 3: left the blue input with the mesh blended over the face and the landmarks,
# right the face drawn on a dark background, below the c^v bar filled to 0.8
ffmpeg -v error -i "$T/v.mp4" -vf "select=eq(n\,3)" -frames:v 1 -f rawvideo -pix_fmt rgb24 "$T/p3.rgb"
check picture_content python3 -c "
d = open('$T/p3.rgb', 'rb').read()
W, H = 640, 296
assert len(d) == W * H * 3, len(d)
px = lambda x, y: d[3 * (y * W + x): 3 * (y * W + x) + 3]
near = lambda x, y, ok: any(ok(*px(x + i, y + j)) for i in range(-2, 3) for j in range(-2, 3))
blue = lambda r, g, b: b > 170 and r < 60 and g < 80
assert blue(*px(5, 5)) and blue(*px(315, 235)), (px(5, 5), px(315, 235))     # input, no face there
assert not blue(*px(160, 120)), px(160, 120)                                  # the mesh over the face
assert near(60, 40, lambda r, g, b: g > r + 60 and g > b), 'green landmark'   # confident point
assert near(160, 200, lambda r, g, b: r > g + 60 and r > b), 'red landmark'   # confidence 0.2
skin = sum(1 for y in range(240) for x in range(320, 640)
           if (lambda r, g, b: r > 120 and r > b + 30)(*px(x, y)))
dark = sum(1 for y in range(240) for x in range(320, 640) if max(px(x, y)) < 50)
assert 0.05 * 320 * 240 < skin < 0.5 * 320 * 240 and dark > 0.3 * 320 * 240, (skin, dark)
bw = (W - 20) // 4 - 10                     # c^v bar: x 10 .. 10 + bw, rows 262..274
y = 240 + 28
fill = lambda x: (lambda r, g, b: b > 180 and r < 130)(*px(x, y))
assert fill(10 + int(0.7 * bw)) and not fill(10 + int(0.9 * bw)), (px(10 + int(0.7 * bw), y), px(10 + int(0.9 * bw), y))
"
# Frames without COLOR: the panels take --size; FACE alone still draws the face.
"$BIN/framecat" --only FACE,END "$T/in" >"$T/face_only" 2>/dev/null
expect_ok face_only -- env -u DISPLAY "$BIN/view" --size 160x120 --out "$T/f.mp4" <"$T/face_only"
check face_only_size bash -c "ffprobe -v error -show_entries stream=width,height -of csv=p=0 '$T/f.mp4' | grep -qx '320,176'"

# Bad input: one line, exit 1, and the MP4 not left behind.
python3 -c "
import struct, sys
sys.path.insert(0, '$AVFACE_ROOT/tests')
from frames import frame
open('$T/bad_face', 'wb').write(frame('FACE', 0, 0, struct.pack('<4f3fI3f', 1, 0, 0, 0, 0, 0, -50, 3, 0, 0, 0)))
open('$T/nan_face', 'wb').write(frame('FACE', 0, 0, struct.pack('<4f3fI', float('nan'), 0, 0, 0, 0, 0, -50, $ne) + bytes(4 * $ne)))
"
expect_error wrong_n_exp 1 "3 expression weights, the model $ne" -- env -u DISPLAY "$BIN/view" --out "$T/b.mp4" <"$T/bad_face"
check bad_leaves_no_mp4 test ! -e "$T/b.mp4"
# the codec refuses the NaN field (lib/frame: numbers on a pipe are finite), naming it
expect_error nan_face 1 "FACE field rotation\[0\] is NaN" -- env -u DISPLAY "$BIN/view" --out "$T/b.mp4" <"$T/nan_face"
expect_error out_dir_missing 1 "/nonexistent/dir/v.mp4" -- env -u DISPLAY "$BIN/view" --out /nonexistent/dir/v.mp4 <"$T/in"
expect_error empty_stream 1 "input ended without END" -- env -u DISPLAY "$BIN/view" --out "$T/e.mp4" </dev/null
python3 -c "
import struct, sys
sys.path.insert(0, '$AVFACE_ROOT/tests')
from frames import frame, end
open('$T/end_only', 'wb').write(frame('END', 0, 0, end(0)))
"
# an END alone: passed through (view is a filter), then nothing to draw is the error
env -u DISPLAY "$BIN/view" --out "$T/e.mp4" <"$T/end_only" >"$T/eo.out" 2>"$T/eo.err"; rc=$?
check end_only_stream bash -c "[ $rc -eq 1 ] && grep -q '^view: .*no frames to draw' '$T/eo.err' && cmp -s '$T/end_only' '$T/eo.out'"
check empty_leaves_no_mp4 test ! -e "$T/e.mp4"

# The window: a real X server (Xvfb), the stream held open, a screenshot of the screen.
if ! command -v Xvfb >/dev/null || ! command -v xwd >/dev/null; then
    skip window_screenshot "no Xvfb/xwd (apt-get install xvfb x11-apps)"
    exit 0
fi
disp=:$((90 + RANDOM % 400))
Xvfb "$disp" -screen 0 800x400x24 -nolisten tcp >/dev/null 2>&1 &
xpid=$!
trap 'kill $xpid 2>/dev/null; rm -rf "$T"' EXIT
k=0; while [ ! -e "/tmp/.X11-unix/X${disp#:}" ] && [ $k -lt 100 ]; do sleep 0.05; k=$((k + 1)); done
# The frames as a camera delivers them (a video time every 0.1 s, timestamps going on) until
# a screenshot shows the window's face (a loaded machine may take seconds to open it), then END.
cat >"$T/feed.py" <<'EOF'
import os, struct, sys, time
from frames import frame, end
d = open(sys.argv[1], 'rb').read()
groups, cur, i = [], [], 0
while i < len(d):
    ftype, n = struct.unpack('<HI', d[i + 6:i + 12])  # header: magic, version, type, length
    t = struct.unpack('<q', d[i + 24:i + 32])[0]
    if ftype != 12:
        cur.append((ftype, t, d[i + 32:i + 32 + n]))
    if ftype == 9:  # a FACE ends a video time
        groups.append(cur)
        cur = []
    i += 32 + n
fed, seq, k, t0 = open(sys.argv[2], 'wb'), 0, 0, time.time()
while not os.path.exists(sys.argv[3]) and time.time() - t0 < 60:
    for ftype, t, p in groups[k % len(groups)]:
        b = frame(ftype, seq, t + (k // len(groups)) * len(groups) * 33333, p)
        sys.stdout.buffer.write(b)
        fed.write(b)
        seq += 1
    sys.stdout.flush()
    k += 1
    time.sleep(0.1)
b = frame('END', seq, (k + 1) * 33333, end(seq))
sys.stdout.buffer.write(b)
fed.write(b)
EOF
cat >"$T/shot.py" <<'EOF'
import struct, sys
d = open(sys.argv[1], 'rb').read()
h = struct.unpack('>25I', d[:100])
hsize, w, hh, bpp, bpl, ncolors = h[0], h[4], h[5], h[11], h[12], h[19]
pix = d[hsize + 12 * ncolors:]
assert bpp in (24, 32), bpp
step = bpp // 8
skin = blue = 0
for y in range(0, hh, 2):
    for x in range(0, w, 2):
        b, g, r = pix[y * bpl + step * x: y * bpl + step * x + 3]  # ZPixmap, LSB first: B G R
        skin += r > 120 and r > b + 30 and g > 60
        blue += b > 170 and r < 60 and g < 80
# the window's two panels: the blue input and a face's worth of skin
sys.exit(0 if blue > 2000 and skin > 500 else 1)
EOF
PYTHONPATH="$AVFACE_ROOT/tests" python3 "$T/feed.py" "$T/in" "$T/fed" "$T/shot.done" |
    DISPLAY=$disp XDG_RUNTIME_DIR=$T "$BIN/view" >"$T/wpass" 2>"$T/werr" &
vpid=$!
shown=1
for k in $(seq 1 80); do
    sleep 0.5
    DISPLAY=$disp xwd -root -silent >"$T/screen.xwd" 2>/dev/null || continue
    python3 "$T/shot.py" "$T/screen.xwd" && { shown=0; break; }
done
touch "$T/shot.done"
wait $vpid
vrc=$?
check window_shows_face test $shown -eq 0
check window_exit_ok test $vrc -eq 0
check window_pass_through cmp -s "$T/fed" "$T/wpass"
check window_quiet bash -c "! grep -v '^$' '$T/werr' | grep -q ."
