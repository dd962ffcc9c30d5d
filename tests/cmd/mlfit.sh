# Program tests for mlfit: --help, usage errors, missing inputs, frame plumbing (one FIT after
# each COLOR/LANDMARKS pair, pass-through, --drop-input, lost face) on a tiny avsynth
# recording through facemark-sim. Accuracy is tests/unit/test_fit.c's.
. "$(dirname "$0")/lib.sh"

expect_ok help -- "$BIN/mlfit" --help
check help_usage grep -q '^Usage: mlfit' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$BIN/mlfit" --bogus
expect_error needs_value 2 "needs a value" -- "$BIN/mlfit" --smooth
expect_error bad_iterations 2 "iterations" -- "$BIN/mlfit" --iterations 0
# point set 3's eyeBlink mapping: full below start, values in range
expect_error blink_order 2 "--blink-full 0.9 must be below --blink-start 0.8" -- "$BIN/mlfit" --blink-full 0.9
expect_error blink_open_range 2 "blink-open" -- "$BIN/mlfit" --blink-open 0
expect_error blink_pct_range 2 "blink-percentile" -- "$BIN/mlfit" --blink-percentile 1
expect_ok help_blink -- "$BIN/mlfit" --help
check help_blink_named grep -q -- '--blink-start F' "$T/out"
expect_error missing_model 1 "/nonexistent.model" -- "$BIN/mlfit" -m /nonexistent.model

model="$AVFACE_ROOT/data/face.model"
if [ ! -f "$model" ]; then echo "PASS skipped_no_model"; exit 0; fi
expect_error too_many_w_id 2 "more than the model" -- "$BIN/mlfit" --w-id "$(seq -s, 1 60)"
"$BIN/avsynth" -q --out "$T/rec" --count 1 --first 2 --render --size 160x120 --pause 0.3:0.4 \
    --identity-seed 3 >/dev/null 2>&1
"$BIN/kinect-grab" --replay "$T/rec" | "$BIN/facemark-sim" "$T/rec" >"$T/lm"
"$BIN/mlfit" <"$T/lm" >"$T/o1" 2>"$T/err"
check exit_ok test $? -eq 0
check quiet test ! -s "$T/err"
"$BIN/framecat" --count "$T/o1" >"$T/cnt"
nc=$(awk '$1 == "COLOR" {print $2}' "$T/cnt"); nf=$(awk '$1 == "FIT" {print $2}' "$T/cnt")
check one_fit_per_colour test -n "$nc" -a "$nc" = "$nf"
check passes_through bash -c "grep -q '^AUDIO' '$T/cnt' && grep -q '^DEPTH $nc' '$T/cnt' && grep -q '^LANDMARKS $nc' '$T/cnt' && grep -q '^END 1' '$T/cnt'"
"$BIN/framecat" --validate "$T/o1" >/dev/null
check valid_stream test $? -eq 0
check fit_fields python3 -c "
import json, sys
prev = None
for l in open(sys.argv[1]):
    o = json.loads(l)
    if o['type'] == 'FIT':
        assert prev == ('LANDMARKS', o['t_us']), prev
        assert o['tracked'] == 1 and o['n_id'] == 50 and o['n_exp'] == 53 and o['n_lip'] > 0
        assert all(0 <= w <= 1 for w in o['w_exp'])
        assert 0 < o['c_visual'] <= 1 and -80 < o['translation'][2] < -60
    prev = (o['type'], o['t_us'])
