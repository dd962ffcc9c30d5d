# Program tests for aveval (Sec. 6.1 metrics): usage and data errors; the truth against itself
# (Avd 0, Cor 1); a constant neutral stream (Avd of the truth's mouth motion, Cor 0); a known
# jawOpen offset (Avd from an independent Python reading of the face model file,
# schemas/facemodel.md); at-or-before matching; segments from recording.txt and the truth's
# sil labels; --csv, --png, --reference.
. "$(dirname "$0")/lib.sh"

expect_ok help -- "$BIN/aveval" --help
check help_usage grep -q '^Usage: aveval' "$T/out"
expect_error no_truth 2 "exactly one of --truth" -- "$BIN/aveval"
expect_error both 2 "exactly one of --truth" -- "$BIN/aveval" --truth a --reference b
expect_error bad_type 2 "--type wants face, mouth or fit, got 'lips'" -- "$BIN/aveval" --truth a --type lips
expect_error bad_option 2 "unknown option '--bogus'" -- "$BIN/aveval" --bogus
expect_error bad_yaw 2 "yaw-deg" -- "$BIN/aveval" --truth a --yaw-deg -3

model="$AVFACE_ROOT/data/face.model"
if [ ! -f "$model" ]; then skip model "no $model"; exit 0; fi
expect_error missing_truth 1 "cannot open truth '/nonexistent/truth.frames'" -- bash -c "'$BIN/aveval' --truth /nonexistent/truth.frames </dev/null"

"$BIN/avsynth" -q --out "$T/rec" --count 1 --seed 4 --occlude 1.0:2.0 >/dev/null 2>&1
check avsynth_ok test -s "$T/rec/truth.frames"
truth="$T/rec/truth.frames"

# An independent reader: frames (schemas/README.md) and the additive model (facemodel.md).
cat >"$T/ref.py" <<'PY'
import struct, sys, math
def frames(path):
    d = open(path, 'rb').read(); p = 0
    while p < len(d):
        ty, n, t = struct.unpack_from('<H', d, p + 6)[0], struct.unpack_from('<I', d, p + 8)[0], struct.unpack_from('<q', d, p + 24)[0]
        yield ty, t, d[p + 32:p + 32 + n]; p += 32 + n
def faces(path):
    out = []
    for ty, t, pl in frames(path):
        if ty == 9:
            rot = struct.unpack_from('<4f', pl, 0); ne = struct.unpack_from('<I', pl, 28)[0]
            out.append((t, rot, list(struct.unpack_from('<%df' % ne, pl, 32))))
    return out
def end_frame(seq, t):
    import zlib
    pl = struct.pack('<Q', seq)  # END's payload: the count of frames before it
    return b'AVFR' + struct.pack('<HHIIQq', 1, 12, len(pl), zlib.crc32(pl) & 0xffffffff, seq, t) + pl
def face_frame(seq, t, rot, w):
    import zlib
    pl = struct.pack('<4f3fI', *rot, 0, 0, -70, len(w)) + struct.pack('<%df' % len(w), *w)
    return b'AVFR' + struct.pack('<HHIIQq', 1, 9, len(pl), zlib.crc32(pl) & 0xffffffff, seq, t) + pl
class Model:
    def __init__(self, path):
        d = open(path, 'rb').read()
        self.ne = struct.unpack_from('<I', d, 48)[0]
        sec = {}
        for k in range(20):
            i, ty, off, cnt = struct.unpack_from('<IIQQ', d, 256 + 24 * k); sec[i] = (off, cnt)
        def arr(i, f):
            off, cnt = sec[i]; return struct.unpack_from('<%d%s' % (cnt, f), d, off)
        names = d[sec[1][0]:sec[1][0] + sec[1][1]].split(b'\0')
        self.names = [n.decode() for n in names[:self.ne]]
        self.neutral, self.rowptr, self.col, self.val = arr(3, 'f'), arr(5, 'I'), arr(6, 'H'), arr(7, 'f')
        self.mouth = arr(18, 'I')
    def mouth_verts(self, w):
        out = []
        for v in self.mouth:
            p = list(self.neutral[3 * v:3 * v + 3])
            for e in range(self.rowptr[v], self.rowptr[v + 1]):
                j = self.col[e]
                for c in range(3): p[c] += w[j] * self.val[3 * e + c]
            out.append(p)
        return out
def mean_dist(a, b):
    return sum(math.dist(p, q) for p, q in zip(a, b)) / len(a)
