# Bad input to the acoustic model programs (issue 12): NaN/Inf PLP coefficients, model files
# whose weights are not finite (with a valid CRC), networks too large to allocate, and an
# unwritable dnn-train -o found before any training. Each: one line naming the bad value,
# its exit code, nothing on stdout.
. "$(dirname "$0")/lib.sh"
P="$BIN/dnn-pspp"
TR="$BIN/dnn-train"
mk() { PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "from frames import *; import sys, struct; sys.stdout.buffer.write($1)" >"$2"; }

# A tiny model trained here on 1 s of a tone labelled aa (then silence).
sox -n -r 16000 -c 1 "$T/v.wav" synth 0.5 sawtooth 140 vol 0.5 lowpass 3000 pad 0 0.5
"$BIN/wav2frames" "$T/v.wav" | "$BIN/plp-extract" >"$T/plp"
lab() { echo "frame('LABEL',0,$1,struct.pack('<III',$2,0,len(b'$3'))+b'$3')"; }
mk "$(lab 0 500000 aa)+$(lab 500000 500000 sil)" "$T/lab"
cat "$T/lab" "$T/plp" >"$T/in"
"$TR" --hidden 8 --epochs 1 --val-frac 0 -o "$T/m.model" "$T/in" 2>/dev/null
check tiny_model_trained test -s "$T/m.model"

# PLP frames with one bad coefficient (c3 of the third frame), after two good ones.
plp() { echo "frame('PLP',$1,$((10000 * $1)),struct.pack('<II13f',1,13,*([0.1]*3+[$2]+[0.2]*9)))"; }
# (The frame reader may name it itself, as "coeffs[3] is NaN"; either names the field.)
mk "$(plp 0 0.5)+$(plp 1 0.5)+$(plp 2 "float('nan')")" "$T/nan.plp"
mk "$(plp 0 "float('-inf')")" "$T/inf.plp"
nan3="t_us=20000: .*(coefficient c3|coeffs\[3\]) is NaN"
expect_error pspp_inf_plp 1 "t_us=0: .*(coefficient c3|coeffs\[3\]) is (-?Inf|infinite)" -- "$P" --model "$T/m.model" <"$T/inf.plp"
# Mid-stream: the frames before the bad one are out already (a filter streams); then the error.
"$P" --model "$T/m.model" <"$T/nan.plp" >"$T/nan.out" 2>"$T/err"
check pspp_nan_plp_exit1 test $? -eq 1
check pspp_nan_plp_message grep -Eq "^dnn-pspp: PLP frame at $nan3" "$T/err"
check pspp_nan_plp_one_line test "$(wc -l <"$T/err")" -eq 1
check pspp_nan_plp_two_pspp_out bash -c "'$BIN/framecat' --json '$T/nan.out' 2>/dev/null | grep -c '\"PSPP\"' | grep -qx 2"
cat "$T/lab" "$T/nan.plp" >"$T/nan.in"
expect_error train_nan_plp 1 "nan.in: PLP frame at $nan3" -- \
    "$TR" --hidden 8 --epochs 1 -o "$T/x.model" "$T/nan.in"
check train_nan_no_model test ! -e "$T/x.model"

# Model files with a non-finite value and a recomputed (valid) CRC: W[1] element 5, b[0]
# element 2, the input mean's element 0. Offsets from schemas/acoustic-model.md.
poison() { # FIELD INDEX VALUE OUT
    python3 - "$T/m.model" "$@" <<'PY'
import struct, sys, zlib
src, field, idx, val, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
b = bytearray(open(src, 'rb').read())
L = struct.unpack_from('<I', b, 28)[0]
dims = struct.unpack_from('<%dI' % (L + 1), b, 32)
off = 32 + 4 * (L + 1) + 32 * dims[L]
where = {'mean': off}
off += 8 * dims[0]
for l in range(L):
    where['W%d' % l] = off
    off += 4 * dims[l] * dims[l + 1]
    where['b%d' % l] = off
    off += 4 * dims[l + 1]
assert off + 4 == len(b)
struct.pack_into('<f', b, where[field] + 4 * idx, val)
struct.pack_into('<I', b, len(b) - 4, zlib.crc32(bytes(b[:-4])) & 0xffffffff)
open(out, 'wb').write(b)
PY
}
poison W1 5 nan "$T/w.model"
poison b0 2 inf "$T/b.model"
poison mean 0 -inf "$T/mean.model"
expect_error model_nan_weight 1 "W\[1\] element 5 is NaN" -- "$P" --model "$T/w.model" <"$T/plp"
expect_error model_inf_bias 1 "b\[0\] element 2 is infinite" -- "$P" --model "$T/b.model" <"$T/plp"
expect_error model_inf_mean 1 "input mean element 0 is infinite" -- "$P" --model "$T/mean.model" <"$T/plp"
expect_error train_init_nan 1 "--init: .*W\[1\] element 5 is NaN" -- \
    "$TR" --hidden 8 --epochs 1 --init "$T/w.model" -o "$T/x.model" "$T/in"
expect_error eval_nan_model 1 "W\[1\] element 5 is NaN" -- "$BIN/pspp-eval" --model "$T/w.model" "$T/in"
check unpoisoned_still_loads bash -c "'$P' --model '$T/m.model' <'$T/plp' | '$BIN/framecat' --count | grep -q '^PSPP '"

# Network size caps, before allocating: 16384 x 15 would be 3.8 G weights.
expect_error random_net_too_big 2 "--random-net '16384x15,120' has [0-9]+ weights, at most 100000000" -- \
    "$P" --random-net 16384x15,120
expect_error hidden_too_big 2 "--hidden: that network has [0-9]+ weights, at most 100000000" -- \
    "$TR" --hidden 16384,16384,16384,16384,16384,16384,16384,16384,16384,16384,16384,16384,16384,16384,16384 -o "$T/x.model" "$T/in"
# Just under the cap is accepted by the parser (the paper's size: 44.5 M).
"$P" --random-net 2048x7,9304 --stats <"$T/plp" >/dev/null 2>"$T/err"
check paper_size_allowed grep -q 'network 143-2048-2048-2048-2048-2048-2048-2048-9304' "$T/err"

# An unwritable -o is found before the training data is read (a stdin that never ends would
# hang if it were read first: stdin here is a FIFO nobody writes to).
mkfifo "$T/fifo"
exec 7<>"$T/fifo"
expect_error train_output_dir_missing 1 "cannot create -o '$T/no/such/dir/m.model': No such file or directory" -- \
    timeout 20 "$TR" --hidden 8 -o "$T/no/such/dir/m.model" <"$T/fifo"
expect_error train_output_is_dir 1 "-o '$T' is a directory" -- timeout 20 "$TR" --hidden 8 -o "$T" <"$T/fifo"
mkdir "$T/ro" && chmod 555 "$T/ro"
if [ "$(id -u)" -ne 0 ]; then
    expect_error train_output_readonly_dir 1 "cannot create -o '$T/ro/m.model': Permission denied" -- \
        timeout 20 "$TR" --hidden 8 -o "$T/ro/m.model" <"$T/fifo"
else
    skip train_output_readonly_dir "running as root: permissions are not enforced"
fi
exec 7>&-
check train_probe_left_nothing bash -c "[ -z \"\$(ls '$T/ro')\" ] && [ ! -e '$T/no' ]"
# A writable new path still trains (the probe file removed, the model written).
"$TR" --hidden 8 --epochs 1 --val-frac 0 -o "$T/new.model" "$T/in" 2>/dev/null
check train_new_output_written test -s "$T/new.model"