" <("$BIN/framecat" --json "$T/o1")
"$BIN/mlfit" --drop-input <"$T/lm" >"$T/o2"
"$BIN/framecat" --count "$T/o2" >"$T/cnt2"
check drop_input bash -c "! grep -q '^COLOR\|^DEPTH\|^LANDMARKS' '$T/cnt2' && grep -q '^FIT $nc' '$T/cnt2' && grep -q '^AUDIO' '$T/cnt2'"
"$BIN/mlfit" <"$T/lm" >"$T/o3"
check deterministic cmp -s "$T/o1" "$T/o3"
# colour-only: no DEPTH frames at all
"$BIN/kinect-grab" --replay "$T/rec" | "$BIN/framecat" --drop DEPTH | "$BIN/facemark-sim" "$T/rec" 2>/dev/null | "$BIN/mlfit" >"$T/o4" 2>"$T/err4"
check colour_only_runs test -s "$T/o4"
check colour_only_tracks python3 -c "
import json, sys
n = 0
for l in open(sys.argv[1]):
    o = json.loads(l)
    if o['type'] == 'FIT':
        assert o['tracked'] == 1 and 0 <= o['c_visual'] <= 1, o['c_visual']
        n += 1
assert n > 10
" <("$BIN/framecat" --json "$T/o4" 2>/dev/null)
# a lost face: score 0, no points -> tracked 0, c^v 0, the last pose
PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys, struct
from frames import *
color = struct.pack('<II4f', 16, 12, 13.1, 13.1, 8, 6) + bytes(16 * 12 * 3)
lost = struct.pack('<If4fI', 0, 0, 0, 0, 0, 0, 0)
sys.stdout.buffer.write(frame('COLOR', 0, 0, color) + frame('LANDMARKS', 1, 0, lost) + frame('LANDMARKS', 2, 5, lost) + frame('END', 3, 5, end(3)))" >"$T/lost"
"$BIN/mlfit" <"$T/lost" >"$T/o5" 2>"$T/err5"
check lost_exit test $? -eq 0
check lost_warns_unpaired grep -q 'no COLOR frame of its time' "$T/err5"
"$BIN/framecat" --json "$T/o5" >"$T/o5.json"
check lost_fit grep -q '"type":"FIT","seq":2,"t_us":0,"tracked":0,"rotation":\[1,0,0,0\],.*"c_visual":0,' "$T/o5.json"
check lost_one_fit bash -c "[ \$(grep -c '\"type\":\"FIT\"' '$T/o5.json') -eq 1 ]"
# unsupported point set (4), and point sets 1, 2 and 3 with the wrong number of points
for ps in 4 3 2 1; do
    PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys, struct
from frames import *
color = struct.pack('<II4f', 16, 12, 13.1, 13.1, 8, 6) + bytes(16 * 12 * 3)
lm = struct.pack('<If4fI', $ps, 1, 0, 0, 1, 1, 1) + struct.pack('<3f', 1, 1, 1)
sys.stdout.buffer.write(frame('COLOR', 0, 0, color) + frame('LANDMARKS', 1, 0, lm))" >"$T/ps$ps"
done
"$BIN/mlfit" <"$T/ps4" >"$T/o6" 2>"$T/err6"
rc=$?
check point_set_exit test $rc -eq 1
check point_set_error grep -q '^mlfit: .*point set 4 not 0 (iBUG 68), 1 (MediaPipe 468), 2 .* or 3' "$T/err6"
"$BIN/mlfit" <"$T/ps3" >"$T/o6c" 2>"$T/err6c"
rc=$?
check point_set_3_count_exit test $rc -eq 1
check point_set_3_count_error grep -q '^mlfit: .*point set 3 needs 610 landmarks (468 + 2 x 71 eye points), not 1' "$T/err6c"
"$BIN/mlfit" <"$T/ps2" >"$T/o6b" 2>"$T/err6b"
rc=$?
check point_set_2_count_exit test $rc -eq 1
check point_set_2_count_error grep -q '^mlfit: .*point set 2 needs 468 landmarks, not 1' "$T/err6b"
"$BIN/mlfit" <"$T/ps1" >"$T/o7" 2>"$T/err7"
rc=$?
check point_set_1_count_exit test $rc -eq 1
check point_set_1_count_error grep -q '^mlfit: .*point set 1 needs 468 landmarks' "$T/err7"
"$BIN/mlfit" --map /nonexistent.map <"$T/ps1" >"$T/o8" 2>"$T/err8"
check point_set_1_map_missing grep -q "^mlfit: .*/nonexistent.map.*--map FILE" "$T/err8"

