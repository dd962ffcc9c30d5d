# Program tests for dnn-pspp (and dnn-train, pspp-eval on a tiny model trained here): help,
# classes, one PSPP per PLP frame with its t_us, pass-through, posteriors summing to 1, the
# silence element, two-sided lookahead, errors.
. "$(dirname "$0")/lib.sh"
P="$BIN/dnn-pspp"
J() { "$BIN/framecat" --json "$@"; }
mk() { PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "from frames import *; import sys, struct; sys.stdout.buffer.write($1)" >"$2"; }

expect_ok help -- "$P" --help
check help_usage grep -q '^Usage: dnn-pspp \[options\]' "$T/out"
check help_purpose bash -c "head -1 '$T/out' | grep -q '^dnn-pspp: '"
check help_no_lookahead grep -q 'has no lookahead' "$T/out"
check help_two_sided_lookahead grep -q '5 frames (50 ms) of lookahead' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$P" --bogus
expect_error model_needs_value 2 "option '--model' needs a value" -- "$P" --model
expect_error missing_model 1 "cannot open acoustic model '/nonexistent.model'" -- "$P" --model /nonexistent.model
printf 'not a model' >"$T/bad.model"
expect_error corrupt_model 1 "not an avface acoustic model" -- "$P" --model "$T/bad.model"
expect_ok train_help -- "$BIN/dnn-train" --help
check train_help_offline grep -q 'An offline program' "$T/out"
expect_error train_needs_output 2 "no output file" -- "$BIN/dnn-train" in.frames

# 1.5 s: silence, a vowel-like tone, silence; LABEL frames sil / aa / sil (whole phones).
sox -n -r 16000 -c 1 "$T/s.wav" trim 0 0.5
sox -n -r 16000 -c 1 "$T/v.wav" synth 0.5 sawtooth 140 vol 0.5 lowpass 3000
sox "$T/s.wav" "$T/v.wav" "$T/s.wav" "$T/a.wav"
lab() { echo "frame('LABEL',0,$1,struct.pack('<III',$2,0,len(b'$3'))+b'$3')"; }
mk "$(lab 0 500000 sil)+$(lab 500000 500000 aa)+$(lab 1000000 500000 sil)+frame(777,3,5,b'opaque')" "$T/lab"
"$BIN/wav2frames" "$T/a.wav" | "$BIN/plp-extract" >"$T/plp"
cat "$T/lab" "$T/plp" >"$T/in"
"$BIN/dnn-train" --hidden 8 --epochs 2 --val-frac 0 -o "$T/m.model" "$T/in" 2>"$T/train.err"
check train_ok test -s "$T/m.model"
check train_progress grep -q 'frames/s' "$T/train.err"
"$BIN/dnn-train" --hidden 8 --epochs 1 --val-frac 0 --context two-sided -o "$T/m2.model" <"$T/in" 2>/dev/null
check train_two_sided_ok test -s "$T/m2.model"

"$P" --model "$T/m.model" --classes >"$T/classes"
check classes_120 bash -c "[ \$(wc -l <'$T/classes') -eq 120 ]"
check classes_names bash -c "[ \"\$(sed -n '1p;3p;4p;120p' '$T/classes' | tr '\n' ' ')\" = 'sil_1 sil_3 aa_1 zh_3 ' ]"
check classes_unique bash -c "[ \$(sort -u '$T/classes' | wc -l) -eq 120 ]"

"$P" --model "$T/m.model" <"$T/in" >"$T/out.frames" 2>"$T/err"
check exit_clean test ! -s "$T/err"
"$BIN/framecat" --count "$T/out.frames" >"$T/cnt"
nplp=$("$BIN/framecat" --count "$T/plp" | awk '$1 == "PLP" { print $2 }')
check one_pspp_per_plp bash -c "grep -qx 'PSPP $nplp' '$T/cnt'"
check plp_consumed bash -c "! grep -q '^PLP' '$T/cnt'"
check labels_pass bash -c "grep -qx 'LABEL 3' '$T/cnt'"
check unknown_passes bash -c "grep -qx 'unknown-777 1' '$T/cnt'"
check end_passes bash -c "grep -qx 'END 1' '$T/cnt'"
J "$T/out.frames" >"$T/out.json"
J "$T/plp" | grep '"PLP"' | sed 's/.*"t_us":\([0-9-]*\),.*/\1/' >"$T/t_plp"
grep '"PSPP"' "$T/out.json" | sed 's/.*"t_us":\([0-9-]*\),.*/\1/' >"$T/t_pspp"
check same_t_us cmp -s "$T/t_plp" "$T/t_pspp"
check end_is_last bash -c "tail -1 '$T/out.json' | grep -q '\"type\":\"END\"'"
sums() {
    python3 -c '
import json, sys
bad = 0
for line in open(sys.argv[1]):
    f = json.loads(line)
    if f["type"] != "PSPP":
        continue
    p = f["posteriors"]
    if len(p) != f["n_classes"] or abs(sum(p) - 1) > 1e-4 or abs(sum(p[:3]) - f["silence"]) > 1e-5:
        bad = 1
sys.exit(bad)' "$1"
}
check sums_to_one sums "$T/out.json"

