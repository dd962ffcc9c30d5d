# Program tests for compose (Sec. 5.4): --help, usage errors, one FACE per FIT with its pose,
# the MOUTH matched by time when it arrives a few frames after its FIT, w^M = w^exp giving
# w^exp, mouth-only / brow-only expressions from the right input, FITs without MOUTH, the
# bounded wait (lipregress's latest MOUTH still taken; no wait once a session shows no MOUTH), --drop-input, --stats, bad input. The projection itself: tests/unit/test_compose.c.
. "$(dirname "$0")/lib.sh"

expect_ok help -- "$BIN/compose" --help
check help_usage grep -q '^Usage: compose' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$BIN/compose" --bogus
expect_error needs_value 2 "needs a value" -- "$BIN/compose" --max-wait-ms
expect_error bad_wait 2 "max-wait-ms" -- "$BIN/compose" --max-wait-ms -1
expect_error missing_model 1 "/nonexistent.model" -- "$BIN/compose" -m /nonexistent.model </dev/null

model="$AVFACE_ROOT/data/face.model"
if [ ! -f "$model" ]; then skip model "no $model"; exit 0; fi
expect_error bad_region 2 "no region 'elbow'.*mouth" -- "$BIN/compose" --mouth-region elbow </dev/null
expect_error bad_domain 2 "domain: no region 'knee'" -- "$BIN/compose" --domain knee </dev/null

# gen.py MODE > stream: 12 FITs at 30 Hz (the ARKit-named 53 weights of the face model), a
# LABEL frame between them, and MOUTH frames per MODE:
#   same   w^M = w^exp, each MOUTH two FITs after its FIT in the stream
#   jaw    w^exp = jawOpen 0.3, w^M = jawOpen 0.8
#   brow   w^exp = browInnerUp_L 0.7, w^M = 0
#   none   no MOUTH at all
#   gap    like same but FIT 5 has no MOUTH
#   late   each MOUTH right after the first FIT more than 100 ms after its own (4 FITs on):
#          the latest lipregress writes it with its --max-wait-ms 100
#   resume no MOUTH for FITs 0-5, then each MOUTH two FITs after its FIT
cat >"$T/gen.py" <<'PY'
import sys, struct
sys.path.insert(0, sys.argv[2])
from frames import *
mode = sys.argv[1]
names = model_expr_names(sys.argv[3])
NE = len(names)
jaw, brow = names.index('jawOpen'), names.index('browInnerUp_L')
out, seq = [], 0
def put(t, ty, t_us, p):
    global seq
    out.append(frame(ty, seq, t_us, p)); seq += 1
def fit(k):
    w = [((k * 7 + j * 3) % 10) / 10.0 * 0.8 + 0.1 for j in range(NE)]
    if mode in ('jaw', 'brow'):
        w = [0.0] * NE
    if mode == 'brow':
        w[brow] = 0.7
    if mode == 'jaw':
        w[jaw] = 0.3
    rot = [0.99, 0.1, 0.05, 0.01]; tr = [1.0 * k, -2.0, -70.0]
    p = struct.pack('<I4f3fff', 1, *rot, *tr, 0.9, 0.1) + struct.pack('<I', 0)
    p += struct.pack('<I%df' % NE, NE, *w) + struct.pack('<I', 0)
    return p, w
def mouth(w):
    if mode in ('jaw', 'brow'):
        w = [0.0] * NE
    if mode == 'jaw':
        w[jaw] = 0.8
    return struct.pack('<fffII', 1, 0.9, 0.5, 0, NE) + struct.pack('<%df' % NE, *w)
pending = []
for k in range(12):
    t = k * 33333
    p, w = fit(k)
    put(0, 'FIT', t, p)
    if mode == 'late' and len(pending) == 4:
        tm, pm = pending.pop(0); put(0, 'MOUTH', tm, pm)
    put(0, 'LABEL', t + 5, struct.pack('<III', 10000, 0, 3) + b'sil')
    if mode != 'none' and not (mode == 'gap' and k == 5) and not (mode == 'resume' and k < 6):
        pending.append((t, mouth(w)))
    while len(pending) > (4 if mode == 'late' else 2):
        tm, pm = pending.pop(0); put(0, 'MOUTH', tm, pm)
for tm, pm in pending:
    put(0, 'MOUTH', tm, pm)
