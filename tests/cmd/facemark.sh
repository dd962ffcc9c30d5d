# Program tests for facemark: --help, usage errors, missing inputs and models; the real
# detector on a GRID clip (found and tracked, 68 or 468 points) and on an avsynth render; the
# old --simulate spelling refused with a line naming facemark-sim (tests/cmd/facemark-sim.sh).
. "$(dirname "$0")/lib.sh"

expect_ok help -- "$BIN/facemark" --help
check help_usage grep -q '^Usage: facemark' "$T/out"
check help_names_facemark_sim grep -q 'facemark-sim DIR' "$T/out"
check help_no_benchmark_mode bash -c "! grep -q 'BENCHMARK / ISOLATION MODE' '$T/out'"
AVFACE_MODELS=/nonexistent expect_error models_missing 1 "run scripts/fetch-face-models" -- \
    "$BIN/facemark"
expect_error bad_points 2 "points must be 68 or 468" -- "$BIN/facemark" --points 100
expect_error missing_map 1 "/nonexistent.map" -- "$BIN/facemark" --map /nonexistent.map
expect_error bad_option 2 "unknown option '--bogus'" -- "$BIN/facemark" --bogus
expect_error stray_argument 2 "unknown option 'foo'" -- "$BIN/facemark" foo
expect_error needs_value 2 "option '--map' needs a value" -- "$BIN/facemark" --map
expect_error bad_outline_conf 2 "outline-conf 2 is out of range" -- "$BIN/facemark" --outline-conf 2
# The simulated detector is its own program (issue 13): its old spellings name it, exit 2.
expect_error simulate_moved 2 "--simulate is facemark-sim's option.*facemark-sim DIR" -- \
    "$BIN/facemark" --simulate "$T"
expect_error simulate_moved_no_value 2 "--simulate is facemark-sim's option" -- "$BIN/facemark" --simulate
expect_error seed_moved 2 "--seed is facemark-sim's option" -- "$BIN/facemark" --points 68 --seed 2
expect_error model_moved 2 "-m is facemark-sim's option" -- "$BIN/facemark" -m x.model

# The real detector on a real face: one LANDMARKS per COLOR, >= 98 % found, 68 (or 468) points.
MODELS=${AVFACE_MODELS:-$AVFACE_ROOT/build/models}
clip=${AV_REAL:-$AVFACE_SHARED/av-real}/bbaf2n.mpg
have_models=0
[ -f "$MODELS/face_landmark.tflite" ] && [ -f "$MODELS/face_detection_short_range.tflite" ] &&
    have_models=1
# found_rate FILE POINTS: one LANDMARKS per COLOR, each with score > 0 having POINTS points and
# confidences in [0, 1]; prints the found fraction
found_rate() {  # STREAM N_POINTS [POINT_SET, default 1 for 468 points, else 0]
    local ps=${3:-$([ "$2" = 468 ] && echo 1 || echo 0)}
    "$BIN/framecat" --json "$1" | python3 -c "
import json, sys
n_colour = n = found = 0
for l in sys.stdin:
    o = json.loads(l)
    if o['type'] == 'COLOR': n_colour += 1
    if o['type'] != 'LANDMARKS': continue
    n += 1
    if o['score'] > 0:
        found += 1
        assert o['n_points'] == $2 and o['point_set'] == $ps, (o['n_points'], o['point_set'])
        assert all(0 <= c <= 1 for c in o['confidence'])
        assert o['box'][2] > 10 and o['box'][3] > 10
    else:
        assert o['n_points'] == 0
assert n == n_colour > 0, (n, n_colour)
print(found / n)"
}
if [ $have_models = 0 ] || [ ! -f "$clip" ]; then
    pass "real_detector skipped: no models in $MODELS (scripts/fetch-face-models) or no GRID clip"
else
    "$BIN/kinect-grab" --replay "$clip" 2>/dev/null | "$BIN/facemark" --points 68 >"$T/g68" 2>"$T/err"
    check real_exit_ok test $? -eq 0 -a ! -s "$T/err"
    r=$(found_rate "$T/g68" 68)
    check real_grid_found_68 python3 -c "assert $r >= 0.98, $r"
    "$BIN/kinect-grab" --replay "$clip" 2>/dev/null | "$BIN/facemark" --points 468 >"$T/g468"
    r=$(found_rate "$T/g468" 468)
    check real_grid_found_468 python3 -c "assert $r >= 0.98, $r"
    "$BIN/mlfit" --no-depth --drop-input <"$T/g468" >"$T/gfit" 2>"$T/err"
    check mlfit_point_set_1 python3 -c "
