# Program tests for dnn-edit on tiny models trained here: weight averaging of a model and a
# fine-tune of it (alpha 0 and 1 give the two models' posteriors exactly, 0.5 neither), the
# silence prior shift (odds of the silence element times exp(B), the other classes' ratios kept),
# refusals (other widths, another input normalisation), usage errors.
. "$(dirname "$0")/lib.sh"
P="$BIN/dnn-edit"
mk() { PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "from frames import *; import sys, struct; sys.stdout.buffer.write($1)" >"$2"; }

expect_ok help -- "$P" --help
check help_usage grep -q '^Usage: dnn-edit --model FILE' "$T/out"
check help_purpose bash -c "head -1 '$T/out' | grep -q '^dnn-edit: '"
expect_error no_output 2 "no output file: give -o MODEL" -- "$P" --model m.model
expect_error no_model 2 "no model: give --model FILE" -- "$P" -o "$T/x.model"
expect_error alpha_needs_mix 2 "give --mix FILE too" -- "$P" --model m --alpha 0.3 -o "$T/x.model"
expect_error alpha_range 2 "--alpha 1.5 is out of range" -- "$P" --model m --mix n --alpha 1.5 -o "$T/x.model"
expect_error bias_number 2 "--silence-bias wants a number, got 'big'" -- "$P" --model m --silence-bias big -o "$T/x.model"
expect_error bad_option 2 "unknown option '--bogus'" -- "$P" --bogus
expect_error missing_model 1 "cannot open acoustic model '/nonexistent.model'" -- "$P" --model /nonexistent.model -o "$T/x.model"

# 1.5 s: silence, a vowel-like tone, silence; LABEL frames sil / aa / sil; a second recording
# (another tone) for a model with another input normalisation.
sox -n -r 16000 -c 1 "$T/s.wav" trim 0 0.5
sox -n -r 16000 -c 1 "$T/v.wav" synth 0.5 sawtooth 140 vol 0.5 lowpass 3000
sox -n -r 16000 -c 1 "$T/w.wav" synth 0.5 square 220 vol 0.3 lowpass 2000
sox "$T/s.wav" "$T/v.wav" "$T/s.wav" "$T/a.wav"
sox "$T/s.wav" "$T/w.wav" "$T/s.wav" "$T/b.wav"
lab() { echo "frame('LABEL',0,$1,struct.pack('<III',$2,0,len(b'$3'))+b'$3')"; }
mk "$(lab 0 500000 sil)+$(lab 500000 500000 aa)+$(lab 1000000 500000 sil)" "$T/lab"
"$BIN/wav2frames" "$T/a.wav" | "$BIN/plp-extract" >"$T/plp"
"$BIN/wav2frames" "$T/b.wav" | "$BIN/plp-extract" >"$T/plpb"
cat "$T/lab" "$T/plp" >"$T/in"
cat "$T/lab" "$T/plpb" >"$T/inb"
"$BIN/dnn-train" --hidden 8 --epochs 2 --val-frac 0 -o "$T/m.model" "$T/in" 2>/dev/null
"$BIN/dnn-train" --hidden 8 --epochs 2 --val-frac 0 --init "$T/m.model" --lr 0.2 --seed 3 \
    -o "$T/f.model" "$T/in" 2>/dev/null
"$BIN/dnn-train" --hidden 6 --epochs 1 --val-frac 0 -o "$T/narrow.model" "$T/in" 2>/dev/null
"$BIN/dnn-train" --hidden 8 --epochs 1 --val-frac 0 -o "$T/other.model" "$T/inb" 2>/dev/null
check models_trained test -s "$T/m.model" -a -s "$T/f.model" -a -s "$T/narrow.model" -a -s "$T/other.model"