put(0, 'END', 12 * 33333, end(seq))
sys.stdout.buffer.write(b''.join(out))
PY
gen() { python3 "$T/gen.py" "$1" "$AVFACE_ROOT/tests" "$model" >"$T/$1.in"; }
for mode in same jaw brow none gap late resume; do gen $mode; done
"$BIN/compose" --stats <"$T/same.in" >"$T/same.out" 2>"$T/same.err"
check same_exit test $? -eq 0
check same_stats grep -q '^compose: 12 FIT frames, 12 FACE frames, 12 with MOUTH, 0 without' "$T/same.err"
"$BIN/framecat" --validate "$T/same.out" >/dev/null 2>&1
check same_valid test $? -eq 0
"$BIN/framecat" --json "$T/same.out" >"$T/same.json"
"$BIN/framecat" --json "$T/same.in" >"$T/same.in.json"
# one FACE per FIT, at its time, with its pose and (w^M = w^exp) its weights; END last
check same_faces python3 -c "
import json, sys
fits = [json.loads(l) for l in open(sys.argv[1]) if '\"FIT\"' in l]
outs = [json.loads(l) for l in open(sys.argv[2])]
faces = [o for o in outs if o['type'] == 'FACE']
assert len(faces) == len(fits) == 12, (len(faces), len(fits))
assert outs[-1]['type'] == 'END'
assert sum(o['type'] == 'MOUTH' for o in outs) == 12 and sum(o['type'] == 'LABEL' for o in outs) == 12
for f, g in zip(fits, faces):
    assert f['t_us'] == g['t_us']
    assert all(abs(a - b) < 1e-6 for a, b in zip(f['rotation'] + f['translation'], g['rotation'] + g['translation']))
    d = max(abs(a - b) for a, b in zip(f['w_exp'], g['w_exp']))
    assert d < 1e-4, d
" "$T/same.in.json" "$T/same.json"

# mouth-only from w^M (jawOpen: the visual 0.3 is overridden by the mouth's 0.8), brow-only
# from w^exp (browInnerUp_L; ICT splits L/R; a brow of 0 in w^M does not matter). The jaw
# leaks ~0.2 into the brow: ICT's teeth and gums are in the mouth region (see --domain).
"$BIN/compose" <"$T/jaw.in" | "$BIN/framecat" --json >"$T/jaw.json"
"$BIN/compose" <"$T/brow.in" | "$BIN/framecat" --json >"$T/brow.json"
cat >"$T/jb.py" <<'PY'
import json, sys
sys.path.insert(0, sys.argv[4])
from frames import model_expr_names
names = model_expr_names(sys.argv[1])
jaw, brow = names.index('jawOpen'), names.index('browInnerUp_L')
for mode, path in (('jaw', sys.argv[2]), ('brow', sys.argv[3])):
    faces = [json.loads(l) for l in open(path) if '"FACE"' in l]
    assert len(faces) == 12
    for f in faces:
        w = f['w_exp']
        assert all(0 <= x <= 1 for x in w)
        if mode == 'jaw':
            assert abs(w[jaw] - 0.8) < 0.05 and w[brow] < 0.25, (w[jaw], w[brow])
        else:
            assert abs(w[brow] - 0.7) < 0.02 and w[jaw] < 0.02, (w[jaw], w[brow])
PY
check jaw_from_mouth_brow_from_fit python3 "$T/jb.py" "$model" "$T/jaw.json" "$T/brow.json" \
    "$AVFACE_ROOT/tests"

# no MOUTH at all: w = w^exp, counted
"$BIN/compose" --stats <"$T/none.in" >"$T/none.out" 2>"$T/none.err"
check none_stats grep -q '^compose: 12 FIT frames, 12 FACE frames, 0 with MOUTH, 12 without' "$T/none.err"
"$BIN/framecat" --json "$T/none.out" >"$T/none.json"
check none_w_exp python3 -c "
import json, sys
fits = [json.loads(l) for l in open(sys.argv[1]) if '\"FIT\"' in l]
faces = [json.loads(l) for l in open(sys.argv[2]) if '\"FACE\"' in l]
assert len(faces) == 12 and all(f['w_exp'] == g['w_exp'] for f, g in zip(fits, faces))
" <("$BIN/framecat" --json "$T/none.in") "$T/none.json"

