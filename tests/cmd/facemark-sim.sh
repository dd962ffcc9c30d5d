# Program tests for facemark-sim (the simulated detector, once facemark --simulate): --help,
# usage errors, a recording's missing or escaping truth files, a missing model; then a tiny
# avsynth recording: one LANDMARKS per COLOR right after its DEPTH, 68 points with score 1,
# deterministic for a seed, no face for a camera that does not see it (the accuracy is
# tests/unit/test_fit.c's).
. "$(dirname "$0")/lib.sh"

expect_ok help -- "$BIN/facemark-sim" --help
check help_usage grep -q '^Usage: facemark-sim \[options\] DIR' "$T/out"
check help_benchmark_mode grep -q 'BENCHMARK / ISOLATION MODE' "$T/out"
check help_options bash -c "grep -q '^  --noise-px S ' '$T/out' && grep -q '^  -m, --model FILE ' '$T/out'"
expect_error no_dir 2 "no recording directory given" -- "$BIN/facemark-sim"
expect_error two_dirs 2 "unexpected argument 'b'" -- "$BIN/facemark-sim" a b
expect_error needs_value 2 "option '--seed' needs a value" -- "$BIN/facemark-sim" "$T" --seed
expect_error bad_noise 2 "noise-px" -- "$BIN/facemark-sim" "$T" --noise-px -1
expect_error bad_min_visible 2 "min-visible 69 is out of range" -- "$BIN/facemark-sim" "$T" --min-visible 69
expect_error bad_option 2 "unknown option '--points'" -- "$BIN/facemark-sim" "$T" --points 68
expect_error missing_truth 1 "(truth.frames|identity.txt)" -- "$BIN/facemark-sim" /nonexistent/rec
# The recording's truth files are read through lib/recording: a symlink out of it is refused.
mkdir -p "$T/outside" "$T/linked"
: >"$T/outside/identity.txt"
ln -s "$T/outside/identity.txt" "$T/linked/identity.txt"
expect_error truth_symlink_out 1 "identity.txt" -- "$BIN/facemark-sim" "$T/linked"
check truth_symlink_out_says_why grep -qiE "outside|leaves|inside" "$T/err"
expect_error missing_model 1 "/nonexistent.model" -- "$BIN/facemark-sim" "$T" -m /nonexistent.model

model="$AVFACE_ROOT/data/face.model"
if [ ! -f "$model" ]; then skip recording "no face model $model (make data/face.model)"; exit 0; fi
"$BIN/avsynth" -q --out "$T/rec" --count 1 --first 2 --render --size 160x120 --pause 0.3:0.4 \
    --identity-seed 3 >/dev/null 2>&1
"$BIN/kinect-grab" --replay "$T/rec" >"$T/in"
"$BIN/facemark-sim" "$T/rec" <"$T/in" >"$T/o1" 2>"$T/err"
check exit_ok test $? -eq 0 -a ! -s "$T/err"
"$BIN/framecat" --count "$T/o1" >"$T/cnt"
nc=$(awk '$1 == "COLOR" {print $2}' "$T/cnt"); nl=$(awk '$1 == "LANDMARKS" {print $2}' "$T/cnt")
check one_landmarks_per_colour test -n "$nc" -a "$nc" = "$nl"
check passes_audio_depth bash -c "grep -q '^AUDIO' '$T/cnt' && grep -q '^DEPTH $nc' '$T/cnt'"
# the input passes through unchanged: without the LANDMARKS frames, the output is the input
check passes_input_unchanged cmp -s <("$BIN/framecat" --drop LANDMARKS "$T/o1") "$T/in"
# each LANDMARKS frame right after the DEPTH frame that follows its COLOR frame, same time
check order python3 -c "
import json, sys
prev = []
for l in open(sys.argv[1]):
    o = json.loads(l)
    if o['type'] == 'LANDMARKS':
        assert prev[-2:] == [('COLOR', o['t_us']), ('DEPTH', o['t_us'])], prev[-2:]
        assert o['point_set'] == 0 and o['score'] == 1 and o['n_points'] == 68
    prev.append((o['type'], o['t_us']))
" <("$BIN/framecat" --json "$T/o1")
# identity.txt (lib/model ml_identity_read_fp): a NaN weight is refused, with its line
cp -r "$T/rec" "$T/nanrec"
sed -i '3s/.*/nan/' "$T/nanrec/identity.txt"
expect_error identity_nan 1 "identity.txt' line 3: want one identity weight .*, got 'nan'" -- bash -c '"$1" "$2" <"$3"' _ \
    "$BIN/facemark-sim" "$T/nanrec" "$T/in"
"$BIN/facemark-sim" "$T/rec" <"$T/in" >"$T/o2"
check deterministic cmp -s "$T/o1" "$T/o2"
"$BIN/facemark-sim" "$T/rec" --seed 2 <"$T/in" >"$T/o3"
check seed_changes_noise bash -c "! cmp -s '$T/o1' '$T/o3'"
# a camera that does not see the face (principal point far off), no DEPTH: score 0, no points
PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys, struct
from frames import *
def color(cx):
    return struct.pack('<II4f', 16, 12, 13.1, 13.1, cx, 6) + bytes(16 * 12 * 3)
sys.stdout.buffer.write(frame('COLOR', 0, 0, color(-5000)) + frame('COLOR', 1, 33333, color(8)) + frame('END', 2, 33333, end(2)))" >"$T/off"
"$BIN/facemark-sim" "$T/rec" --min-visible 1 <"$T/off" >"$T/o4"
check off_view_exit test $? -eq 0
"$BIN/framecat" --json "$T/o4" >"$T/o4.json"
check off_view_order bash -c "[ \"\$(grep -o '\"type\":\"[A-Z]*\"' '$T/o4.json' | tr '\n' ' ')\" = '\"type\":\"COLOR\" \"type\":\"LANDMARKS\" \"type\":\"COLOR\" \"type\":\"LANDMARKS\" \"type\":\"END\" ' ]"
check off_view_no_face grep -q '"type":"LANDMARKS","seq":1,"t_us":0,"point_set":0,"score":0,.*"n_points":0' "$T/o4.json"
check in_view_face grep -q '"type":"LANDMARKS","seq":3,"t_us":33333,"point_set":0,"score":1,.*"n_points":68' "$T/o4.json"
# a bad COLOR frame (NaN focal length): one line naming the frame and the field, no stdout
PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys, struct
from frames import *
sys.stdout.buffer.write(frame('COLOR', 0, 0, struct.pack('<II4f', 16, 12, float('nan'), 13.1, 8, 6) + bytes(16 * 12 * 3)) + frame('END', 1, 0, end(1)))" >"$T/bad"
expect_error bad_intrinsics 1 "input frame 0: bad COLOR frame.*fx is NaN" -- bash -c '"$1" "$2" <"$3"' _ \
    "$BIN/facemark-sim" "$T/rec" "$T/bad"