# The fit's prior and occlusion options reach the tracker: each changes the fit, and out of
# range values are usage errors.
expect_error occ_trust_range 2 "occ-trust" -- "$BIN/mlfit" --occ-trust 1.5
expect_error depth_sigma_range 2 "depth-sigma-mm" -- "$BIN/mlfit" --depth-sigma-mm 0
"$BIN/mlfit" --drop-input <"$T/lm" | "$BIN/framecat" --only FIT >"$T/f_def"
for opt in "--max-step 0.01" "--sym-reg 0 --pair-reg 0" "--depth-sigma-mm 20"; do
    # shellcheck disable=SC2086
    "$BIN/mlfit" --drop-input $opt <"$T/lm" | "$BIN/framecat" --only FIT >"$T/f_opt"
    check "option_changes_fit ${opt%% *}" bash -c "! cmp -s '$T/f_def' '$T/f_opt'"
done

# Non-finite or absurd input values (issue 12): one line naming the frame and the field, exit
# 1, nothing on stdout — the bad frame is not passed on first; an oversized COLOR payload too.
# bad_stream KIND: a COLOR frame and a 68-point LANDMARKS frame, one value spoilt.
bad_stream() {
    PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys, struct
from frames import *
kind = sys.argv[1]
nan, inf = float('nan'), float('inf')
cam = {'fx_nan': (nan, 13.1, 8, 6), 'fx_huge': (3e38, 13.1, 8, 6), 'cy_inf': (13.1, 13.1, 8, -inf),
       'fy_negative': (13.1, -2, 8, 6)}.get(kind, (13.1, 13.1, 8, 6))
rgb = bytes(16 * 12 * 3) + (bytes(999) if kind == 'oversized' else b'')
color = struct.pack('<II4f', 16, 12, *cam) + rgb
pts = [float(i % 16) for i in range(136)]
conf = [1.0] * 68
score = 1.0
if kind == 'point_nan': pts[41] = nan
if kind == 'conf_inf': conf[60] = inf
if kind == 'score_nan': score = nan
lm = struct.pack('<If4fI', 0, score, 0, 0, 16, 12, 68) + struct.pack('<136f', *pts) + struct.pack('<68f', *conf)
# a bad LANDMARKS frame alone (a good COLOR before it would rightly be passed on)
first = b'' if kind in ('point_nan', 'conf_inf', 'score_nan') else frame('COLOR', 0, 0, color)
sys.stdout.buffer.write(first + frame('LANDMARKS', 1, 0, lm) + frame('END', 2, 0, end(2)))" "$1"
}
for c in "fx_nan:COLOR field fx is NaN" "fx_huge:COLOR field fx is 3e\+38" "cy_inf:COLOR field cy is -Inf" \
         "fy_negative:COLOR field fy is -2" "point_nan:LANDMARKS field points\[41\] is NaN" \
         "conf_inf:LANDMARKS field confidence\[60\] is \+Inf" "score_nan:LANDMARKS field score is NaN" \
         "oversized:input frame 0: bad COLOR frame"; do
    kind=${c%%:*}
    bad_stream "$kind" >"$T/bad_$kind"
    expect_error "bad_value_$kind" 1 "${c#*:}" -- bash -c '"$1" <"$2"' _ "$BIN/mlfit" "$T/bad_$kind"
done

