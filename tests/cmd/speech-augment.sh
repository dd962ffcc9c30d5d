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
expect_error nan_sample 1 "(NaN or infinite sample|samples\[1\] is NaN)" -- bash -c "'$P' <'$T/nan'"
expect_error too_long 1 "runs past 2 s without an END frame" -- bash -c "'$P' --max-seconds 2 <'$T/long'"
# A stream cut before its END is the frame reader's error (issue 12): the held utterance is
# not written.
expect_error no_end_is_error 1 "input ended without END" -- bash -c "'$P' <'$T/long'"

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

# --lead-in: silence before the speech, labelled sil, everything after it moved; with noise, the
# SNR is the speech's, and the lead-in is noise too.
"$P" --lead-in 0.5 <"$T/one" | sum >"$T/lead.json"
check lead_in_prepends_silence python3 -c "
import json; a, b = json.load(open('$T/in.json'))[0], json.load(open('$T/lead.json'))[0]
assert b['t0'] == a['t0'] and len(b['samples']) == len(a['samples']) + 8000, len(b['samples'])
assert all(v == 0 for v in b['samples'][:8000]) and b['samples'][8000:] == a['samples']
assert b['labels'][0] == [a['t0'], a['t0'] + 500000, 'sil'], b['labels'][0]
assert [l[2] for l in b['labels'][1:]] == [l[2] for l in a['labels']]
assert all(y[0] == x[0] + 500000 and y[1] == x[1] + 500000 for x, y in zip(a['labels'], b['labels'][1:]))
assert abs(b['end'] - (a['end'] + 500000)) <= 63, (a['end'], b['end'])"
"$P" --lead-in 0.5 --noise-snr 10 --seed 3 <"$T/one" | sum >"$T/leadn.json"
check lead_in_noise_snr_of_speech python3 -c "
import json, math; a, b = json.load(open('$T/in.json'))[0], json.load(open('$T/leadn.json'))[0]
x, y = a['samples'], b['samples']
lead = y[:8000]; d = [q - p for p, q in zip(x, y[8000:])]
ps = sum(v * v for v in x) / len(x)
pn = (sum(v * v for v in lead) + sum(v * v for v in d)) / len(y)
assert abs(10 * math.log10(ps / pn) - 10) < 0.01, 10 * math.log10(ps / pn)
pl = sum(v * v for v in lead) / 8000
assert abs(10 * math.log10(ps / pl) - 10) < 1, 10 * math.log10(ps / pl)"
# --noise-file: a recorded noise (here a 440 Hz tone) mixed at the SNR: the added signal is
# that tone (880 zero crossings a second) at exactly -10 dB.
sox -n -r 16000 -c 1 "$T/tone.wav" synth 0.7 sine 440
"$P" --noise-file "$T/tone.wav" --noise-snr 10 --seed 4 <"$T/one" | sum >"$T/tone.json"
check noise_file_mixed python3 -c "
import json, math; a, b = json.load(open('$T/in.json'))[0], json.load(open('$T/tone.json'))[0]
x, y = a['samples'], b['samples']
assert len(x) == len(y)
d = [q - p for p, q in zip(x, y)]
ps, pn = sum(v * v for v in x) / len(x), sum(v * v for v in d) / len(d)
assert abs(10 * math.log10(ps / pn) - 10) < 0.01, 10 * math.log10(ps / pn)
zc = sum(1 for i in range(1, len(d)) if (d[i - 1] < 0) != (d[i] < 0)) / (len(d) / 16000)
assert abs(zc - 880) < 20, zc"
"$P" --noise-file "$T/tone.wav" --noise-snr 10 --seed 5 <"$T/one" | sum >"$T/tone5.json"
check noise_file_offset_per_seed bash -c "! cmp -s '$T/tone.json' '$T/tone5.json'"
sox -n -r 16000 -c 1 "$T/zero.wav" trim 0 0.5
expect_error noise_file_missing 1 "--noise-file: .*'$T/none.wav'" -- bash -c "'$P' --noise-file '$T/none.wav' --noise-snr 10 <'$T/one'"
expect_error noise_file_silent 1 "--noise-file '$T/zero.wav' is empty or silent" -- bash -c "'$P' --noise-file '$T/zero.wav' --noise-snr 10 <'$T/one'"
expect_error lead_in_range 2 "--lead-in 31 is out of range" -- "$P" --lead-in 31
