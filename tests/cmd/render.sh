# Program tests for render: FACE/FIT frames in, COLOR + DEPTH frames (or files) out.
. "$(dirname "$0")/lib.sh"

expect_ok help -- "$BIN/render" --help
check help_usage grep -q '^Usage: render' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$BIN/render" --bogus
expect_error bad_width 2 "width" -- "$BIN/render" --width 0
expect_error missing_model 1 "/nonexistent.model" -- "$BIN/render" -m /nonexistent.model
expect_error bad_png_dir 1 "not a directory" -- "$BIN/render" --png-dir /nonexistent/dir

model="$AVFACE_ROOT/data/face.model"
if [ ! -f "$model" ]; then skip render_with_model "no face model $model (make face-model)"; exit 0; fi
ne=$("$BIN/mlshape" --list -m "$model" | awk '$1 == "exp" && NF == 2 {print $2; exit}')
[ -n "$ne" ] || ne=53
# FACE frames (pose + weights) around an unrelated frame type, written by the Python writer.
mk() { PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys, struct
from frames import *
def face(ne, t):
    return struct.pack('<4f3fI', 1, 0, 0, 0, 0, -2, -55, ne) + struct.pack('<%df' % ne, *([0.0] * ne))
sys.stdout.buffer.write($1)" >"$2"; }
mk "frame('FACE',0,0,face($ne,0))+frame('AUDIO',1,10,audio([0.5]))+frame('FACE',2,33333,face($ne,1))+frame('END',3,33334,end(3))" "$T/in"
"$BIN/render" --width 160 --height 120 --fx 131.25 --fy 131.25 <"$T/in" >"$T/o1" 2>"$T/err"
check exit_ok test $? -eq 0
"$BIN/framecat" --count "$T/o1" >"$T/cnt"
check counts bash -c "[ \"\$(tr '\n' ' ' <'$T/cnt')\" = 'AUDIO 1 COLOR 2 DEPTH 2 FACE 2 END 1 ' ]"
"$BIN/framecat" --json "$T/o1" >"$T/json"
check order bash -c "[ \"\$(grep -o '\"type\":\"[A-Z]*\"' '$T/json' | tr '\n' ' ')\" = '\"type\":\"FACE\" \"type\":\"COLOR\" \"type\":\"DEPTH\" \"type\":\"AUDIO\" \"type\":\"FACE\" \"type\":\"COLOR\" \"type\":\"DEPTH\" \"type\":\"END\" ' ]"
check color_ts grep -q '"type":"COLOR","seq":5,"t_us":33333,"width":160,"height":120,"fx":131.25' "$T/json"
# the face is nearer than the 1500 mm wall: nearest reading a plausible nose tip at ~45 cm
check depth_range python3 -c "
import json
for l in open('$T/json'):
    o = json.loads(l)
    if o['type'] == 'DEPTH':
        d = o['depth_mm']
        assert 380 < d['min'] < 520 and d['max'] == 1500, d
"
"$BIN/render" --width 160 --height 120 --fx 131.25 --fy 131.25 <"$T/in" >"$T/o2"
check deterministic cmp -s "$T/o1" "$T/o2"
mkdir -p "$T/png" "$T/exr"
expect_ok files -- "$BIN/render" --width 160 --height 120 --png-dir "$T/png" --exr-dir "$T/exr" <"$T/in"
check files_written test -s "$T/png/000001.png" -a -s "$T/exr/000001.exr" -a ! -e "$T/png/000002.png"
"$BIN/framecat" --count "$T/out" >"$T/cnt2"
check files_no_frames bash -c "[ \"\$(tr '\n' ' ' <'$T/cnt2')\" = 'AUDIO 1 FACE 2 END 1 ' ]"
mk "frame('FACE',0,0,face(3,0))+frame('END',1,1,end(1))" "$T/bad"
expect_error wrong_n_exp 1 "3 expression weights, the model $ne" -- "$BIN/render" --width 32 --height 24 <"$T/bad"

# Sizes are checked before anything is allocated: the image must fit one 64 MiB COLOR frame.
expect_error size_over_frame 2 "'--width x --height' is 16384x16384 pixels: over the limit of one 64 MiB frame" -- "$BIN/render" --width 16384 --height 16384
expect_error size_just_over 2 "4730x4730 pixels: over the limit" -- "$BIN/render" --width 4730 --height 4730
# The codec's finiteness rule reaches render: a NaN weight or rotation is named, nothing written.
mk "frame('FACE',0,0,face($ne,0)[:36]+struct.pack('<f',float('nan'))+face($ne,0)[40:])+frame('END',1,1,end(1))" "$T/nanw"
expect_error nan_weight 1 "FACE field w_exp\\[1\\] is NaN" -- "$BIN/render" --width 32 --height 24 <"$T/nanw"
mk "frame('FACE',0,0,struct.pack('<f',float('inf'))+face($ne,0)[4:])+frame('END',1,1,end(1))" "$T/infq"
expect_error inf_rotation 1 "FACE field rotation\\[0\\] is \\+Inf" -- "$BIN/render" --width 32 --height 24 <"$T/infq"
# A stream without END: the frames before it rendered and written, then one line and exit 1.
mk "frame('FACE',0,0,face($ne,0))" "$T/noend"
"$BIN/render" --width 32 --height 24 <"$T/noend" >"$T/noend.out" 2>"$T/noend.err"
check no_end_exit1 test $? -eq 1
check no_end_message grep -qx 'render: stdin: byte [0-9]*: input ended without END (upstream stopped?) after 1 frames' "$T/noend.err"
check no_end_wrote_frames bash -c "'$BIN/framecat' --validate --partial '$T/noend.out' | grep -q '^valid: 3 frames'"