import json, sys
fits = [json.loads(l) for l in sys.stdin if '\"FIT\"' in l]
assert len(fits) == 75, len(fits)
tracked = sum(f['tracked'] for f in fits)
assert tracked >= 0.98 * len(fits), tracked
" < <("$BIN/framecat" --json "$T/gfit")
fi

# The real detector finds the face avsynth renders (320x240, with depth: occluder check runs).
if [ $have_models = 1 ]; then
    "$BIN/avsynth" -q --out "$T/rr" --count 1 --first 1 --render --size 320x240 \
        --identity-seed 3 >/dev/null 2>&1
    "$BIN/kinect-grab" --replay "$T/rr" | "$BIN/facemark" >"$T/r468"  # default: 468 points
    r=$(found_rate "$T/r468" 468)
    check real_avsynth_found python3 -c "assert $r >= 0.98, $r"
else
    pass "real_avsynth skipped: no models"
fi

# --refine-lips: the attention mesh, its 80 refined lip points in place of the mesh's (x, y);
# valid LANDMARKS of point set 2 on the same frames (--attention-mesh: set 1), the lips moved, the other 388 points
# within a few px of the plain mesh's; --attention-mesh keeps the attention mesh's own lips.
# Without the attention model: exit 1 naming it.
if [ $have_models = 1 ] && [ -f "$MODELS/face_landmark_with_attention.tflite" ]; then
    mkdir -p "$T/plainonly"
    cp "$MODELS/face_landmark.tflite" "$MODELS/face_detection_short_range.tflite" "$T/plainonly/"
    expect_error refine_no_model 1 "face_landmark_with_attention.tflite" -- \
        "$BIN/facemark" --refine-lips --models "$T/plainonly"
    "$BIN/kinect-grab" --replay "$T/rr" >"$T/rr.in"
    "$BIN/facemark" --refine-lips --models "$MODELS" <"$T/rr.in" >"$T/r468r" 2>"$T/err"
    check refine_exit_ok test $? -eq 0 -a ! -s "$T/err"
    "$BIN/facemark" --attention-mesh <"$T/rr.in" >"$T/r468a"
    "$BIN/framecat" --validate "$T/r468r" >/dev/null
    check refine_valid test $? -eq 0
    r=$(found_rate "$T/r468r" 468 2)
    check refine_found python3 -c "assert $r >= 0.98, $r"
    check refine_lips_changed python3 - "$BIN" "$T/r468" "$T/r468r" "$T/r468a" <<'PY'
import json, math, subprocess, sys
def lms(p):
    out = subprocess.run([sys.argv[1] + '/framecat', '--json', '--only', 'LANDMARKS', p],
                         capture_output=True, text=True, check=True).stdout
    return [json.loads(l) for l in out.splitlines()]
P, R, A = lms(sys.argv[2]), lms(sys.argv[3]), lms(sys.argv[4])
assert len(P) == len(R) == len(A) > 0
assert all(r['point_set'] == 2 for r in R) and all(a['point_set'] == 1 for a in A) and all(p['point_set'] == 1 for p in P)
LIPS = {61,146,91,181,84,17,314,405,321,375,291,185,40,39,37,0,267,269,270,409,78,95,88,178,87,
        14,317,402,318,324,308,191,80,81,82,13,312,311,310,415,76,77,90,180,85,16,315,404,320,
        307,306,184,74,73,72,11,302,303,304,408,62,96,89,179,86,15,316,403,319,325,292,183,42,
        41,38,12,268,271,272,407}
