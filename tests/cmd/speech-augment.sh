# Program tests for speech-augment: identity without options, exact gain, label retiming under
# --speed, utterance boundaries, pass-through, determinism, and bad input.
. "$(dirname "$0")/lib.sh"
P="$BIN/speech-augment"
FR="$(dirname "$0")/../frames.py"

printf '( t1 "Hello world, this is a test." )\n' >"$T/p.data"
"$BIN/tts-label" "$T/p.data" >"$T/one"
cat "$T/one" "$T/one" >"$T/two"

expect_ok help -- "$P" --help
check help_usage grep -q '^Usage: speech-augment' "$T/out"
expect_error bad_option 2 "unknown option '--frobnicate'" -- "$P" --frobnicate
expect_error file_argument 2 "no file arguments" -- "$P" some.frames
expect_error speed_range 2 "--speed 3 is out of range" -- "$P" --speed 3
expect_error needs_value 2 "option '--gain' needs a value" -- "$P" --gain
head -c 1000 "$T/one" >"$T/trunc"
expect_error truncated 1 "truncated" -- bash -c "'$P' <'$T/trunc'"

# Streams from the independent writer: 8 kHz audio, a NaN sample, a long utterance.
python3 - "$FR" "$T" <<'PY'
import importlib.util, math, sys
spec = importlib.util.spec_from_file_location('frames', sys.argv[1]); fr = importlib.util.module_from_spec(spec); spec.loader.exec_module(fr)
T = sys.argv[2]
open(T + '/8k', 'wb').write(fr.frame('AUDIO', 0, 0, fr.audio([0.1] * 80, 8000)))
open(T + '/nan', 'wb').write(fr.frame('AUDIO', 0, 0, fr.audio([0.1, math.nan] + [0.0] * 158)))
out = b''.join(fr.frame('AUDIO', i, i * 10000, fr.audio([0.01 * math.sin(i + k) for k in range(160)])) for i in range(250))
open(T + '/long', 'wb').write(out)
PY
expect_error wrong_rate 1 "AUDIO at 8000 Hz, want 16000 Hz .*wav2frames" -- bash -c "'$P' <'$T/8k'"
expect_error nan_sample 1 "NaN or infinite sample" -- bash -c "'$P' <'$T/nan'"
expect_error too_long 1 "runs past 2 s without an END frame" -- bash -c "'$P' --max-seconds 2 <'$T/long'"
expect_ok no_end_ok -- bash -c "'$P' <'$T/long' >'$T/long.out'"
check no_end_gets_end bash -c "'$BIN/framecat' --json <'$T/long.out' | tail -1 | grep -q '\"END\"'"

# summary.py: samples, the label spans (start, end, name) and END t_us of each utterance, as JSON.
cat >"$T/summary.py" <<'PY'
import json, sys
utts, cur = [], {'samples': [], 'labels': [], 'other': []}
for line in sys.stdin:
    f = json.loads(line)
    if f['type'] == 'AUDIO':
        cur.setdefault('t0', f['t_us'])
        cur['samples'] += f['samples']
    elif f['type'] == 'LABEL':
        cur['labels'].append((f['t_us'], f['t_us'] + f['duration_us'], f['name']))
    elif f['type'] == 'END':
        cur['end'] = f['t_us']; utts.append(cur); cur = {'samples': [], 'labels': [], 'other': []}
    else:
        cur['other'].append((f['type'], f['t_us']))
json.dump(utts, sys.stdout)
PY
sum() { "$BIN/framecat" --json | python3 "$T/summary.py"; }
sum <"$T/one" >"$T/in.json"
"$P" <"$T/one" | sum >"$T/id.json"
check identity_without_options python3 -c "
import json; a, b = json.load(open('$T/in.json')), json.load(open('$T/id.json'))
assert len(a) == len(b) == 1
assert a[0]['samples'] == b[0]['samples'] and a[0]['labels'] == b[0]['labels'], 'changed'
assert abs(a[0]['end'] - b[0]['end']) <= 63"
"$P" --gain 6 <"$T/one" | sum >"$T/gain.json"
check gain_exact python3 -c "
import json; a, b = json.load(open('$T/in.json'))[0], json.load(open('$T/gain.json'))[0]
g = 10 ** (6 / 20)
assert len(a['samples']) == len(b['samples'])
assert max(abs(y - g * x) for x, y in zip(a['samples'], b['samples'])) < 1e-5"
"$P" --speed 1.25 <"$T/one" | sum >"$T/fast.json"
check speed_retimes_labels python3 -c "
import json; a, b = json.load(open('$T/in.json'))[0], json.load(open('$T/fast.json'))[0]
n, m = len(a['samples']), len(b['samples'])
assert abs(m - n / 1.25) <= 2, (n, m)
la, lb = a['labels'], b['labels']
assert [l[2] for l in la] == [l[2] for l in lb], 'label names changed'
assert lb[0][0] == la[0][0] and all(lb[i][1] == lb[i + 1][0] for i in range(len(lb) - 1)), 'labels do not tile'
for x, y in zip(la, lb):
    assert abs(y[0] - x[0] / 1.25) <= 1 and abs(y[1] - x[1] / 1.25) <= 1, (x, y)
assert abs(lb[-1][1] - m * 62.5) < 200, (lb[-1][1], m * 62.5)"

# Two utterances: two END frames, each utterance on its own clock, settings drawn per utterance.
"$P" --augment-random --seed 5 <"$T/two" | sum >"$T/two.json"
check two_utterances python3 -c "
import json; u = json.load(open('$T/two.json'))
assert len(u) == 2 and u[0]['t0'] == u[1]['t0'] == 0
assert u[0]['samples'] != u[1]['samples'], 'same augmentation for both'"
"$P" --augment-random --seed 5 <"$T/two" >"$T/r1"
"$P" --augment-random --seed 5 <"$T/two" >"$T/r2"
"$P" --augment-random --seed 6 <"$T/two" >"$T/r3"
check deterministic cmp -s "$T/r1" "$T/r2"
check seed_matters bash -c "! cmp -s '$T/r1' '$T/r3'"
"$P" --augment-random --seed 5 <"$T/one" >"$T/r4"
check output_valid "$BIN/framecat" --validate "$T/r4"
# Other frames pass through, retimed by --speed.
python3 - "$FR" "$T" <<'PY'
import importlib.util, struct, sys
spec = importlib.util.spec_from_file_location('frames', sys.argv[1]); fr = importlib.util.module_from_spec(spec); spec.loader.exec_module(fr)
T = sys.argv[2]
out = fr.frame('AUDIO', 0, 1000000, fr.audio([0.1] * 1600))
out += fr.frame('PLP', 1, 1050000, struct.pack('<II', 0, 13) + struct.pack('<13f', *range(13)))
out += fr.frame('AUDIO', 2, 1100000, fr.audio([0.1] * 1600))
out += fr.frame('END', 3, 1200000, fr.end(3))
open(T + '/mixed', 'wb').write(out)
PY
"$P" --speed 2 <"$T/mixed" | sum >"$T/mixed.json"
check passthrough_retimed python3 -c "
import json; u = json.load(open('$T/mixed.json'))[0]
assert u['t0'] == 1000000 and u['other'] == [['PLP', 1025000]], u['other']
assert abs(len(u['samples']) - 1600) <= 2"