# Two-sided: 5 frames late, but still one PSPP per PLP frame with the PLP frame's t_us.
"$P" --model "$T/m2.model" <"$T/in" | J >"$T/two.json"
grep '"PSPP"' "$T/two.json" | sed 's/.*"t_us":\([0-9-]*\),.*/\1/' >"$T/t_two"
check two_sided_same_t_us cmp -s "$T/t_plp" "$T/t_two"
check two_sided_sums sums "$T/two.json"

# Raw PLP is refused; bad streams are reported with the reader's message.
"$BIN/wav2frames" "$T/a.wav" | "$BIN/plp-extract" --no-norm >"$T/raw"
# --ensemble (issue 16): the posteriors are the members' mean. A model with itself gives its
# own output byte for byte; m.model with another causal model (r3.model, below: a third
# seed) gives the mean of the two outputs; a two-sided member, a model of other classes, a
# missing file and an empty list are refused.
"$BIN/dnn-train" --hidden 8 --epochs 2 --val-frac 0 --seed 3 -o "$T/e3.model" "$T/in" 2>/dev/null
"$P" --model "$T/m.model" --ensemble "$T/m.model" <"$T/in" >"$T/self.frames"
check ensemble_self_identical cmp -s "$T/out.frames" "$T/self.frames"
"$P" --model "$T/e3.model" <"$T/in" | J >"$T/e3.json"
"$P" --model "$T/m.model" --ensemble "$T/e3.model" <"$T/in" | J >"$T/ens.json"
J "$T/out.frames" >"$T/m.json"
check ensemble_mean python3 -c "
import json, sys
rd = lambda f: [o for o in map(json.loads, open(f)) if o['type'] == 'PSPP']
a, b, e = rd(sys.argv[1]), rd(sys.argv[2]), rd(sys.argv[3])
assert len(a) == len(b) == len(e) > 100
diff = 0
for x, y, z in zip(a, b, e):
    assert x['t_us'] == y['t_us'] == z['t_us']
    for p, q, r in zip(x['posteriors'], y['posteriors'], z['posteriors']):
        assert abs((p + q) / 2 - r) < 1e-6, (p, q, r)
        diff = max(diff, abs(p - q))
    assert abs((x['silence'] + y['silence']) / 2 - z['silence']) < 1e-6
assert diff > 1e-3, 'the two members agree: the test cannot tell a mean from either'
" "$T/m.json" "$T/e3.json" "$T/ens.json"
# --ensemble-silence first: the posteriors are still the mean, the silence element is
# m.model's own (equal to its output's, not the mean's); --silence-score reads m.model's
# posterior too, so a silence head's equals m.model's own.
"$P" --model "$T/m.model" --ensemble "$T/e3.model" --ensemble-silence first <"$T/in" |
    J >"$T/ens1.json"
check ensemble_silence_first python3 -c "
import json, sys
rd = lambda f: [o for o in map(json.loads, open(f)) if o['type'] == 'PSPP']
a, e, f = rd(sys.argv[1]), rd(sys.argv[2]), rd(sys.argv[3])
assert len(a) == len(e) == len(f) > 100
far = 0
for x, y, z in zip(a, e, f):
    assert x['t_us'] == z['t_us'] and y['posteriors'] == z['posteriors']
    assert abs(x['silence'] - z['silence']) < 1e-6, (x['silence'], z['silence'])
    far = max(far, abs(y['silence'] - z['silence']))
assert far > 1e-3, 'the mean and the first member agree on silence: the test cannot tell'
" "$T/m.json" "$T/ens.json" "$T/ens1.json"
"$BIN/wav2frames" "$T/a.wav" | "$BIN/plp-extract" --keep-audio >"$T/plpa"
# a head reading only the posterior's shape (f19: its largest non-silence class, f20: its
# entropy), the cues --ensemble-silence first must take from --model's own posterior
hw=0$(printf ',0%.0s' $(seq 18)),4,4$(printf ',0%.0s' $(seq 10))
"$P" --model "$T/m.model" --silence-head --silence-head-weights "$hw" <"$T/plpa" |
    J >"$T/m-score.json"