assert len(LIPS) == 80
rest = lip_ra = lip_pr = 0.0
n = 0
for p, r, a in zip(P, R, A):
    if not (p['score'] > 0 and r['score'] > 0 and a['score'] > 0):
        continue
    n += 1
    d = lambda u, v, i: math.hypot(u['points'][2*i] - v['points'][2*i], u['points'][2*i+1] - v['points'][2*i+1])
    rest += sum(d(p, r, i) for i in range(468) if i not in LIPS) / 388
    lip_ra += sum(d(r, a, i) for i in LIPS) / 80
    lip_pr += sum(d(p, r, i) for i in LIPS) / 80
    assert all(d(r, a, i) == 0 for i in range(468) if i not in LIPS)
rest, lip_ra, lip_pr = rest / n, lip_ra / n, lip_pr / n
print('frames %d: non-lip points refined vs plain %.2f px; lips refined vs attention mesh %.2f, vs plain %.2f' % (n, rest, lip_ra, lip_pr), file=sys.stderr)
assert n > 0.9 * len(P) and rest < 3 and 0.05 < lip_ra < 4 and lip_pr > 0.05, (rest, lip_ra, lip_pr)
PY
    # mlfit maps point set 2 through its own map: with the lips map given as the set-1 map too
    # (and set 2's c^v model data/fit-cv-lips.txt as set 1's, whose colour sections differ since
    # session 14), the set-2 fit equals the set-1 fit of the same points relabelled; with the
    # plain map it differs (so the set-2 map is the one read)
    python3 "$AVFACE_ROOT/tests/frames.py" relabel 2 1 <"$T/r468r" >"$T/r468r1"
    "$BIN/framecat" --validate "$T/r468r1" >/dev/null
    check relabelled_valid test $? -eq 0
    "$BIN/mlfit" --drop-input --no-depth --exp-map-2d-lips none --exp-map-2d none <"$T/r468r" | "$BIN/framecat" --json --only FIT >"$T/fit2.json"
    "$BIN/mlfit" --drop-input --no-depth --exp-map-2d-lips none --exp-map-2d none --map "$AVFACE_ROOT/data/face-mediapipe-lips.map" --cv-model "$AVFACE_ROOT/data/fit-cv-lips.txt" <"$T/r468r1" | "$BIN/framecat" --json --only FIT >"$T/fit2as1.json"
    "$BIN/mlfit" --drop-input --no-depth --exp-map-2d-lips none --exp-map-2d none <"$T/r468r1" | "$BIN/framecat" --json --only FIT >"$T/fit1.json"
    check set2_own_map cmp -s "$T/fit2.json" "$T/fit2as1.json"
    check set2_not_plain_map bash -c "! cmp -s '$T/fit2.json' '$T/fit1.json'"
    # point set 2's colour output map is its own: data/fit-map-2d-lips.txt by default
    "$BIN/mlfit" --drop-input --no-depth <"$T/r468r" | "$BIN/framecat" --json --only FIT >"$T/fit2m.json"
    "$BIN/mlfit" --drop-input --no-depth --exp-map-2d "$AVFACE_ROOT/data/fit-map-2d-lips.txt" --map "$AVFACE_ROOT/data/face-mediapipe-lips.map" --cv-model "$AVFACE_ROOT/data/fit-cv-lips.txt" <"$T/r468r1" | "$BIN/framecat" --json --only FIT >"$T/fit2m1.json"
    check set2_own_output_map cmp -s "$T/fit2m.json" "$T/fit2m1.json"
    # one detector per session: the refined stream's first half, then the plain one's
    python3 - "$T/r468r" "$T/r468" "$T/mix.in" <<'PY'
import struct, sys
def frames(p):
    d = open(p, 'rb').read(); i = 0
    while i < len(d):
        typ, n = struct.unpack_from('<HI', d, i + 6)
        t = struct.unpack_from('<q', d, i + 24)[0]
        yield typ, t, d[i:i + 32 + n]; i += 32 + n
