# Program tests for mlcorrespond: options and errors always; with the face models present, a
# one-identity build whose map has the documented header, 468 point lines and 68 landmark lines.
. "$(dirname "$0")/lib.sh"

MLC=${MLC:-$BIN/mlcorrespond}
R=${AVFACE_ROOT:-.}
MODELS=$R/build/models
MODEL=$R/data/face.model

expect_ok help -- "$MLC" --help
check help_usage grep -q '^Usage: mlcorrespond' "$T/out"
expect_error no_output 2 "no output given" -- "$MLC"
expect_error bad_option 2 "unknown option '--bogus'" -- "$MLC" --bogus -o "$T/x.map"
expect_error needs_value 2 "option '--model' needs a value" -- "$MLC" -o "$T/x.map" --model
expect_error bad_identities 2 "--identities" -- "$MLC" -o "$T/x.map" --identities 0
expect_error bad_size 2 "--size '12'" -- "$MLC" -o "$T/x.map" --size 12
expect_error size_overflow 2 "--size '99999999999x1': .*width 99999999999 is over 4096" -- "$MLC" -o "$T/x.map" --size 99999999999x1
expect_error size_zero 2 "height 0 is below 64" -- "$MLC" -o "$T/x.map" --size 640x0
expect_error size_garbage 2 "'640x480x' is not WxH" -- "$MLC" -o "$T/x.map" --size 640x480x
expect_error size_binary 2 "--size '640x\\\\x01': " -- "$MLC" -o "$T/x.map" --size "$(printf '640x\001')"
expect_error stray_arg 2 "unexpected argument 'extra'" -- "$MLC" -o "$T/x.map" extra
expect_error missing_model 1 "cannot open" -- "$MLC" -o "$T/x.map" --model "$T/none.model"
check missing_model_no_map test ! -e "$T/x.map"

if [ ! -r "$MODELS/face_landmark.tflite" ] || [ ! -r "$MODELS/face_detection_short_range.tflite" ]; then
    pass "build skipped: no models in $MODELS (scripts/fetch-face-models)"
    exit 0
fi
expect_error no_models 1 "fetch-face-models" -- "$MLC" -o "$T/x.map" --model "$MODEL" --models "$T/none"
expect_error bad_png_dir 1 "--png-dir '$T/none' is not a directory" -- "$MLC" -o "$T/x.map" --model "$MODEL" --png-dir "$T/none"
expect_ok build -- "$MLC" --model "$MODEL" --models "$MODELS" --identities 1 -o "$T/one.map"
check build_no_stdout test ! -s "$T/out"
check build_summary grep -q '^mlcorrespond: reprojection (px) in the views' "$T/err"
check map_header sh -c "head -1 '$T/one.map' | grep -qx 'AVFMPMAP 1'"
check map_points sh -c "[ \$(grep -c '^p ' '$T/one.map') -eq 468 ]"
check map_ibug sh -c "[ \$(grep -c '^l ' '$T/one.map') -eq 68 ]"
check map_crc sh -c "tail -1 '$T/one.map' | grep -Eqx 'crc32 [0-9a-f]{8}'"
check map_topology_matches_committed sh -c "[ \"\$(grep '^topology_crc' '$T/one.map')\" = \"\$(grep '^topology_crc' '$R/data/face-mediapipe.map')\" ]"
# --refine-lips: the attention mesh's detector, its lip points elsewhere than the plain mesh's
# (the lips' entries move, most other points stay within a few mm)
if [ -r "$MODELS/face_landmark_with_attention.tflite" ]; then
    expect_ok build_refine_lips -- "$MLC" --model "$MODEL" --models "$MODELS" --identities 1 --refine-lips -q -o "$T/lips.map"
    check refine_lips_points sh -c "[ \$(grep -c '^p ' '$T/lips.map') -eq 468 ]"
    check refine_lips_differs sh -c "! cmp -s '$T/one.map' '$T/lips.map'"
    # the inner lip centres (MediaPipe points 13 and 14, in the refinement table) are mapped
    # onto other places of the model
    check refine_lips_moves_lips python3 - "$T/one.map" "$T/lips.map" <<'PY'
import sys
def pts(f):
    return {int(l.split()[1]): l.split()[2:6] for l in open(f) if l.startswith('p ')}
a, b = pts(sys.argv[1]), pts(sys.argv[2])
sys.exit(0 if a[13] != b[13] and a[14] != b[14] else 1)
PY
else
    pass "refine-lips build skipped: no attention mesh in $MODELS (scripts/fetch-face-models)"
fi
