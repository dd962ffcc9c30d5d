# Program tests for facemesh-info: options and errors always; with the face models and the GRID
# clips present, the found rate on a real clip and the image mode on one of its frames.
. "$(dirname "$0")/lib.sh"

FMI=${FMI:-$BIN/facemesh-info}
R=${AVFACE_ROOT:-.}
MODELS=$R/build/models
CLIP=$R/../shared/av-real/bbaf2n.mpg
[ -r "$CLIP" ] || CLIP=/work/shared/av-real/bbaf2n.mpg

expect_ok help -- "$FMI" --help
check help_usage grep -q '^Usage: facemesh-info' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$FMI" --bogus x.png
expect_error no_input 2 "no image given" -- "$FMI"
expect_error needs_value 2 "option '--out' needs a value" -- "$FMI" x.png --out
expect_error bad_repeat 2 "--repeat" -- "$FMI" x.png --repeat 0
expect_error no_models 1 "fetch-face-models" -- "$FMI" --models "$T/none" x.png

if [ ! -r "$MODELS/face_landmark.tflite" ] || [ ! -r "$MODELS/face_detection_short_range.tflite" ] ||
   [ ! -r "$CLIP" ]; then
    pass "real_faces skipped: no models in $MODELS (scripts/fetch-face-models) or no GRID clip"
    exit 0
fi
expect_error missing_image 1 "cannot open '$T/none.png'" -- "$FMI" --models "$MODELS" "$T/none.png"
expect_error missing_video 1 "cannot open '$T/none.mpg'" -- "$FMI" --models "$MODELS" --video "$T/none.mpg"
expect_ok video -- "$FMI" --models "$MODELS" --video "$CLIP" --out "$T/last.png"
check video_found_rate awk '/^frames/ {ok = $2 >= 50 && $6 >= 0.98} END {exit !ok}' "$T/out"
check video_timing grep -q '^timing: [0-9.]* ms a frame' "$T/out"
# The annotated last frame still shows the face (the dots are single pixels).
expect_ok image -- "$FMI" --models "$MODELS" "$T/last.png" --out "$T/again.png"
check image_face awk '/^face: box/ {w = $8; s = $10; ok = w >= 60 && w <= 250 && s > 0.5} END {exit !ok}' "$T/out"
check image_mesh grep -q '^mesh: presence [01]\.[0-9]* roi' "$T/out"
check image_out test -s "$T/again.png"
grey() { python3 -c 'import sys,zlib,struct
w,h=int(sys.argv[1]),int(sys.argv[2]); raw=b"".join(b"\0"+b"\x80"*w*3 for _ in range(h))
c=lambda t,d: struct.pack(">I",len(d))+t+d+struct.pack(">I",zlib.crc32(t+d))
sys.stdout.buffer.write(b"\x89PNG\r\n\x1a\n"+c(b"IHDR",struct.pack(">IIBBBBB",w,h,8,2,0,0,0))+c(b"IDAT",zlib.compress(raw))+c(b"IEND",b""))' "${2:-64}" "${3:-48}" >"$1"; }
grey "$T/grey.png"
expect_ok no_face -- "$FMI" --models "$MODELS" "$T/grey.png"
check no_face_line grep -q '^face: none' "$T/out"
# --video also takes an image sequence as a printf pattern (FFmpeg's image2); a frame whose size
# differs from the first frame's is refused, naming it.
mkdir -p "$T/seq"
grey "$T/seq/000000.png"; grey "$T/seq/000001.png"
expect_ok video_sequence -- "$FMI" --models "$MODELS" --video "$T/seq/%06d.png"
check video_sequence_frames grep -q '^frames 2 found 0' "$T/out"
grey "$T/seq/000002.png" 32 24
"$FMI" --models "$MODELS" --video "$T/seq/%06d.png" >"$T/out" 2>"$T/err"
check video_size_change_exit test $? -eq 1
check video_size_change_msg grep -q "frame 2: video frame size changed from 64x48 to 32x24" "$T/err"