a, b = list(frames(sys.argv[1])), list(frames(sys.argv[2]))
half = a[-1][1] // 2
out = [f for typ, t, f in a if t < half and typ != 12] + [f for typ, t, f in b if t >= half]
open(sys.argv[3], 'wb').write(b''.join(out))
PY
    expect_error mixed_point_sets 1 "point set 1 after point set 2 in one session" -- \
        sh -c "'$BIN/mlfit' --drop-input <'$T/mix.in' >/dev/null"
    # --refine-eyes (point set 3): set 2's 468 points unchanged, then the 2 x 71 refined eye
    # points; mlfit's FIT of it equals --refine-lips's in every field but w_exp's eyeBlink_L
    # and eyeBlink_R (the mouth pipeline byte-identical), RGB-D and colour-only, on the render
    # and on the real GRID clip; eyeBlink in [0, 1]. Usage: it needs --refine-lips and the
    # 468 points; without the attention model exit 1 naming it.
    expect_error refine_eyes_needs_lips 2 "--refine-eyes needs --refine-lips" -- \
        "$BIN/facemark" --refine-eyes
    expect_error refine_eyes_needs_468 2 "--refine-eyes needs the 468-point mesh" -- \
        "$BIN/facemark" --refine-lips --refine-eyes --points 68
    expect_error refine_eyes_no_model 1 "face_landmark_with_attention.tflite" -- \
        "$BIN/facemark" --refine-lips --refine-eyes --models "$T/plainonly"
    expect_ok help_refine_eyes -- "$BIN/facemark" --help
    check help_refine_eyes_named grep -q -- '--refine-eyes' "$T/out"
    "$BIN/facemark" --refine-lips --refine-eyes <"$T/rr.in" >"$T/r468e" 2>"$T/err"
    check refine_eyes_exit_ok test $? -eq 0 -a ! -s "$T/err"
    "$BIN/framecat" --validate "$T/r468e" >/dev/null
    check refine_eyes_valid test $? -eq 0
    check refine_eyes_first_468_same python3 - "$BIN" "$T/r468r" "$T/r468e" <<'PY'
import json, subprocess, sys
def lms(p):
    out = subprocess.run([sys.argv[1] + '/framecat', '--json', '--only', 'LANDMARKS', p],
                         capture_output=True, text=True, check=True).stdout
    return [json.loads(l) for l in out.splitlines()]
R, E = lms(sys.argv[2]), lms(sys.argv[3])
assert len(R) == len(E) > 0
n = 0
for r, e in zip(R, E):
    assert e['point_set'] == 3 and r['point_set'] == 2
    assert e['score'] == r['score'] and e['box'] == r['box'] and e['t_us'] == r['t_us']
    if r['n_points'] == 0:
        assert e['n_points'] == 0
        continue
    n += 1
    assert e['n_points'] == 610, e['n_points']
    assert e['points'][:936] == r['points'] and e['confidence'][:468] == r['confidence']
    # the eyes lie on the mesh's eyes: output_left_eye's point 12 near mesh 159, right's near 386
    p = e['points']
    for k, m in ((468 + 12, 159), (468 + 71 + 12, 386)):
        assert abs(p[2*k] - p[2*m]) < 5 and abs(p[2*k+1] - p[2*m+1]) < 5, (k, m)
assert n > 0.9 * len(R)
PY
    # fit_same A B: the FIT streams equal but for eyeBlink_L/_R, and B's eyeBlink in [0, 1]
    fit_same() {
        python3 - "$BIN" "$1" "$2" <<'PY'
import json, subprocess, sys
def fits(p):
    out = subprocess.run([sys.argv[1] + '/framecat', '--json', '--only', 'FIT', p],
                         capture_output=True, text=True, check=True).stdout
    return [json.loads(l) for l in out.splitlines()]
names = subprocess.run([sys.argv[1] + '/mlshape', '--list'], capture_output=True, text=True).stdout
idx = {l.split()[2]: int(l.split()[1]) for l in names.splitlines()
       if l.startswith('exp ') and len(l.split()) == 3}
eyes = (idx['eyeBlink_L'], idx['eyeBlink_R'])
A, B = fits(sys.argv[2]), fits(sys.argv[3])
assert len(A) == len(B) > 0, (len(A), len(B))
for a, b in zip(A, B):
    assert all(a[k] == b[k] for k in a if k not in ('w_exp', 'seq')), a['t_us']
    wa, wb = list(a['w_exp']), list(b['w_exp'])
    assert all(0 <= wb[i] <= 1 for i in eyes)
    for i in eyes:
        wa[i] = wb[i] = 0
    assert wa == wb, a['t_us']
PY
    }
    "$BIN/mlfit" --drop-input <"$T/r468r" >"$T/fit2d.frames"
    "$BIN/mlfit" --drop-input <"$T/r468e" >"$T/fit3d.frames"
    check refine_eyes_fit_same_rgbd fit_same "$T/fit2d.frames" "$T/fit3d.frames"
    "$BIN/mlfit" --drop-input --no-depth <"$T/r468r" >"$T/fit2c.frames"
    "$BIN/mlfit" --drop-input --no-depth <"$T/r468e" >"$T/fit3c.frames"
    check refine_eyes_fit_same_colour fit_same "$T/fit2c.frames" "$T/fit3c.frames"
    if [ -f "$clip" ]; then
        "$BIN/kinect-grab" --replay "$clip" 2>/dev/null | "$BIN/framecat" --drop AUDIO >"$T/grid.in"
        "$BIN/facemark" --refine-lips <"$T/grid.in" | "$BIN/mlfit" --drop-input --no-depth >"$T/gfit2"
        "$BIN/facemark" --refine-lips --refine-eyes <"$T/grid.in" | "$BIN/mlfit" --drop-input \
            --no-depth >"$T/gfit3"
        check refine_eyes_fit_same_real fit_same "$T/gfit2" "$T/gfit3"
    else
        skip refine_eyes_fit_same_real "no GRID clip ($clip)"
    fi