# mouthClose <= jawOpen (default): on a real speaker whose mouth closes tighter than the
# model's neutral the unconstrained fit reaches for mouthClose at jawOpen 0 (lips through each
# other); --free-close allows it again.
MODELS=${AVFACE_MODELS:-$AVFACE_ROOT/build/models}
if clip=$(shared_path av-real/id2_vcd_swwp2s.mpg) && [ -f "$MODELS/face_landmark.tflite" ]; then
    "$BIN/kinect-grab" --replay "$clip" 2>/dev/null | "$BIN/facemark" >"$T/grid.lm"
    for mode in default free; do
        opt=""; [ $mode = free ] && opt=--free-close
        "$BIN/mlfit" --no-depth --drop-input $opt <"$T/grid.lm" | "$BIN/framecat" --json --only FIT \
            >"$T/grid_$mode.json"
    done
    # count_close FILE: frames with mouthClose above jawOpen by more than 0.02
    names=$("$BIN/mlshape" --list | awk '$1 == "exp" && NF == 3 {print $3}' | tr '\n' ' ')
    count_close() {
        python3 -c "
import json, sys
fs = [json.loads(l) for l in open(sys.argv[1])]
names = sys.argv[2].split()
j, c = names.index('jawOpen'), names.index('mouthClose')
print(len(fs), sum(f['w_exp'][c] > f['w_exp'][j] + 0.02 for f in fs))" "$1" "$2"
    }
    read -r n_def c_def < <(count_close "$T/grid_default.json" "$names")
    read -r n_free c_free < <(count_close "$T/grid_free.json" "$names")
    check close_le_jaw_default test "$n_def" -ge 70 -a "$c_def" -eq 0
    check close_free_option test "$n_free" -ge 70 -a "$c_free" -ge 10
else
    skip close_le_jaw "no GRID clip ($clip) or no face models"
fi

