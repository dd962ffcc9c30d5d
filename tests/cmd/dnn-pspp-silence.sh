# dnn-pspp --silence-score (lib/dnn/silence.h, issue 16) and plp-extract --keep-audio: the score
# replaces only the silence element, needs the AUDIO frames and consumes them, follows the
# audio's energy above its noise floor, is causal (a later part of the stream changes nothing
# before it), and rejects bad options and streams without audio with one line.
. "$(dirname "$0")/lib.sh"
P="$BIN/dnn-pspp"
M="$AVFACE_ROOT/data/acoustic.model"
[ -f "$M" ] || { skip silence_score "no $M"; exit 0; }

# 3 s: faint noise (-60 dBFS), 1 s of a loud 140 Hz sawtooth vowel-like tone, faint noise.
sox -R -n -r 16000 -c 1 "$T/n.wav" synth 1 whitenoise vol 0.001
sox -R -n -r 16000 -c 1 "$T/t.wav" synth 1 sawtooth 140 vol 0.5 lowpass 3000
sox -m "$T/t.wav" "$T/n.wav" "$T/v.wav"
sox "$T/n.wav" "$T/v.wav" "$T/n.wav" "$T/a.wav"
"$BIN/wav2frames" "$T/a.wav" >"$T/a.audio"
"$BIN/plp-extract" <"$T/a.audio" >"$T/plp"
"$BIN/plp-extract" --keep-audio <"$T/a.audio" >"$T/plpa"
"$BIN/framecat" --count "$T/a.audio" >"$T/cnt0"
"$BIN/framecat" --count "$T/plpa" >"$T/cnta"
check keep_audio_passes_audio bash -c "grep -q '^AUDIO [1-9]' '$T/cnt0' && [ \"\$(grep '^AUDIO' '$T/cnta')\" = \"\$(grep '^AUDIO' '$T/cnt0')\" ]"
check keep_audio_plp bash -c "grep -qx 'PLP 298' '$T/cnta'"
check keep_audio_same_plp cmp <("$BIN/framecat" --json "$T/plp" | grep '"PLP"' | sed 's/"seq":[0-9]*,//') \
    <("$BIN/framecat" --json "$T/plpa" | grep '"PLP"' | sed 's/"seq":[0-9]*,//')
