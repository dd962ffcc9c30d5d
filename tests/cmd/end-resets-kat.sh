# END resets in the stateful video filters: a stream of two sessions one after the other
# (`cat a b`, as schemas/README.md allows: one END per utterance or take, the clock and the
# sequence numbers restarting) must give, for the second session, the frames the second
# session alone gives. Two tiny avsynth recordings (different identities and prompts)
# through facemark-sim; then mlfit (tracker: identity, smoothing, occlusion hold,
# frame matching) and compose (frame matching).
# Found by this test (the second session was fitted with none of its frames or the first
# one's identity; compose exited 1 "FIT at 0 us is older than the previous FIT"); fixed in
# mlfit (4e6c3ee) and compose (ef46ea3).
. "$(dirname "$0")/lib.sh"
model=$AVFACE_ROOT/data/face.model
[ -f "$model" ] || { fail end_resets "no committed face model $model"; exit 0; }
printf '( end_a "Yes, we saw the boats." )\n( end_b "Open it now." )\n' >"$T/prompts.data"
for s in 1 2; do
    "$BIN/avsynth" -q --out "$T/rec$s" --prompts "$T/prompts.data" --count 1 --first $((s - 1)) \
        --render --size 160x120 --pause 0.3:0.4 --identity-seed $((s + 40)) >/dev/null 2>&1
    "$BIN/kinect-grab" --replay "$T/rec$s" | "$BIN/facemark-sim" "$T/rec$s" >"$T/lm$s"
    "$BIN/mlfit" <"$T/lm$s" >"$T/fit$s" 2>/dev/null
    "$BIN/compose" <"$T/fit$s" >"$T/face$s" 2>/dev/null
done
cat "$T/lm1" "$T/lm2" | "$BIN/mlfit" >"$T/fit12" 2>"$T/err12"
echo $? >"$T/rc12"
cat "$T/fit1" "$T/fit2" | "$BIN/compose" >"$T/face12" 2>"$T/cerr12"
echo $? >"$T/crc12"
# second_session TYPE ALONE COMBINED: the TYPE frames after the first END of COMBINED equal
# ALONE's TYPE frames (count, times, every field; seq numbers aside).
cat >"$T/second.py" <<'PY'
import json, subprocess, sys
typ, alone, combined = sys.argv[1:4]
fc = sys.argv[4]
def frames(path):
    out = subprocess.run([fc, '--json'], stdin=open(path, 'rb'), capture_output=True, text=True).stdout
    return [json.loads(l) for l in out.splitlines()]
a = [f for f in frames(alone) if f['type'] == typ]
c = frames(combined)
ends = [i for i, f in enumerate(c) if f['type'] == 'END']
if len(ends) < 2:
    print(f'  {combined}: {len(ends)} END frames, want 2'); sys.exit(1)
b = [f for f in c[ends[0] + 1:] if f['type'] == typ]
if len(a) < 10 or len(b) != len(a):
    print(f'  {typ}: {len(b)} frames in the second session of the combined stream, {len(a)} alone'); sys.exit(1)
worst = 0.0
def diff(x, y):
    global worst
    if isinstance(x, list):
        return all(diff(p, q) for p, q in zip(x, y)) and len(x) == len(y)
    if isinstance(x, float) or isinstance(y, float):
        worst = max(worst, abs(x - y)); return True
    return x == y
for x, y in zip(a, b):
    x.pop('seq', None); y.pop('seq', None)
    if set(x) != set(y) or not all(diff(x[k], y[k]) for k in x):
        print(f'  {typ} at {x["t_us"]} us differs'); sys.exit(1)
print(f'  {typ}: {len(a)} frames of the second session, largest difference {worst:.3g}')
sys.exit(worst > 1e-6)
PY
check inputs_made test -s "$T/lm1" -a -s "$T/lm2" -a -s "$T/fit2" -a -s "$T/face2"
check mlfit_second_session_as_alone \
    bash -c "[ \$(cat '$T/rc12') -eq 0 ] && python3 '$T/second.py' FIT '$T/fit2' '$T/fit12' '$BIN/framecat'"
check compose_second_session_as_alone \
    bash -c "[ \$(cat '$T/crc12') -eq 0 ] && python3 '$T/second.py' FACE '$T/face2' '$T/face12' '$BIN/framecat'"
# The first session is unaffected by what follows it.
check mlfit_first_session_unchanged python3 -c "
import json, subprocess, sys
fc = '$BIN/framecat'
def fits(p):
    out = subprocess.run([fc, '--json'], stdin=open(p, 'rb'), capture_output=True, text=True).stdout
    return [json.loads(l) for l in out.splitlines() if '\"FIT\"' in l]
a, c = fits('$T/fit1'), fits('$T/fit12')
sys.exit(not (len(a) > 10 and all(x['w_exp'] == y['w_exp'] for x, y in zip(a, c))))"
