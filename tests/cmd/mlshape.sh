# Program tests for mlshape: options, errors, weights -> OBJ, and FACE frames -> OBJ per frame.
. "$(dirname "$0")/lib.sh"

M=${AVFACE_ROOT:-.}/data/face.model

expect_ok help -- "$BIN/mlshape" --help
check help_usage grep -q '^Usage: mlshape' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$BIN/mlshape" --bogus
expect_error no_output 2 "exactly one of -o FILE" -- "$BIN/mlshape" -m "$M"
expect_error bad_exp_name 2 "no expression 'jawClosed'" -- "$BIN/mlshape" -m "$M" --exp jawClosed=1 -o "$T/x.obj"
expect_error bad_exp_value 2 "--exp jawOpen= wants a number, got 'lots'" -- "$BIN/mlshape" -m "$M" --exp jawOpen=lots -o "$T/x.obj"
expect_error bad_w_id 2 "--w-id wants numbers" -- "$BIN/mlshape" -m "$M" --w-id 1,,x -o "$T/x.obj"
expect_error both_ids 2 "not both" -- "$BIN/mlshape" -m "$M" --w-id 1 --id-seed 2 -o "$T/x.obj"
expect_error bad_region 2 "no region 'elbow'" -- "$BIN/mlshape" -m "$M" --region elbow -o "$T/x.obj"
expect_error missing_model 1 "cannot open '/nonexistent.model'" -- "$BIN/mlshape" -m /nonexistent.model -o "$T/x.obj"
head -c 5000 /dev/urandom >"$T/garbage.model"
expect_error garbage_model 1 "not an avface face model" -- "$BIN/mlshape" -m "$T/garbage.model" -o "$T/x.obj"
head -c 100000 "$M" >"$T/trunc.model"
expect_error truncated_model 1 "truncated" -- "$BIN/mlshape" -m "$T/trunc.model" -o "$T/x.obj"

# Weights -> OBJ: readable (every face index in range), the expression moves the chin only.
expect_ok neutral -- "$BIN/mlshape" -m "$M" -o "$T/neutral.obj"
expect_ok jaw -- "$BIN/mlshape" -m "$M" --id-seed 7 --exp jawOpen=0.8,mouthSmile_L=0.3 -o "$T/jaw.obj"
obj_ok() { # FILE NV: NV vertices, faces with v/vt indices within range
    awk -v nv="$2" '/^v /{v++} /^vt /{t++} /^f /{f++; for (i = 2; i <= NF; i++) {split($i, a, "/");
        if (a[1] < 1 || a[1] > v || (a[2] != "" && (a[2] < 1 || a[2] > t))) bad++}}
        END {exit !(v == nv && f > 40000 && !bad)}' "$1"
}
check neutral_obj obj_ok "$T/neutral.obj" 24591
check jaw_obj obj_ok "$T/jaw.obj" 24591
check jaw_differs sh -c "! cmp -s '$T/neutral.obj' '$T/jaw.obj'"
expect_ok gz -- "$BIN/mlshape" -m "$M" --region face,mouth --no-uv -o "$T/face.obj.gz"
check gz_obj sh -c "gzip -dc '$T/face.obj.gz' | grep -q '^f [0-9]* [0-9]* [0-9]*\$'"
expect_ok seed_again -- "$BIN/mlshape" -m "$M" --id-seed 7 --exp jawOpen=0.8,mouthSmile_L=0.3 -o "$T/jaw2.obj"
check deterministic cmp -s "$T/jaw.obj" "$T/jaw2.obj"

# FACE frames on stdin -> one OBJ per frame. Frames are built here byte by byte (header of
# schemas/README.md; the CRC-32 is gzip's trailer).
f32() { case $1 in 0) printf '\0\0\0\0';; 1) printf '\0\0\200\077';; -50) printf '\0\0\110\302';; esac; }
face_payload() { # JAWOPEN_WEIGHT TZ
    f32 1; f32 0; f32 0; f32 0; f32 0; f32 0; f32 "$2"; printf '\065\0\0\0'
    for j in $(seq 0 52); do if [ "$j" = 26 ]; then f32 "$1"; else f32 0; fi; done
}
frame() { # SEQ PAYLOAD-FILE
    local len crc; len=$(stat -c %s "$2")
    printf 'AVFR\001\0\011\0'; printf "$(printf '\\%03o' $((len & 255)) $((len >> 8 & 255)) 0 0)"
    gzip -c <"$2" | tail -c 8 | head -c 4
    printf "$(printf '\\%03o' "$1")\0\0\0\0\0\0\0"; printf '\0\0\0\0\0\0\0\0'; cat "$2"
}
face_payload 0 0 >"$T/p0"; face_payload 1 -50 >"$T/p1"
# ... and the END frame that closes the stream, by the Python writer (tests/frames.py)
end_frame() { PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "import sys; from frames import *; sys.stdout.buffer.write(frame('END', 2, 1, end(2)))"; }
{ frame 0 "$T/p0"; frame 1 "$T/p1"; end_frame; } >"$T/faces.frames"
expect_ok frames_stream_valid -- "$BIN/framecat" --validate "$T/faces.frames"
# without the END (a producer that stopped): the meshes of both frames, then exit 1
head -c $(($(stat -c %s "$T/faces.frames") - 40)) "$T/faces.frames" >"$T/noend.frames"
"$BIN/mlshape" -m "$M" --out-dir "$T/m3" <"$T/noend.frames" 2>"$T/noend.err"
check frames_no_end_exit1 test $? -eq 1
check frames_no_end_message grep -q '^mlshape: stdin: byte 552: input ended without END (upstream stopped?) after 2 frames$' "$T/noend.err"
expect_ok frames -- sh -c "'$BIN/mlshape' -m '$M' --pose --out-dir '$T/meshes' <'$T/faces.frames'"
check frames_written test -s "$T/meshes/frame_000000.obj" -a -s "$T/meshes/frame_000001.obj"
same_vertices() { [ "$(grep '^v ' "$1" | md5sum)" = "$(grep '^v ' "$2" | md5sum)" ]; }
check frame0_neutral same_vertices "$T/meshes/frame_000000.obj" "$T/neutral.obj"
check frame1_posed awk '/^v /{z += $4; n++} END {exit !(z / n < -30)}' "$T/meshes/frame_000001.obj"
head -c 50 "$T/faces.frames" >"$T/cut.frames"
expect_error frames_truncated 1 "stdin" -- sh -c "'$BIN/mlshape' -m '$M' --out-dir '$T/m2' <'$T/cut.frames'"