# Each AUDIO frame comes before the PLP frames it completes.
check keep_audio_order bash -c "'$BIN/framecat' --json '$T/plpa' | python3 -c '
import json, sys
got = 0; n = 0; ok = True
for l in sys.stdin:
    d = json.loads(l)
    if d[\"type\"] == \"AUDIO\": got += len(d[\"samples\"])
    elif d[\"type\"] == \"PLP\": n += 1; ok &= got >= (d[\"t_us\"] + 12500) * 16 // 1000
sys.exit(0 if ok and n == 298 else 1)'"

# Plain run vs scored run: the same posteriors, AUDIO consumed, one PSPP per PLP.
"$P" --model "$M" <"$T/plp" >"$T/plain" 2>"$T/err"
"$P" --model "$M" --silence-score --silence-weights 0,0,-1,0,0.02,0 --silence-trace "$T/trace" \
    <"$T/plpa" >"$T/scored" 2>"$T/err2"
check scored_exit_clean test ! -s "$T/err2"
"$BIN/framecat" --count "$T/scored" >"$T/cnts"
check scored_audio_consumed bash -c "! grep -q '^AUDIO' '$T/cnts'"
check scored_one_pspp_per_plp bash -c "[ \"\$(grep '^PSPP' '$T/cnts' | cut -d' ' -f2)\" = \"\$(grep '^PLP' '$T/cnta' | cut -d' ' -f2)\" ]"
check trace_line_per_pspp bash -c "[ \$(wc -l <'$T/trace') -eq \$(grep '^PSPP' '$T/cnts' | cut -d' ' -f2) ] && awk 'NF != 10 || (\$9 != 0 && \$9 != 1) || \$10 != \$8 { exit 1 }' '$T/trace'"
"$BIN/framecat" --json "$T/plain" | grep '"PSPP"' >"$T/plain.json"
"$BIN/framecat" --json "$T/scored" | grep '"PSPP"' >"$T/scored.json"
# With w_snr = -1 alone the score is sigmoid(-snr/10): 0.5 in the noise before the tone (the
# floor), under 0.1 inside the tone (~50 dB above), the posteriors untouched.
check score_follows_energy python3 - "$T/plain.json" "$T/scored.json" <<'PY'
import json, sys
a = [json.loads(l) for l in open(sys.argv[1])]
b = [json.loads(l) for l in open(sys.argv[2])]
assert len(a) == len(b) and len(a) > 290, len(a)
assert all(x['t_us'] == y['t_us'] and x['posteriors'] == y['posteriors'] for x, y in zip(a, b))
noise = [y['silence'] for y in b if 200000 < y['t_us'] < 900000]
tone = [y['silence'] for y in b if 1100000 < y['t_us'] < 1900000]
assert min(noise) > 0.35 and max(tone) < 0.1, (min(noise), max(tone))
PY
# Default weights: the faint noise is silence, the tone speech.
"$P" --model "$M" --silence-score <"$T/plpa" | "$BIN/framecat" --json | grep '"PSPP"' >"$T/def.json"
check default_score_decides python3 - "$T/def.json" <<'PY'
import json, sys
b = [json.loads(l) for l in open(sys.argv[1])]
noise = [y['silence'] >= 0.4 for y in b if 200000 < y['t_us'] < 900000 or 2200000 < y['t_us'] < 2900000]
tone = [y['silence'] < 0.4 for y in b if 1100000 < y['t_us'] < 1900000]
assert sum(noise) / len(noise) > 0.95 and sum(tone) / len(tone) > 0.95, (sum(noise), len(noise), sum(tone), len(tone))
PY
# The onset gate alone (ten weights: w_gate 5, onset 6 dB over 3 windows): sigmoid(5) before
# the tone's onset, sigmoid(0) = 0.5 from it on for good, the noise after it included.
"$P" --model "$M" --silence-score --silence-weights 0,0,0,0,0.02,0,0,5,6,3 <"$T/plpa" |
    "$BIN/framecat" --json | grep '"PSPP"' >"$T/gate.json"
check gate_until_onset python3 - "$T/gate.json" <<'PY'
import json, math, sys
b = [json.loads(l) for l in open(sys.argv[1])]
pre = 1 / (1 + math.exp(-5))
before = [y['silence'] for y in b if y['t_us'] < 980000]
after = [y['silence'] for y in b if y['t_us'] > 1030000]
assert len(before) > 90 and all(abs(v - pre) < 1e-6 for v in before), before[:3]
assert len(after) > 190 and all(abs(v - 0.5) < 1e-6 for v in after), after[:3]
PY
# The recent level alone (twelve weights: w_recent -3 over 20 windows): the trace's recent is
# the largest level of the last 20 windows, the score sigmoid(-3 recent); just after the tone
# (50-150 ms) the faint noise's own level is low but its recent level is the tone's.
"$P" --model "$M" --silence-score --silence-weights 0,0,0,0,0.02,0,0,0,6,3,-3,20 \
    --silence-trace "$T/trace-r" <"$T/plpa" >/dev/null
check recent_level python3 - "$T/trace-r" <<'PY'
import math, sys
rows = [l.split() for l in open(sys.argv[1])]
t = [int(r[0]) for r in rows]
level = [float(r[7]) for r in rows]
recent = [float(r[9]) for r in rows]
score = [float(r[6]) for r in rows]
assert len(rows) == 298
assert all(recent[k] == max(level[max(0, k - 19):k + 1]) for k in range(len(rows)))
assert all(abs(score[k] - 1 / (1 + math.exp(3 * recent[k]))) < 2e-4 for k in range(len(rows)))
after = [k for k in range(len(rows)) if 2050000 < t[k] < 2150000]
assert after and all(recent[k] > 0.5 and level[k] < 0.3 for k in after), [(level[k], recent[k]) for k in after]
late = [k for k in range(len(rows)) if 2400000 < t[k] < 2900000]
assert all(recent[k] < 0.3 for k in late)
PY
# A loud lead-in: 1 s of pink noise at -25 dBFS (a room with babble or a fan), then the tone
# 15 dB above it, then the noise: the default score calls the lead-in and the noise after the
# tone silence and the tone speech.
sox -R -n -r 16000 -c 1 "$T/pn.wav" synth 1 pinknoise vol 0.08
sox -R -n -r 16000 -c 1 "$T/pt.wav" synth 1 sawtooth 140 vol 0.45 lowpass 3000
sox -m "$T/pt.wav" "$T/pn.wav" "$T/pv.wav"
sox "$T/pn.wav" "$T/pv.wav" "$T/pn.wav" "$T/loud.wav"
"$BIN/wav2frames" "$T/loud.wav" | "$BIN/plp-extract" --keep-audio >"$T/loud.plpa"
"$P" --model "$M" --silence-score <"$T/loud.plpa" | "$BIN/framecat" --json | grep '"PSPP"' >"$T/loud.json"
check loud_lead_in_is_silence python3 - "$T/loud.json" <<'PY'
import json, sys
b = [json.loads(l) for l in open(sys.argv[1])]
lead = [y['silence'] >= 0.4 for y in b if 100000 < y['t_us'] < 950000]
tone = [y['silence'] < 0.4 for y in b if 1100000 < y['t_us'] < 1900000]
tail = [y['silence'] >= 0.4 for y in b if 2200000 < y['t_us'] < 2900000]
assert min(len(lead), len(tone), len(tail)) > 60
assert sum(lead) / len(lead) > 0.95 and sum(tone) / len(tone) > 0.95 and sum(tail) / len(tail) > 0.9, \
    (sum(lead), len(lead), sum(tone), len(tone), sum(tail), len(tail))
PY
# Causal: cutting the stream after 1.5 s changes none of the scores before the cut.
PYTHONPATH="$AVFACE_ROOT/tests" python3 - "$T/plpa" "$T/cut" <<'PY'
import struct, sys
from frames import frame, end
d = open(sys.argv[1], 'rb').read(); out = bytearray(); off = 0; n = 0
while off + 32 <= len(d):
    ln = struct.unpack_from('<I', d, off + 8)[0]; t = struct.unpack_from('<q', d, off + 24)[0]
    if t < 1500000: out += d[off:off + 32 + ln]; n += 1
    off += 32 + ln
open(sys.argv[2], 'wb').write(out + frame('END', n, 1500000, end(n)))
PY
"$P" --model "$M" --silence-score <"$T/cut" 2>/dev/null | "$BIN/framecat" --json 2>/dev/null | grep '"PSPP"' >"$T/cut.json"
check causal bash -c "n=\$(wc -l <'$T/cut.json'); [ \$n -gt 100 ] && head -n \$n '$T/def.json' | cmp -s - '$T/cut.json'"
# Two-sided model: its lookahead, the same one score per frame.
M2="$AVFACE_ROOT/data/acoustic-two-sided.model"
if [ -f "$M2" ]; then
    "$P" --model "$M2" --silence-score <"$T/plpa" | "$BIN/framecat" --count >"$T/cnt2"
    check two_sided_one_pspp_per_plp bash -c "[ \"\$(grep '^PSPP' '$T/cnt2' | cut -d' ' -f2)\" = \"\$(grep '^PLP' '$T/cnta' | cut -d' ' -f2)\" ]"
fi

# --silence-head (issue 16): the fitted head decides the faint-noise / tone stream and the loud
# lead-in as the default score does; its trace has the 30 features after the 10 columns; a
# logistic head of f16 = exp(-k/100) alone gives sigmoid(exp(-k/100)) at window k (in the
# 30-feature layout, in session 10's 24-feature one, 'v2:', and in session 9's 18-feature one,
# 'v1:'); causal.
"$P" --model "$M" --silence-head --silence-trace "$T/trace-h" <"$T/plpa" | "$BIN/framecat" --json |
    grep '"PSPP"' >"$T/head.json"
check head_decides python3 - "$T/head.json" <<'PY'
import json, sys
b = [json.loads(l) for l in open(sys.argv[1])]
noise = [y['silence'] >= 0.4 for y in b if 200000 < y['t_us'] < 900000 or 2200000 < y['t_us'] < 2900000]
tone = [y['silence'] < 0.4 for y in b if 1100000 < y['t_us'] < 1900000]
assert sum(noise) / len(noise) > 0.95 and sum(tone) / len(tone) > 0.95, (sum(noise), len(noise), sum(tone), len(tone))
PY
check head_trace_columns awk 'NF != 40 { exit 1 } END { exit NR == 298 ? 0 : 1 }' "$T/trace-h"
# f19 and f20 (trace columns 29, 30) are the frame's own posteriors' largest non-silence class
# and entropy / log K, computed here from the PSPP frames and the model's class names.
"$P" --model "$M" --classes >"$T/classes"
"$P" --model "$M" --silence-head <"$T/plpa" | "$BIN/framecat" --json | grep '"PSPP"' >"$T/head-post.json"
check head_post_stats python3 - "$T/head-post.json" "$T/trace-h" "$T/classes" <<'PY'
import json, math, sys
b = [json.loads(l) for l in open(sys.argv[1])]
tr = [[float(v) for v in l.split()] for l in open(sys.argv[2])]
names = open(sys.argv[3]).read().split()
sil = [n.rsplit('_', 1)[0] == 'sil' for n in names]
assert len(b) == len(tr) == 298 and any(sil) and len(sil) == len(b[0]['posteriors'])
tops, ents = [], []
for y, r in zip(b, tr):
    p = y['posteriors']
    top = max(v for v, s in zip(p, sil) if not s)
    ent = -sum(v * math.log(v) for v in p if v > 0) / math.log(len(p))
    assert abs(r[28] - top) < 1e-4 + 1e-4 * top and abs(r[29] - ent) < 1e-4, (r[28], top, r[29], ent)
    tops.append(top)
    ents.append(ent)
# Not constants: the tone's frames and the noise's differ.
assert max(tops) - min(tops) > 0.2 and max(ents) - min(ents) > 0.2, (min(tops), max(tops), min(ents), max(ents))
PY
"$P" --model "$M" --silence-head <"$T/loud.plpa" | "$BIN/framecat" --json | grep '"PSPP"' >"$T/loud-h.json"
check head_loud_lead_in python3 - "$T/loud-h.json" <<'PY'
import json, sys
b = [json.loads(l) for l in open(sys.argv[1])]
lead = [y['silence'] >= 0.4 for y in b if 100000 < y['t_us'] < 950000]
tone = [y['silence'] < 0.4 for y in b if 1100000 < y['t_us'] < 1900000]
assert sum(lead) / len(lead) > 0.95 and sum(tone) / len(tone) > 0.95, (sum(lead), len(lead), sum(tone), len(tone))
PY
"$P" --model "$M" --silence-head --silence-head-weights 0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0,0,0 \
    <"$T/plpa" | "$BIN/framecat" --json | grep '"PSPP"' >"$T/head-w.json"
"$P" --model "$M" --silence-head --silence-head-weights v2:0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,1,0,0,0,0,0,0,0,0 \
    <"$T/plpa" | "$BIN/framecat" --json | grep '"PSPP"' >"$T/head-w2.json"
"$P" --model "$M" --silence-head --silence-head-weights v1:0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,1,0,0 \
    <"$T/plpa" | "$BIN/framecat" --json | grep '"PSPP"' >"$T/head-w1.json"
check head_weights_given python3 - "$T/head-w.json" "$T/head-w2.json" "$T/head-w1.json" <<'PY'
import json, math, sys
for f in sys.argv[1:]:
    b = [json.loads(l) for l in open(f)]
    assert len(b) == 298
    assert all(abs(y['silence'] - 1 / (1 + math.exp(-math.exp(-k / 100)))) < 1e-6 for k, y in enumerate(b))
PY
"$P" --model "$M" --silence-head <"$T/cut" 2>/dev/null | "$BIN/framecat" --json 2>/dev/null | grep '"PSPP"' >"$T/cut-h.json"
check head_causal bash -c "n=\$(wc -l <'$T/cut-h.json'); [ \$n -gt 100 ] && head -n \$n '$T/head.json' | cmp -s - '$T/cut-h.json'"

# Errors.
expect_error head_weights_count 2 "--silence-head-weights wants 31 numbers .* or H x 32 \\+ 1 .*got '1,2,3'" -- \
    "$P" --model "$M" --silence-head --silence-head-weights 1,2,3
expect_error head_weights_count_v1 2 "--silence-head-weights wants after 'v1:' 19 numbers .* or H x 20 \\+ 1 .*got 'v1:1,2,3'" -- \
    "$P" --model "$M" --silence-head --silence-head-weights v1:1,2,3
expect_error head_weights_count_v2 2 "--silence-head-weights wants after 'v2:' 25 numbers .* or H x 26 \\+ 1 .*got 'v2:1,2,3'" -- \
    "$P" --model "$M" --silence-head --silence-head-weights v2:1,2,3
expect_error head_weights_alone 2 "--silence-head-weights goes with --silence-head" -- \
    "$P" --model "$M" --silence-score --silence-head-weights 1,2,3
expect_error head_weights_nan 2 "--silence-head-weights: silence head weight 3 \\(nan\\) must be finite" -- \
    "$P" --model "$M" --silence-head --silence-head-weights 0,0,0,nan,0,0,0,0,0,0,0,0,0,0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0,0,0
expect_error head_no_audio 1 "no audio for PLP window 0" -- "$P" --model "$M" --silence-head <"$T/plp"
expect_error no_audio 1 "PLP frame at t_us=12500: no audio for PLP window 0 .*plp-extract --keep-audio" -- \
    "$P" --model "$M" --silence-score --silence-trace "$T/t2" <"$T/plp"
expect_error weights_count 2 "--silence-weights wants six numbers .*, ten .* or twelve .*got '1,2'" -- \
    "$P" --model "$M" --silence-score --silence-weights 1,2
expect_error weights_count_8 2 "--silence-weights wants six numbers .*got '0,1,0,0,0.02,0,1,1'" -- \
    "$P" --model "$M" --silence-score --silence-weights 0,1,0,0,0.02,0,1,1
expect_error weights_gate_frames 2 "--silence-weights: silence onset gate 6 dB over 2.5 windows" -- \
    "$P" --model "$M" --silence-score --silence-weights 0,1,0,0,0.02,0,0,1,6,2.5
expect_error weights_recent_frames 2 "--silence-weights: silence recent-level weight -3 over 2.5 windows is outside" -- \
    "$P" --model "$M" --silence-score --silence-weights 0,1,0,0,0.02,0,0,1,6,3,-3,2.5
expect_error weights_count_11 2 "--silence-weights wants six numbers .*got '0,1,0,0,0.02,0,0,1,6,3,-3'" -- \
    "$P" --model "$M" --silence-score --silence-weights 0,1,0,0,0.02,0,0,1,6,3,-3
expect_error weights_hold 2 "--silence-weights: silence hold 1 is outside 0..0.999" -- \
    "$P" --model "$M" --silence-score --silence-weights 0,1,0,0,0.02,1
expect_error weights_nan 2 "silence score weights must be finite" -- \
    "$P" --model "$M" --silence-score --silence-weights nan,1,0,0,0.02,0
# issue 12 (lib/dnn/silence_parse.c): garbage after a number, an overflow, too many numbers,
# raw bytes (quoted escaped) are refused naming the element.
expect_error weights_garbage 2 "--silence-weights wants six numbers .*got '0,1,0,0,0.02,0x': number 6 '0x' is not a number" -- \
    "$P" --model "$M" --silence-score --silence-weights 0,1,0,0,0.02,0x
expect_error weights_overflow 2 "--silence-weights wants six numbers .*: number 1 '1e999' is out of range" -- \
    "$P" --model "$M" --silence-score --silence-weights 1e999,1,0,0,0.02,0
expect_error weights_too_many 2 "--silence-weights wants six numbers .*: over 12 numbers" -- \
    "$P" --model "$M" --silence-score --silence-weights 1,2,3,4,5,6,7,8,9,10,11,12,13
expect_error head_weights_garbage 2 "--silence-head-weights wants 31 numbers .*got '1,2,3x': number 3 '3x' is not a number" -- \
    "$P" --model "$M" --silence-head --silence-head-weights 1,2,3x
expect_error head_weights_binary 2 "--silence-head-weights wants 31 numbers .*got '1,\\\\x01\\\\x1b': number 2 '\\\\x01\\\\x1b' is not a number" -- \
    "$P" --model "$M" --silence-head --silence-head-weights "$(printf '1,\001\033')"
expect_error head_weights_too_many 2 "--silence-head-weights wants 31 numbers .*: over 2049 numbers" -- \
    "$P" --model "$M" --silence-head --silence-head-weights "$(python3 -c "print(','.join(['0'] * 3000))")"
expect_error trace_alone 2 "--silence-weights and --silence-trace go with --silence-score" -- \
    "$P" --model "$M" --silence-trace "$T/t3"
expect_error trace_unwritable 1 "cannot write --silence-trace '/nonexistent/t'" -- \
    "$P" --model "$M" --silence-score --silence-trace /nonexistent/t