PY
cat >"$T/make.py" <<'PY'
# make.py TRUTH MODEL DIR: DIR/MODE.frames and DIR/MODE.avd (the expected Avd) for the modes
# same (the truth's weights), neutral (all 0) and offset (jawOpen + 0.2), at every third truth
# frame's time + 3 ms (at-or-before matching)
import sys
sys.path.insert(0, sys.argv[3])
from ref import *
truth, m = faces(sys.argv[1]), Model(sys.argv[2])
jaw = m.names.index('jawOpen')
for mode in ('same', 'neutral', 'offset'):
    out, dists = [], []
    for k, (t, rot, w) in enumerate(truth[::3]):
        if mode == 'neutral': e = [0.0] * m.ne
        elif mode == 'offset': e = list(w); e[jaw] += 0.2
        else: e = list(w)
        out.append(face_frame(k, t + 3000, rot, e))
        if mode != 'same':
            dists.append(mean_dist(m.mouth_verts(e), m.mouth_verts(w)))
    out.append(end_frame(len(out), truth[-1][0] + 3000))  # a source's END after its frames
    open('%s/%s.frames' % (sys.argv[3], mode), 'wb').write(b''.join(out))
    open('%s/%s.avd' % (sys.argv[3], mode), 'w').write('%.6f\n' % (sum(dists) / len(dists) if dists else 0))
PY
python3 "$T/make.py" "$truth" "$model" "$T"
j() { python3 -c "import json,sys; d={o['segment']:o for o in map(json.loads, open(sys.argv[1]))}; print(d[sys.argv[2]][sys.argv[3]])" "$@"; }

"$BIN/aveval" --truth "$truth" --json <"$truth" >"$T/self.json" 2>"$T/self.err"
check self_exit test $? -eq 0
check self_avd0 test "$(j "$T/self.json" all avd_cm)" = 0
check self_cor1 python3 -c "import sys; assert float(sys.argv[1]) > 0.999999 and float(sys.argv[2]) > 0.999999" "$(j "$T/self.json" all cor)" "$(j "$T/self.json" all open_cor)"
check self_skips_still python3 -c "import sys; assert int(sys.argv[1]) > 0 and int(sys.argv[1]) + int(sys.argv[2]) == 147" "$(j "$T/self.json" all cor_trajectories)" "$(j "$T/self.json" all cor_skipped)"

"$BIN/aveval" --truth "$truth" --json <"$T/same.frames" >"$T/same.json"
check same_at_or_before test "$(j "$T/same.json" all avd_cm)" = 0

"$BIN/aveval" --truth "$truth" --json <"$T/neutral.frames" >"$T/neutral.json"
check neutral_avd python3 -c "import sys; a, b = float(sys.argv[1]), float(sys.argv[2]); assert b > 0.01 and abs(a - b) < 1e-4 * b + 1e-6, (a, b)" "$(j "$T/neutral.json" all avd_cm)" "$(cat "$T/neutral.avd")"
check neutral_cor0 test "$(j "$T/neutral.json" all cor)" = 0 -a "$(j "$T/neutral.json" all open_cor)" = 0

"$BIN/aveval" --truth "$truth" --json <"$T/offset.frames" >"$T/offset.json"
check offset_avd python3 -c "import sys; a, b = float(sys.argv[1]), float(sys.argv[2]); assert b > 0.01 and abs(a - b) < 1e-4 * b + 1e-6, (a, b)" "$(j "$T/offset.json" all avd_cm)" "$(cat "$T/offset.avd")"
check offset_cor_high python3 -c "import sys; assert float(sys.argv[1]) > 0.99" "$(j "$T/offset.json" all open_cor)"

# segments: occluded frames in [1.0, 2.0) s, silent frames inside sil labels, extreme yaw
cat >"$T/seg.py" <<'PY'
import sys, math, struct
sys.path.insert(0, sys.argv[2])
from ref import *
sil = []
for ty, t, pl in frames(sys.argv[1]):
    if ty == 11:
        dur, st, n = struct.unpack_from('<III', pl, 0)
        if pl[12:12 + n] == b'sil': sil.append((t, t + dur))
ev = [(t + 3000, rot) for t, rot, w in faces(sys.argv[1])[::3]]
occ = sum(1000000 <= t < 2000000 for t, r in ev)
si = sum(any(a <= t < b for a, b in sil) for t, r in ev)
def yaw(q):   # the model's +z axis in camera coordinates, from the rotation matrix
    w, x, y, z = q
    fx, fz = 2 * (x * z + w * y), 1 - 2 * (x * x + y * y)
    return math.degrees(math.atan2(fx, fz))