# --pose-oracle FILE (issue 10's error split): the pose is read, not fitted — every FIT has the
# file's pose (one line: held at every time; two lines: interpolated between), the expression
# is still fitted; a file that is not 't_us qw qx qy qz tx ty tz' is refused in one line.
"$BIN/framecat" --json --only FACE "$T/rec/truth.frames" | python3 -c "
import json, sys
fs = [json.loads(l) for l in sys.stdin]
f = fs[len(fs) // 2]
print(f['t_us'], *f['rotation'], *f['translation'])" >"$T/pose1"
"$BIN/mlfit" --pose-oracle "$T/pose1" --drop-input <"$T/lm" | "$BIN/framecat" --json --only FIT >"$T/po.json"
check pose_oracle_held python3 -c "
import json, sys
p = list(map(float, open(sys.argv[1]).read().split()))[1:]
fs = [json.loads(l) for l in open(sys.argv[2])]
assert len(fs) > 5
for f in fs:
    got = f['rotation'] + f['translation']
    assert max(abs(a - b) for a, b in zip(got, p)) < 1e-4, (got, p)
assert any(w > 0.01 for f in fs for w in f['w_exp'])
" "$T/pose1" "$T/po.json"
printf '0 1 0 0 0 0 0 -60\n2000000 0 0 1 0 10 0 -80\n' >"$T/pose2"
"$BIN/mlfit" --pose-oracle "$T/pose2" --drop-input <"$T/lm" | "$BIN/framecat" --json --only FIT >"$T/po2.json"
check pose_oracle_interpolated python3 -c "
import json, math, sys
for l in open(sys.argv[1]):
    f = json.loads(l)
    u = min(1, f['t_us'] / 2e6)
    q = [(1 - u), 0, u, 0]; n = math.sqrt(sum(x * x for x in q)); q = [x / n for x in q]
    T = [10 * u, 0, -60 - 20 * u]
    assert max(abs(a - b) for a, b in zip(f['rotation'] + f['translation'], q + T)) < 1e-3, (f['t_us'], f['rotation'], f['translation'])
" "$T/po2.json"
printf '0 1 0 0\n' >"$T/pose_bad"
expect_error pose_oracle_bad 1 "line 1: want 't_us qw qx qy qz tx ty tz'" -- "$BIN/mlfit" --pose-oracle "$T/pose_bad" </dev/null
expect_error pose_oracle_missing 1 "cannot open the pose oracle" -- "$BIN/mlfit" --pose-oracle "$T/nonexistent" </dev/null
# issue 12: comments anywhere and whole lines; a NaN, a zero quaternion, a time out of order, a
# huge t_us, a line over 511 bytes are refused naming the line and the value (bytes escaped).
printf '  # indented\n0 1 0 0 0 0 0 -60 # inline\n' >"$T/pose_c"
"$BIN/mlfit" --pose-oracle "$T/pose_c" --drop-input <"$T/lm" | "$BIN/framecat" --json --only FIT >"$T/po_c.json"
check pose_oracle_comments python3 -c "
import json, sys
fs = [json.loads(l) for l in open(sys.argv[1])]
assert len(fs) > 5 and all(abs(f['translation'][2] + 60) < 1e-4 for f in fs)
" "$T/po_c.json"
printf '0 nan 0 0 0 0 0 -60\n' >"$T/pose_nan"
expect_error pose_oracle_nan 1 "line 1: a quaternion element not finite within \\+-1: 'nan'" -- "$BIN/mlfit" --pose-oracle "$T/pose_nan" </dev/null
printf '0 0 0 0 0 0 0 -60\n' >"$T/pose_q0"
expect_error pose_oracle_zero_quat 1 "line 1: the quaternion \\(qw qx qy qz\\) has norm 0, not 1" -- "$BIN/mlfit" --pose-oracle "$T/pose_q0" </dev/null
printf '9 1 0 0 0 0 0 -60\n3 1 0 0 0 0 0 -60\n' >"$T/pose_order"
expect_error pose_oracle_order 1 "line 2: want 't_us qw qx qy qz tx ty tz', times increasing \\(t_us 3 after 9\\)" -- "$BIN/mlfit" --pose-oracle "$T/pose_order" </dev/null
printf '99999999999999999999 1 0 0 0 0 0 -60\n' >"$T/pose_huge"
expect_error pose_oracle_huge_t 1 "line 1: t_us beyond \\+-1e18: '99999999999999999999'" -- "$BIN/mlfit" --pose-oracle "$T/pose_huge" </dev/null
printf '0 1 0 0 0 0 0 \001x\n' >"$T/pose_bin"
expect_error pose_oracle_binary 1 'not a number: .\\x01x.' -- "$BIN/mlfit" --pose-oracle "$T/pose_bin" </dev/null
python3 -c "print('0 1 0 0 0 0 0 -60' + ' ' * 600)" >"$T/pose_long"
expect_error pose_oracle_long 1 "line 1: longer than 511 bytes" -- "$BIN/mlfit" --pose-oracle "$T/pose_long" </dev/null

# --exp-map-2d FILE (issue 10, session 11): colour-only the FIT's weights are C w + c ('map OUT
# IN C' rows, the identity elsewhere; 'offset OUT V'), clipped to [0, 1]; the lip vector follows them; RGB-D is
# untouched; c^v and the pose are the fit's. --exp-gain-2d K: the mouth weights times K.
"$BIN/kinect-grab" --replay "$T/rec" | "$BIN/framecat" --drop DEPTH |
    "$BIN/facemark-sim" "$T/rec" 2>/dev/null >"$T/lm_c"
printf '# a test map\nmap jawOpen jawOpen 2\nmap mouthPucker jawOpen 0.5\noffset mouthPucker 0.01\n' >"$T/map"
"$BIN/mlfit" --drop-input --exp-map-2d none <"$T/lm_c" | "$BIN/framecat" --json --only FIT >"$T/m0.json"
"$BIN/mlfit" --drop-input --exp-map-2d "$T/map" <"$T/lm_c" | "$BIN/framecat" --json --only FIT >"$T/m1.json"
"$BIN/mlfit" --drop-input --exp-map-2d none --exp-gain-2d 1.5 <"$T/lm_c" | "$BIN/framecat" --json --only FIT >"$T/m2.json"
names=$("$BIN/mlshape" --list | awk '$1 == "exp" && NF == 3 {print $3}' | tr '\n' ' ')
check exp_map_colour python3 -c "
import json, sys
names = sys.argv[3].split()
j, p, c = names.index('jawOpen'), names.index('mouthPucker'), names.index('mouthClose')
a = [json.loads(l) for l in open(sys.argv[1])]
b = [json.loads(l) for l in open(sys.argv[2])]
assert len(a) == len(b) > 5
moved = 0
for x, y in zip(a, b):
    assert x['c_visual'] == y['c_visual'] and x['rotation'] == y['rotation']
    wj = min(1, 2 * x['w_exp'][j])
    assert abs(y['w_exp'][j] - wj) < 1e-5, (y['w_exp'][j], wj)
    assert abs(y['w_exp'][p] - min(1, 0.5 * x['w_exp'][j] + 0.01)) < 1e-5
    for k in range(len(names)):
        if k not in (j, p, c):
            assert y['w_exp'][k] == x['w_exp'][k]
    assert y['w_exp'][c] <= y['w_exp'][j] + 1e-6
    moved += x['w_exp'][j] > 0.02 and y['lip'] != x['lip']
assert moved >= 3, moved
" "$T/m0.json" "$T/m1.json" "$names"
check exp_gain_colour python3 -c "
import json, sys
names = sys.argv[3].split()
j = names.index('jawOpen')
a = [json.loads(l) for l in open(sys.argv[1])]
b = [json.loads(l) for l in open(sys.argv[2])]
assert all(abs(y['w_exp'][j] - min(1, 1.5 * x['w_exp'][j])) < 1e-5 for x, y in zip(a, b))
assert any(x['w_exp'][j] > 0.02 for x in a)
assert all(x['c_visual'] == y['c_visual'] for x, y in zip(a, b))
" "$T/m0.json" "$T/m2.json" "$names"
"$BIN/mlfit" --drop-input <"$T/lm" >"$T/r0"
"$BIN/mlfit" --drop-input --exp-map-2d "$T/map" --exp-gain-2d 1.5 <"$T/lm" >"$T/r1"
check exp_map_rgbd_untouched cmp -s "$T/r0" "$T/r1"
# the default is data/fit-map-2d.txt (bench.d/fit-colour11.sh), colour-only
"$BIN/mlfit" --drop-input <"$T/lm_c" >"$T/d0"
"$BIN/mlfit" --drop-input --exp-map-2d "$AVFACE_ROOT/data/fit-map-2d.txt" <"$T/lm_c" >"$T/d1"
"$BIN/mlfit" --drop-input --exp-map-2d none <"$T/lm_c" >"$T/d2"
check exp_map_default cmp -s "$T/d0" "$T/d1"
check exp_map_default_acts bash -c "! cmp -s '$T/d0' '$T/d2'"
printf 'map jawOpen\n' >"$T/map_bad"
expect_error exp_map_bad 1 "line 1: want 'map OUT IN C' or 'offset OUT V'" -- "$BIN/mlfit" --exp-map-2d "$T/map_bad" </dev/null
printf 'map jawOpen nosuch 1\n' >"$T/map_bad2"
expect_error exp_map_name 1 "line 1: no such expression" -- "$BIN/mlfit" --exp-map-2d "$T/map_bad2" </dev/null
expect_error exp_map_missing 1 "cannot open the output map" -- "$BIN/mlfit" --exp-map-2d "$T/nonexistent" </dev/null
# a comment longer than the loader's line buffer (train-fit-map's rebuild line with the
# options it was trained with) is skipped whole; a data line that long is refused
{ printf '# %0300d\n' 0; cat "$T/map"; } >"$T/map_longc"
"$BIN/mlfit" --drop-input --exp-map-2d "$T/map_longc" <"$T/lm_c" | "$BIN/framecat" --json --only FIT >"$T/m1l.json"
check exp_map_long_comment cmp -s "$T/m1.json" "$T/m1l.json"
{ printf 'map jawOpen jawOpen 1 %0300d\n' 0; } >"$T/map_longd"
expect_error exp_map_long_line 1 "line 1: longer than" -- "$BIN/mlfit" --exp-map-2d "$T/map_longd" </dev/null
# the shipped maps load (the lips one has a rebuild line over 256 bytes)
expect_ok exp_map_lips_loads -- sh -c "'$BIN/mlfit' --exp-map-2d '$AVFACE_ROOT/data/fit-map-2d-lips.txt' --drop-input <'$T/lm_c' >/dev/null"
# scripts/train-fit-map's rest takes (session 15): a bad weight is a usage error, a rest take
# without its files is named before any fit is made
tfm=("/usr/bin/python3" "$AVFACE_ROOT/scripts/train-fit-map")
mkdir -p "$T/tfm_take" "$T/tfm_rest"
for f in take.mp4 fov.txt truth.frames recording.txt; do : >"$T/tfm_take/$f"; done
expect_error tfm_rest_weight_negative 2 "rest-weight wants a finite number >= 0, not '-1'" -- \
    "${tfm[@]}" --rest-weight -1 "$T/tfm.txt" "$T/tfm_take"
expect_error tfm_rest_weight_nan 2 "rest-weight wants a finite number >= 0, not 'nan'" -- \
    "${tfm[@]}" --rest-weight nan "$T/tfm.txt" "$T/tfm_take"
expect_error tfm_rest_take_missing 1 "no $T/tfm_rest/take.mp4" -- \
    "${tfm[@]}" --rest-take "$T/tfm_rest" "$T/tfm.txt" "$T/tfm_take"
check tfm_nothing_written test ! -e "$T/tfm.txt"

# Point set 2 (facemark --refine-lips) has its own c^v model (--cv-model-lips; default
# data/fit-cv-lips.txt when it exists, else --cv-model's); set 1 keeps --cv-model. Two models of
# a bias alone give a constant c^v on tracked frames: sigmoid(3) or sigmoid(-3).
MODELS=${AVFACE_MODELS:-$AVFACE_ROOT/build/models}
if [ -f "$MODELS/face_landmark_with_attention.tflite" ] && [ -f "$MODELS/face_detection_short_range.tflite" ]; then
    printf 'mode rgbd\nbias 3\nmode colour\nbias 3\n' >"$T/cv_hi"
    printf 'mode rgbd\nbias -3\nmode colour\nbias -3\n' >"$T/cv_lo"
    "$BIN/avsynth" -q --out "$T/rr" --count 1 --first 1 --render --size 320x240 \
        --identity-seed 3 >/dev/null 2>&1
    "$BIN/kinect-grab" --replay "$T/rr" | "$BIN/facemark" --refine-lips --models "$MODELS" >"$T/s2"
    # the same points relabelled point set 1 (fitted through the lips map: the same geometry)
    python3 "$AVFACE_ROOT/tests/frames.py" relabel 2 1 <"$T/s2" >"$T/s1"
    lipsmap=(--map "$AVFACE_ROOT/data/face-mediapipe-lips.map")
    # cvs NAME STREAM MLFIT-OPTIONS...: the tracked frames' c^v, one a line
    cvs() {
        local name=$1 in=$2; shift 2
        "$BIN/mlfit" --drop-input "$@" <"$in" | "$BIN/framecat" --json --only FIT |
            python3 -c "
import json, sys
for l in sys.stdin:
    o = json.loads(l)
    if o['tracked']: print('%.4f' % o['c_visual'])" >"$T/cv_$name"
    }
    # all_cv NAME VALUE: at least 5 tracked frames, every c^v VALUE
    all_cv() { [ "$(wc -l <"$T/cv_$1")" -ge 5 ] && [ -z "$(grep -v "^$2\$" "$T/cv_$1")" ]; }
    for mode in rgbd colour; do
        nd=(); [ $mode = colour ] && nd=(--no-depth)
        cvs "s2_$mode" "$T/s2" "${nd[@]}" --cv-model "$T/cv_lo" --cv-model-lips "$T/cv_hi"
        check "cv_lips_set2_own_$mode" all_cv "s2_$mode" 0.9526
        cvs "s1_$mode" "$T/s1" "${nd[@]}" "${lipsmap[@]}" --cv-model "$T/cv_lo" --cv-model-lips "$T/cv_hi"
        check "cv_lips_set1_not_$mode" all_cv "s1_$mode" 0.0474
    done
    # the default: data/fit-cv-lips.txt if the root has one, else --cv-model's
    mkdir -p "$T/root/data" "$T/root2/data"
    for f in "$AVFACE_ROOT"/data/*; do
        [ "${f##*/}" = fit-cv-lips.txt ] && continue
        ln -s "$f" "$T/root/data/"; ln -s "$f" "$T/root2/data/"
    done
    cp "$T/cv_hi" "$T/root2/data/fit-cv-lips.txt"
    AVFACE_ROOT=$T/root cvs s2_nolips "$T/s2" --cv-model "$T/cv_lo"
    check cv_lips_default_set1_model all_cv s2_nolips 0.0474
    AVFACE_ROOT=$T/root2 cvs s2_lipsfile "$T/s2" --cv-model "$T/cv_lo"
    check cv_lips_default_file all_cv s2_lipsfile 0.9526
    AVFACE_ROOT=$T/root2 cvs s1_lipsfile "$T/s1" "${lipsmap[@]}" --cv-model "$T/cv_lo"
    check cv_lips_default_file_not_set1 all_cv s1_lipsfile 0.0474
    # 'none': Eq. 2 alone for set 2, whatever --cv-model says
    cvs s2_none "$T/s2" --cv-model "$T/cv_hi" --cv-model-lips none
    cvs s2_eq2 "$T/s2" --cv-model none --cv-model-lips none
    check cv_lips_none cmp -s "$T/cv_s2_none" "$T/cv_s2_eq2"
    check cv_lips_none_not_model bash -c "grep -qv '^0.9526\$' '$T/cv_s2_none'"
    expect_error cv_lips_missing 1 "cannot open the c.v model.*--cv-model-lips FILE" -- \
        sh -c "'$BIN/mlfit' --drop-input --cv-model-lips '$T/nonexistent' <'$T/s2' >/dev/null"
    printf 'mode rgbd\nbias 1\n' >"$T/cv_half"
    expect_error cv_lips_bad 1 "both 'mode rgbd' and 'mode colour' are needed" -- \
        sh -c "'$BIN/mlfit' --drop-input --cv-model-lips '$T/cv_half' <'$T/s2' >/dev/null"
    # point set 3 (facemark --refine-eyes) is set 2's 468 points and 2 x 71 eye points: set 2's
    # points labelled 3 are refused naming the count; with the eyes (the same stream through
    # facemark --refine-eyes) set 2's c^v model is read, eyeBlink in [0, 1]
    python3 "$AVFACE_ROOT/tests/frames.py" relabel 2 3 <"$T/s2" >"$T/s3short"
    expect_error set3_count 1 "point set 3 needs 610 landmarks .468 . 2 x 71 eye points., not 468" -- \
        sh -c "'$BIN/mlfit' --drop-input <'$T/s3short' >/dev/null"
    "$BIN/kinect-grab" --replay "$T/rr" | "$BIN/facemark" --refine-lips --refine-eyes --models "$MODELS" >"$T/s3"
    cvs s3_rgbd "$T/s3" --cv-model "$T/cv_lo" --cv-model-lips "$T/cv_hi"
    check cv_lips_set3_own all_cv s3_rgbd 0.9526
    "$BIN/mlfit" --drop-input --no-depth <"$T/s3" | "$BIN/framecat" --json --only FIT >"$T/s3.json"
    check set3_blink_in_range python3 -c "
import json, sys
n = 0
for l in open('$T/s3.json'):
    w = json.loads(l)['w_exp']; n += 1
    assert 0 <= w[10] <= 1 and 0 <= w[11] <= 1
assert n >= 5"
else
    pass "cv_lips skipped: no attention mesh in $MODELS (scripts/fetch-face-models)"
fi