else
    pass "refine_lips skipped: no attention mesh in $MODELS (scripts/fetch-face-models)"
fi

# The colour-only occlusion cue (lib/facedet/occlusion; issue 10): options, and the real
# detector on an avsynth render whose mouth a hand covers at 1.6-2.6 s, its DEPTH frames
# dropped (a webcam): the lip points keep the presence score on the clear frames after the
# learning ones and fall to 0 on the covered ones; --no-occlusion keeps them; the real GRID
# face keeps them.
expect_error occlusion_z_bad 2 "occlusion-z wants A:B" -- "$BIN/facemark" --occlusion-z 3
expect_error occlusion_z_order 2 "occlusion-z wants A:B.*not '5:2'" -- "$BIN/facemark" --occlusion-z 5:2
expect_error occlusion_learn_bad 2 "occlusion-learn" -- "$BIN/facemark" --occlusion-learn 0
expect_error occlusion_trace_unwritable 1 "/nonexistent/dir/trace" -- \
    "$BIN/facemark" --occlusion-trace /nonexistent/dir/trace
expect_error mesh_trace_unwritable 1 "cannot write the --mesh-trace file '/nonexistent/dir/m'" -- \
    "$BIN/facemark" --mesh-trace /nonexistent/dir/m
# lip_conf FILE [T0:T1]: mean confidence of the 40 lip points over the LANDMARKS frames with
# a face (inside T0..T1 s when given; all when not)
lip_conf() {
    "$BIN/framecat" --json "$1" | python3 -c "
import json, sys
L = [61,185,40,39,37,0,267,269,270,409,291,375,321,405,314,17,84,181,91,146,
     78,191,80,81,82,13,312,311,310,415,308,324,318,402,317,14,87,178,88,95]
r = sys.argv[1].split(':') if len(sys.argv) > 1 else None
v = []
for l in sys.stdin:
    o = json.loads(l)
    if o['type'] != 'LANDMARKS' or not o['score'] > 0: continue
    t = o['t_us'] / 1e6
    if r and not float(r[0]) <= t <= float(r[1]): continue
    v.append(sum(o['confidence'][i] for i in L) / len(L))
assert v
print(sum(v) / len(v))" ${2:-}
}
if [ $have_models = 1 ]; then
    "$BIN/avsynth" -q --out "$T/occ" --count 1 --first 3 --render --size 320x240 \
        --identity-seed 4 --occlude 1.6:2.6 >/dev/null 2>&1
    "$BIN/kinect-grab" --replay "$T/occ" | "$BIN/framecat" --drop DEPTH >"$T/occ.in"
    "$BIN/facemark" --occlusion-trace "$T/occ.tr" <"$T/occ.in" >"$T/occ.lm" 2>"$T/err"
    check occlusion_exit_ok test $? -eq 0 -a ! -s "$T/err"
    check occlusion_trace_lines test "$(wc -l <"$T/occ.tr")" = \
        "$("$BIN/framecat" --count "$T/occ.lm" | awk '$1 == "LANDMARKS" {print $2}')"
    # --mesh-trace (issue 10, bench.d/fit-meshz.sh): one line per COLOR frame, its x y the
    # LANDMARKS frame's points, a z that varies over the face, and the stream unchanged
    "$BIN/facemark" --mesh-trace "$T/occ.mesh" <"$T/occ.in" >"$T/occ.lm2"
    check mesh_trace_stream_same cmp -s "$T/occ.lm" "$T/occ.lm2"
    check mesh_trace_agrees python3 -c "