"$P" --model "$T/m.model" --ensemble "$T/e3.model" --silence-head --silence-head-weights "$hw" \
    <"$T/plpa" | J >"$T/e-score.json"
"$P" --model "$T/m.model" --ensemble "$T/e3.model" --ensemble-silence first --silence-head \
    --silence-head-weights "$hw" <"$T/plpa" | J >"$T/e1-score.json"
check ensemble_silence_first_score python3 -c "
import json, sys
rd = lambda f: [o['silence'] for o in map(json.loads, open(f)) if o['type'] == 'PSPP']
a, e, f = rd(sys.argv[1]), rd(sys.argv[2]), rd(sys.argv[3])
assert len(a) == len(e) == len(f) > 100
assert max(abs(x - z) for x, z in zip(a, f)) < 1e-6
assert max(abs(y - z) for y, z in zip(e, f)) > 1e-4, 'the score of the mean equals the first'
" "$T/m-score.json" "$T/e-score.json" "$T/e1-score.json"
expect_error ensemble_silence_bad 2 "--ensemble-silence wants 'mean' or 'first', got 'max'" -- \
    "$P" --model "$T/m.model" --ensemble "$T/e3.model" --ensemble-silence max
expect_error ensemble_silence_alone 2 "--ensemble-silence goes with --ensemble" -- \
    "$P" --model "$T/m.model" --ensemble-silence first
expect_error ensemble_two_sided 1 "--ensemble: '$T/m2.model' reads 13 coefficients with 5 frames of lookahead" -- \
    "$P" --model "$T/m.model" --ensemble "$T/m2.model"
python3 - "$T/m.model" "$T/other.model" <<'PY'
import struct, sys, zlib
b = bytearray(open(sys.argv[1], 'rb').read())
L = struct.unpack_from('<I', b, 28)[0]
names = 32 + 4 * (L + 1)
b[names:names + 5] = b'aa_1\0'  # class 0 renamed: sil_1 -> aa_1
b[-4:] = struct.pack('<I', zlib.crc32(bytes(b[:-4])) & 0xffffffff)
open(sys.argv[2], 'wb').write(b)
PY
expect_error ensemble_other_classes 1 "has other classes than the --model" -- \
    "$P" --model "$T/m.model" --ensemble "$T/other.model"
expect_error ensemble_missing 1 "--ensemble: cannot open acoustic model '/nonexistent.model'" -- \
    "$P" --model "$T/m.model" --ensemble /nonexistent.model
expect_error ensemble_empty 2 "--ensemble wants model files" -- "$P" --model "$T/m.model" --ensemble ,
expect_error raw_plp 1 "not normalised" -- "$P" --model "$T/m.model" <"$T/raw"
head -c 50 "$T/plp" >"$T/trunc"
expect_error truncated_stream 1 "truncated" -- "$P" --model "$T/m.model" <"$T/trunc"

# pspp-eval scores the output against the labels it carries.
"$BIN/pspp-eval" --model "$T/m.model" --name tiny <"$T/out.frames" >"$T/eval" 2>"$T/err"
check eval_json grep -q '^{"input":"tiny","frames":[0-9][0-9]*,"phone_accuracy":' "$T/eval"
"$BIN/pspp-eval" --model "$T/m.model" --confusion "$T/out.frames" >"$T/conf"
check eval_confusion bash -c "[ \$(wc -l <'$T/conf') -eq 42 ]"
expect_error eval_no_labels 1 "no PSPP frame inside a LABEL span" -- "$BIN/pspp-eval" --model "$T/m.model" "$T/plp"

# The default model: $AVFACE_ROOT/data/acoustic.model, else data/acoustic.model in the cwd,
# else beside the program (BIN/../data) — cli_root_path. The checks below run without
# AVFACE_ROOT so the cwd and binary-relative lookups are what is tested.
if [ -f "$AVFACE_ROOT/data/acoustic.model" ] && [ "$(cd "$BIN/.." && pwd)" = "$(cd "$AVFACE_ROOT" && pwd)" ]; then
    (cd "$T" && env -u AVFACE_ROOT "$P" --classes) >"$T/dclasses"
    check default_model_beside_binary bash -c "[ \$(wc -l <'$T/dclasses') -eq 120 ]"
else
    skip default_model_beside_binary "BIN ($BIN) is not AVFACE_ROOT/bin, or no data/acoustic.model"
