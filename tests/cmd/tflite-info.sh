# Program tests for tflite-info on the hand-assembled models of tests/unit/test_tflite.c
# (tests/data/tiny*.tflite) and, when scripts/fetch-face-models has run, the MediaPipe models.
. "$(dirname "$0")/lib.sh"

expect_ok help -- "$BIN/tflite-info" --help
check help_usage grep -q '^Usage: tflite-info' "$T/out"
expect_error no_model 2 "no model given" -- "$BIN/tflite-info"
expect_error bad_option 2 "unknown option '--bogus'" -- "$BIN/tflite-info" --bogus x
expect_error missing_file 1 "cannot open '/nonexistent.tflite'" -- "$BIN/tflite-info" /nonexistent.tflite
printf 'RIFF....WAVEfmt ' >"$T/wav"
expect_error not_tflite 1 "no TFL3 file identifier" -- "$BIN/tflite-info" "$T/wav"
head -c 300 "$TESTDATA/tiny.tflite" >"$T/cut.tflite"
expect_error truncated 1 "cut.tflite': .*(outside|past)" -- "$BIN/tflite-info" "$T/cut.tflite"

expect_ok tiny -- "$BIN/tflite-info" "$TESTDATA/tiny.tflite"
check tiny_input grep -qx "input 0: tensor 0 'in' FLOAT32 1x4x4x2" "$T/out"
check tiny_conv grep -qx 'op 0: CONV_2D in 0:FLOAT32:1x4x4x2 1:FLOAT32:3x1x1x2 2:FLOAT32:3 out 3:FLOAT32:1x2x2x3 padding=VALID stride=3x2 dilation=1x1 activation=RELU6' "$T/out"
check tiny_const grep -qx "tensor 4: 'alpha' FLOAT16 3 const 6 bytes" "$T/out"
check tiny_runnable bash -c "tail -1 '$T/out' | grep -qx 'runnable: yes'"

# MUL is in the supported set (lib/cnn runs it in C); the same model with its second operator
# code patched to SOFTMAX (25: the byte field at 0x64 and the int field at 0x68) is not.
expect_ok mul_lists -- "$BIN/tflite-info" --ops "$TESTDATA/tiny_mul.tflite"
check mul_runnable bash -c "tail -1 '$T/out' | grep -qx 'runnable: yes'"
check ops_only_no_tensors bash -c "! grep -q '^tensor' '$T/out'"
cp "$TESTDATA/tiny_mul.tflite" "$T/softmax.tflite"
printf '\031' | dd of="$T/softmax.tflite" bs=1 seek=100 conv=notrunc 2>/dev/null
printf '\031' | dd of="$T/softmax.tflite" bs=1 seek=104 conv=notrunc 2>/dev/null
expect_ok softmax_lists -- "$BIN/tflite-info" --ops "$T/softmax.tflite"
check softmax_not_runnable grep -q '^runnable: no: operator 1 is SOFTMAX (builtin 25), not in the supported set' "$T/out"
"$BIN/tflite-info" --check "$T/softmax.tflite" >/dev/null 2>&1
check check_exit_1 test $? -eq 1

models=${AVFACE_MODELS:-$AVFACE_ROOT/build/models}
if [ -f "$models/face_landmark.tflite" ] && [ -f "$models/face_detection_short_range.tflite" ]; then
    expect_ok landmark -- "$BIN/tflite-info" --check "$models/face_landmark.tflite"
    check landmark_input grep -q "^input 0: tensor 0 'input_1' FLOAT32 1x192x192x3$" "$T/out"
    check landmark_ops bash -c "[ \"\$(sed -n 's/^opcount: \([A-Z_0-9]*\) .*/\1/p' '$T/out' | sort | tr '\n' ' ')\" = 'ADD CONV_2D DEPTHWISE_CONV_2D DEQUANTIZE MAX_POOL_2D PAD PRELU ' ]"
    expect_ok detector -- "$BIN/tflite-info" --check "$models/face_detection_short_range.tflite"
    check detector_input grep -q "^input 0: tensor 0 'input' FLOAT32 1x128x128x3$" "$T/out"
    check detector_outputs grep -q "^output 0: tensor 175 'regressors' FLOAT32 1x896x16$" "$T/out"
else
    pass "face_models skipped: not in $models (run scripts/fetch-face-models)"
fi