ex = sum(abs(yaw(r)) > float(sys.argv[3]) for t, r in ev)
print(len(ev), occ, len(ev) - occ, si, ex)
PY
read n_all n_occ n_clear n_sil n_ext < <(python3 "$T/seg.py" "$truth" "$T" 5)
"$BIN/aveval" --truth "$truth" --json --yaw-deg 5 <"$T/offset.frames" >"$T/seg.json"
got="$(j "$T/seg.json" all frames) $(j "$T/seg.json" occluded frames) $(j "$T/seg.json" clear frames) $(j "$T/seg.json" silent frames) $(j "$T/seg.json" extreme frames)"
check segments_counts test "$got" = "$n_all $n_occ $n_clear $n_sil $n_ext"
check segments_nonempty test "$n_occ" -gt 20 -a "$n_sil" -gt 5 -a "$n_ext" -gt 0 -a "$n_ext" -lt "$n_all"
mkdir -p "$T/rec2"
printf 'seed 1\nocclude 0.5 0.8 hand\nocclude 3.0 3.25 box\n' >"$T/rec2/recording.txt"
"$BIN/aveval" --truth "$truth" --recording "$T/rec2" --json <"$truth" >"$T/rec2.json"
check recording_ranges test "$(j "$T/rec2.json" occluded frames)" = 55
printf 'occlude 3.0 oops\n' >"$T/rec2/recording.txt"
expect_error bad_recording 1 "recording.txt' line 1: 'occlude 3.0 oops'" -- bash -c "'$BIN/aveval' --truth '$truth' --recording '$T/rec2' <'$truth'"

# table, csv, png
"$BIN/aveval" --truth "$truth" --csv "$T/e.csv" --png "$T/e.png" <"$T/neutral.frames" >"$T/table"
check table_rows bash -c "grep -q '^all  ' '$T/table' && grep -q '^occluded ' '$T/table' && grep -q '^silent ' '$T/table' && grep -q 'lip opening = model vertices' '$T/table'"
check csv_rows test "$(($(wc -l <"$T/e.csv") - 1))" = "$n_all"
check csv_header grep -q '^t_us,occluded,silent,extreme,err_cm,open_true_cm,open_est_cm,yaw_deg$' "$T/e.csv"
check png_size python3 -c "
import struct, sys
d = open(sys.argv[1], 'rb').read()
assert d[:8] == b'\x89PNG\r\n\x1a\n'
assert struct.unpack('>II', d[16:24]) == (1000, 300)
" "$T/e.png"

# --reference: a stream against itself, and the neutral one against the truth's FACEs
"$BIN/aveval" --reference "$T/offset.frames" --json <"$T/offset.frames" >"$T/r1.json"
check reference_self python3 -c "import sys; assert float(sys.argv[1]) == 0 and float(sys.argv[2]) > 0.999999" "$(j "$T/r1.json" all avd_cm)" "$(j "$T/r1.json" all open_cor)"
"$BIN/aveval" --reference "$T/same.frames" --json <"$T/offset.frames" >"$T/r2.json"
check reference_offset python3 -c "import sys; a, b = float(sys.argv[1]), float(sys.argv[2]); assert abs(a - b) < 1e-4 * b, (a, b)" "$(j "$T/r2.json" all avd_cm)" "$(cat "$T/offset.avd")"
check reference_no_silent bash -c "! grep -q '\"silent\"' '$T/r2.json'"

# bad inputs
python3 -c "import sys; sys.path.insert(0, '$T'); from ref import *; sys.stdout.buffer.write(end_frame(0, 0))" >"$T/end_only"
expect_error no_faces 1 "no FACE frames on stdin" -- bash -c "'$BIN/aveval' --truth '$truth' <'$T/end_only'"
expect_error empty_stdin 1 "stdin.*input ended without END" -- bash -c "'$BIN/aveval' --truth '$truth' </dev/null"
expect_error no_mouth 1 "no MOUTH frames on stdin" -- bash -c "'$BIN/aveval' --truth '$truth' --type mouth <'$truth'"
expect_error truth_without_faces 1 "truth '$T/same.in'.*no FACE frames" -- bash -c "cp '$T/end_only' '$T/same.in'; '$BIN/aveval' --truth '$T/same.in' <'$truth'"
PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys, struct
from frames import *
sys.stdout.buffer.write(frame('FACE', 0, 0, struct.pack('<4f3fI', 1, 0, 0, 0, 0, 0, -70, 3) + struct.pack('<3f', 0, 0, 0)))" >"$T/small"
expect_error n_exp 1 "stdin: FACE frame at 0 us has 3 expression weights, the face model 53" -- bash -c "'$BIN/aveval' --truth '$truth' <'$T/small'"
head -c 50 /dev/urandom >"$T/junk"
expect_error garbage 1 "stdin" -- bash -c "'$BIN/aveval' --truth '$truth' <'$T/junk'"
expect_error late_stream 1 "none of the" -- bash -c "python3 -c \"
import sys; sys.path.insert(0, '$T')
from ref import *
sys.stdout.buffer.write(face_frame(0, -10**9, (1, 0, 0, 0), [0.0] * 53) + end_frame(1, -10**9))\" | '$BIN/aveval' --truth '$truth'"