fi
mkdir -p "$T/bin" "$T/cwd"
cp "$P" "$T/bin/dnn-pspp"
expect_error default_model_missing 1 "cannot open acoustic model 'data/acoustic.model'.*scripts/train-acoustic" -- bash -c "cd '$T/cwd' && env -u AVFACE_ROOT '$T/bin/dnn-pspp' --classes"

# dnn-train's data errors.
expect_error train_no_labels 1 "no labelled PLP frames to train on" -- "$BIN/dnn-train" -o "$T/x.model" "$T/plp"
expect_error train_missing_file 1 "cannot open '/nonexistent.frames'" -- "$BIN/dnn-train" -o "$T/x.model" /nonexistent.frames
expect_error train_truncated 1 "truncated" -- "$BIN/dnn-train" -o "$T/x.model" "$T/trunc"
mk "$(lab 0 500000 qq)" "$T/badlab"
cat "$T/badlab" "$T/plp" >"$T/badin"
expect_error train_unknown_phone 1 "names phone 'qq', not in schemas/phones.md" -- "$BIN/dnn-train" -o "$T/x.model" "$T/badin"
expect_error train_bad_hidden 2 "--hidden wants widths like 512,512,512" -- "$BIN/dnn-train" -o "$T/x.model" --hidden 5,,x

# Deterministic for a seed, and a checkpointed run resumed equals an uninterrupted one.
"$BIN/dnn-train" --hidden 8 --epochs 3 --val-frac 0 --seed 4 -o "$T/r3.model" "$T/in" 2>/dev/null
"$BIN/dnn-train" --hidden 8 --epochs 3 --val-frac 0 --seed 4 -o "$T/r3b.model" "$T/in" 2>/dev/null
check train_deterministic cmp -s "$T/r3.model" "$T/r3b.model"
"$BIN/dnn-train" --hidden 8 --epochs 1 --val-frac 0 --seed 4 --checkpoint "$T/ck" -o "$T/r1.model" "$T/in" 2>/dev/null
"$BIN/dnn-train" --hidden 8 --epochs 3 --val-frac 0 --seed 4 --checkpoint "$T/ck" --resume -o "$T/rr.model" "$T/in" 2>"$T/resume.err"
check resume_says_so grep -q 'resumed' "$T/resume.err"
check resume_equals_straight cmp -s "$T/r3.model" "$T/rr.model"
expect_error resume_other_shape 1 "does not match" -- "$BIN/dnn-train" --hidden 9 --epochs 3 --checkpoint "$T/ck" --resume -o "$T/x.model" "$T/in"
# A checkpoint of the right size but unusable values is refused, not trained on: the state
# header's learning rate (a double at byte 16) NaN, or one momentum value (after the 40-byte
# header) NaN.
for what in lr momentum; do
    cp "$T/ck" "$T/ck_$what"; cp "$T/ck.best" "$T/ck_$what.best"; cp "$T/ck.state" "$T/ck_$what.state"
    python3 -c "
import struct, sys
p, what = sys.argv[1], sys.argv[2]
b = bytearray(open(p, 'rb').read())
if what == 'lr':
    b[16:24] = struct.pack('<d', float('nan'))
else:
    b[40 + 4 * 3:40 + 4 * 4] = struct.pack('<f', float('nan'))
open(p, 'wb').write(bytes(b))" "$T/ck_$what.state" "$what"
done
expect_error resume_nan_lr 1 "holds a learning rate that is not in" -- "$BIN/dnn-train" --hidden 8 --epochs 3 --val-frac 0 --seed 4 --checkpoint "$T/ck_lr" --resume -o "$T/x.model" "$T/in"
expect_error resume_nan_momentum 1 "holds a non-finite momentum value" -- "$BIN/dnn-train" --hidden 8 --epochs 3 --val-frac 0 --seed 4 --checkpoint "$T/ck_momentum" --resume -o "$T/x.model" "$T/in"