import json, subprocess, sys
lm = [json.loads(l) for l in subprocess.run(['$BIN/framecat', '--json', '$T/occ.lm'],
      capture_output=True, text=True).stdout.splitlines()]
lm = [o for o in lm if o['type'] == 'LANDMARKS']
tr = [l.split() for l in open('$T/occ.mesh')]
assert len(tr) == len(lm), (len(tr), len(lm))
faces = 0
for o, a in zip(lm, tr):
    assert int(a[0]) == o['t_us'], (a[0], o['t_us'])
    if not o['score'] > 0:
        assert len(a) == 2 and float(a[1]) == 0, a[:3]
        continue
    faces += 1
    assert len(a) == 2 + 3 * 468, len(a)
    p = list(map(float, a[2:]))
    assert max(abs(p[3 * i + j] - o['points'][2 * i + j]) for i in range(468) for j in (0, 1)) < 2e-3
    z = p[2::3]
    assert max(z) - min(z) > 5, (min(z), max(z))
assert faces > 0"
    c_clear=$(lip_conf "$T/occ.lm" 0.8:1.3)
    c_cov=$(lip_conf "$T/occ.lm" 1.9:2.3)
    check occlusion_clear_kept python3 -c "assert $c_clear > 0.85, $c_clear"
    check occlusion_covered_zero python3 -c "assert $c_cov < 0.15, $c_cov"
    "$BIN/facemark" --no-occlusion <"$T/occ.in" >"$T/occ.off"
    c_off=$(lip_conf "$T/occ.off" 1.9:2.3)
    check occlusion_off_keeps python3 -c "assert $c_off > 0.85, $c_off"
    if [ -f "$clip" ]; then
        c_grid=$(lip_conf "$T/g468")
        check occlusion_grid_kept python3 -c "assert $c_grid > 0.9, $c_grid"
    fi
else
    pass "occlusion_real skipped: no models"
fi

# Non-finite or absurd intrinsics and an oversized COLOR payload (issue 12): one line naming
# the frame and the field, exit 1, and the bad frame is not passed on first (no stdout).
if [ $have_models = 1 ]; then
    for c in "fx_nan:COLOR field fx is NaN" "cx_huge:COLOR field cx is 3e\+38" \
             "oversized:input frame 0: bad COLOR frame" "depth_fy_inf:DEPTH field fy is \+Inf"; do
        kind=${c%%:*}
        PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys, struct
from frames import *
kind = sys.argv[1]
cam = {'fx_nan': (float('nan'), 13.1, 8, 6), 'cx_huge': (13.1, 13.1, 3e38, 6)}.get(kind, (13.1, 13.1, 8, 6))
rgb = bytes(16 * 12 * 3) + (bytes(999) if kind == 'oversized' else b'')
if kind == 'depth_fy_inf':
    depth = struct.pack('<II4f', 16, 12, 13.1, float('inf'), 8, 6) + bytes(16 * 12 * 2)
    sys.stdout.buffer.write(frame('DEPTH', 0, 0, depth))
else:
    sys.stdout.buffer.write(frame('COLOR', 0, 0, struct.pack('<II4f', 16, 12, *cam) + rgb))
sys.stdout.buffer.write(frame('END', 1, 0, end(1)))" "$kind" >"$T/bad_$kind"
        expect_error "bad_value_$kind" 1 "${c#*:}" -- bash -c '"$1" <"$2"' _ "$BIN/facemark" "$T/bad_$kind"
    done
else
    skip bad_values "no models in $MODELS (scripts/fetch-face-models)"
fi