# FIT 5 without MOUTH: it must not take FIT 4's MOUTH (nor wait forever)
"$BIN/compose" --stats <"$T/gap.in" >"$T/gap.out" 2>"$T/gap.err"
check gap_stats grep -q '^compose: 12 FIT frames, 12 FACE frames, 11 with MOUTH, 1 without' "$T/gap.err"
# lipregress's latest MOUTH (right after the FIT that ended its own 100 ms wait) is still
# taken with the same 100 ms here: the wait ends only at the frame after that FIT
for w in "" "--max-wait-ms 100"; do
    "$BIN/compose" --stats $w <"$T/late.in" >"$T/late.out" 2>"$T/late.err"
    check "late_mouth_taken${w:+_100}" grep -q '^compose: 12 FIT frames, 12 FACE frames, 12 with MOUTH, 0 without' "$T/late.err"
done
# ... and 90 ms is too short for it (the MOUTH of FIT k arrives after FIT k + 4)
"$BIN/compose" --stats --max-wait-ms 90 <"$T/late.in" >/dev/null 2>"$T/late90.err"
check late_mouth_missed_90 grep -q '^compose: 12 FIT frames, 12 FACE frames, [0-9] with MOUTH' "$T/late90.err"
# No MOUTH in the stream (no lipregress upstream): only the first FIT waits its 100 ms; from
# then on each FACE follows its FIT at once (before the next FIT is passed on).
check none_no_wait_after_first python3 -c "
import json, sys
outs = [json.loads(l) for l in open(sys.argv[1])]
pos = {(o['type'], o['t_us']): i for i, o in enumerate(outs)}
t = [k * 33333 for k in range(12)]
assert pos[('FACE', t[0])] > pos[('FIT', t[4])], 'the first FIT waits for a MOUTH'
for k in range(4, 11):
    assert pos[('FACE', t[k])] < pos[('FIT', t[k + 1])], k
" "$T/none.json"
# A MOUTH arriving later ends that: FITs 6-8 were answered before MOUTH 6 came, 9-11 wait
# for theirs again.
"$BIN/compose" --stats <"$T/resume.in" >/dev/null 2>"$T/resume.err"
check resume_waits_again grep -q '^compose: 12 FIT frames, 12 FACE frames, 3 with MOUTH, 9 without' "$T/resume.err"
# a wait of 0: FACEs follow at once, without MOUTHs that come later in the stream
"$BIN/compose" --stats --max-wait-ms 0 <"$T/same.in" >"$T/w0.out" 2>"$T/w0.err"
check wait_zero grep -q '^compose: 12 FIT frames, 12 FACE frames, 1 with MOUTH, 11 without' "$T/w0.err"

"$BIN/compose" --drop-input <"$T/same.in" | "$BIN/framecat" --count >"$T/drop.cnt"
check drop_input bash -c "! grep -q '^FIT\|^MOUTH' '$T/drop.cnt' && grep -q '^FACE 12' '$T/drop.cnt' && grep -q '^LABEL 12' '$T/drop.cnt'"

# bad input: a FIT of another model size; MOUTH out of order; garbage
PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys, struct
from frames import *
p = struct.pack('<I4f3fff', 1, 1, 0, 0, 0, 0, 0, -70, 1, 0) + struct.pack('<I', 0) + struct.pack('<I10f', 10, *([0.0] * 10)) + struct.pack('<I', 0)
sys.stdout.buffer.write(frame('FIT', 0, 0, p))" >"$T/bad_n"
expect_error bad_n_exp 1 "input frame 0: FIT frame has 10 expression weights.*53" -- bash -c "'$BIN/compose' <'$T/bad_n'"
PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys, struct
from frames import *
m = struct.pack('<fffII', 1, 1, 0.5, 0, 53) + bytes(53 * 4)
sys.stdout.buffer.write(frame('MOUTH', 0, 100, m) + frame('MOUTH', 1, 50, m))" >"$T/bad_order"
"$BIN/compose" <"$T/bad_order" >"$T/bo.out" 2>"$T/bo.err"
check bad_order_exit test $? -eq 1
check bad_order_msg grep -q '^compose: input frame 1: MOUTH at 50 us is older' "$T/bo.err"
head -c 100 /dev/urandom >"$T/junk"
expect_error garbage 1 "stdin" -- bash -c "'$BIN/compose' <'$T/junk'"