# --init: training starts from a model's weights. With a vanishing learning rate the result is
# that model again (posteriors within 1e-4), unlike a random start; shapes must match.
"$BIN/dnn-train" --hidden 8 --epochs 1 --val-frac 0 --seed 4 --init "$T/r3.model" --lr 1e-7 --l2 0 --momentum 0 -o "$T/init.model" "$T/in" 2>"$T/init.err"
"$BIN/dnn-train" --hidden 8 --epochs 1 --val-frac 0 --seed 9 --lr 1e-7 --l2 0 --momentum 0 -o "$T/fresh.model" "$T/in" 2>/dev/null
check init_says_so grep -q "from $T/r3.model" "$T/init.err"
maxdiff() { # model-a model-b -> max |posterior difference| over $T/plp
    "$P" --model "$1" <"$T/plp" | "$BIN/framecat" --json >"$T/pa.json"
    "$P" --model "$2" <"$T/plp" | "$BIN/framecat" --json >"$T/pb.json"
    python3 -c "
import json
a = [json.loads(l) for l in open('$T/pa.json') if '\"PSPP\"' in l]
b = [json.loads(l) for l in open('$T/pb.json') if '\"PSPP\"' in l]
assert len(a) == len(b) > 0
print(max(abs(x - y) for fa, fb in zip(a, b) for x, y in zip(fa['posteriors'], fb['posteriors'])))"
}
check init_keeps_weights python3 -c "import sys; sys.exit(not float('$(maxdiff "$T/r3.model" "$T/init.model")') < 1e-4)"
check fresh_differs python3 -c "import sys; sys.exit(not float('$(maxdiff "$T/r3.model" "$T/fresh.model")') > 1e-2)"
expect_error init_other_shape 1 "does not match" -- "$BIN/dnn-train" --hidden 9 --epochs 1 --init "$T/r3.model" -o "$T/x.model" "$T/in"
expect_error init_missing 1 "--init: cannot open" -- "$BIN/dnn-train" --hidden 8 --epochs 1 --init /nonexistent.model -o "$T/x.model" "$T/in"

# END restarts the context: an utterance after another (and its END) gives exactly the PSPP
# frames it gives alone -- for the causal model (10 frames back) and the two-sided one (its
# lookahead flushed at the first END, then 5 back / 5 ahead afresh).
sox "$T/v.wav" "$T/s.wav" "$T/b.wav"
"$BIN/wav2frames" "$T/b.wav" | "$BIN/plp-extract" >"$T/plp_b"
check plp_has_end bash -c "'$BIN/framecat' --count '$T/plp' | grep -qx 'END 1'"
cat "$T/plp" "$T/plp_b" >"$T/plp_ab"
for m in m m2; do
    "$P" --model "$T/$m.model" <"$T/plp_ab" | J | sed '1,/"END"/d' | grep '"PSPP"' | sed 's/"seq":[0-9]*,//' >"$T/after_end.json"
    "$P" --model "$T/$m.model" <"$T/plp_b" | J | grep '"PSPP"' | sed 's/"seq":[0-9]*,//' >"$T/alone.json"
    check "end_resets_context_$m" bash -c "[ \$(wc -l <'$T/alone.json') -gt 20 ] && cmp -s '$T/after_end.json' '$T/alone.json'"
done

# --posterior-smooth X (issue 16): the posteriors written are the causal one-pole average of the
# plain run's, a_0 = p_0, a_t = X a_{t-1} + (1 - X) p_t, restarted at END; the silence element and
# t_us are the plain run's; out of range refused.
cat "$T/plp" "$T/plp" >"$T/plp2"
"$P" --model "$T/m.model" <"$T/plp2" | J | grep '"PSPP"\|"END"' >"$T/sm0.json"
"$P" --model "$T/m.model" --posterior-smooth 0.25 <"$T/plp2" | J | grep '"PSPP"\|"END"' >"$T/sm1.json"
check posterior_smooth python3 - "$T/sm0.json" "$T/sm1.json" <<'PY'
import json, sys
a = [json.loads(l) for l in open(sys.argv[1])]
b = [json.loads(l) for l in open(sys.argv[2])]
assert len(a) == len(b) and sum(d['type'] == 'PSPP' for d in a) > 250, len(a)
avg, changed, streams = None, 0, 0
for x, y in zip(a, b):
    assert x['type'] == y['type']
    if x['type'] == 'END':
        avg, streams = None, streams + 1
        continue
    assert x['t_us'] == y['t_us'] and x['silence'] == y['silence']
    p = x['posteriors']
    avg = list(p) if avg is None else [0.25 * u + 0.75 * v for u, v in zip(avg, p)]
    assert max(abs(u - v) for u, v in zip(avg, y['posteriors'])) < 1e-5
    changed += max(abs(u - v) for u, v in zip(p, y['posteriors'])) > 1e-4
assert streams == 2 and changed > 5, (streams, changed)
PY
expect_error posterior_smooth_range 2 "--posterior-smooth 0.95 is out of range \[0, 0.9\]" -- \
    "$P" --model "$T/m.model" --posterior-smooth 0.95