pspp() { "$BIN/dnn-pspp" --model "$1" <"$T/plp" >"$2"; }
pspp "$T/m.model" "$T/m.pspp"
pspp "$T/f.model" "$T/f.pspp"
check finetune_differs bash -c "! cmp -s '$T/m.pspp' '$T/f.pspp'"
expect_ok mix_alpha0 -- "$P" --model "$T/m.model" --mix "$T/f.model" --alpha 0 -o "$T/a0.model"
check mix_no_stdout test ! -s "$T/out"
pspp "$T/a0.model" "$T/a0.pspp"
check alpha0_is_model cmp -s "$T/a0.pspp" "$T/m.pspp"
"$P" --model "$T/m.model" --mix "$T/f.model" --alpha 1 -o "$T/a1.model"
pspp "$T/a1.model" "$T/a1.pspp"
check alpha1_is_mix cmp -s "$T/a1.pspp" "$T/f.pspp"
"$P" --model "$T/m.model" --mix "$T/f.model" -o "$T/a5.model"
pspp "$T/a5.model" "$T/a5.pspp"
check alpha_half_is_neither bash -c "! cmp -s '$T/a5.pspp' '$T/m.pspp' && ! cmp -s '$T/a5.pspp' '$T/f.pspp'"
# The midpoint's first-layer weights are the two models' means (file layout:
# schemas/acoustic-model.md; one hidden layer of 8: L = 2, 143 inputs, 120 classes).
check alpha_half_weights python3 - "$T/m.model" "$T/f.model" "$T/a5.model" <<'EOF'
import struct, sys
m, f, h = (open(p, 'rb').read() for p in sys.argv[1:4])
off = 32 + 4 * 3 + 32 * 120 + 8 * 143  # header, dims[L + 1], names, normalisation
n = 8 * 143
W = lambda d: struct.unpack_from('<%df' % n, d, off)
sys.exit(0 if all(abs(c - (a + b) / 2) <= 1e-6 * max(1, abs(a) + abs(b))
                  for a, b, c in zip(W(m), W(f), W(h))) and W(m) != W(f) else 1)
EOF
expect_error mix_widths 1 "cannot mix '.*narrow.model' into '.*m.model': the networks differ in widths" \
    -- "$P" --model "$T/m.model" --mix "$T/narrow.model" -o "$T/x.model"
expect_error mix_normalisation 1 "input normalisations differ" \
    -- "$P" --model "$T/m.model" --mix "$T/other.model" -o "$T/x.model"
check refused_writes_nothing test ! -e "$T/x.model"

# Silence bias: logit(silence') - logit(silence) = B on every frame; non-sil ratios kept.
expect_ok bias -- "$P" --model "$T/m.model" --silence-bias 1.5 -o "$T/b.model"
pspp "$T/b.model" "$T/b.pspp"
check bias_odds python3 - "$T/m.pspp" "$T/b.pspp" "$AVFACE_ROOT" <<'EOF'
import math, sys
sys.path.insert(0, sys.argv[3] + '/tests')
import struct
def pspp(path):
    d, off, out = open(path, 'rb').read(), 0, []
    while off + 32 <= len(d):
        t, n = struct.unpack_from('<H', d, off + 6)[0], struct.unpack_from('<I', d, off + 8)[0]
        if t == 3:
            sil, K = struct.unpack_from('<fI', d, off + 32)
            out.append((sil, struct.unpack_from('<%df' % K, d, off + 40)))
        off += 32 + n
    return out
a, b = pspp(sys.argv[1]), pspp(sys.argv[2])
assert len(a) == len(b) > 100
lg = lambda p: math.log(p / (1 - p))
used = 0
for (s0, p0), (s1, p1) in zip(a, b):
    if 0.01 < s0 < 0.99:
        used += 1
        assert abs(lg(s1) - lg(s0) - 1.5) < 2e-3, (s0, s1)
    r0, r1 = p0[3] / p0[60], p1[3] / p1[60]  # aa_1 / a later class, both not sil
    assert abs(r1 / r0 - 1) < 1e-3, (r0, r1)
assert used > 10, used
EOF
# The same model with its sil classes renamed (names follow the 44-byte header; new CRC).
python3 - "$T/m.model" "$T/nosil.model" <<'EOF'
import struct, sys, zlib
d = bytearray(open(sys.argv[1], 'rb').read())
for i in range(3):
    d[44 + 32 * i:44 + 32 * (i + 1)] = b'pau_%d' % (i + 1) + bytes(27)
struct.pack_into('<I', d, len(d) - 4, zlib.crc32(bytes(d[:-4])))
open(sys.argv[2], 'wb').write(d)
EOF
expect_error bias_no_sil 1 "has no class named sil" -- "$P" --model "$T/nosil.model" --silence-bias 1 -o "$T/y.model"
