# Program tests for kinect-grab --replay DIR against damaged and hostile recordings (issue 12,
# lib/recording): decreasing and overflowing timestamps, a video.txt that is a directory, `..`,
# absolute paths and symlinks leaving the directory, image headers checked against camera.json
# and the 64 MiB frame limit before anything is decoded, files that are no image, audio.txt.
. "$(dirname "$0")/lib.sh"
K="$BIN/kinect-grab" FC="$BIN/framecat"

# A small live recording from the fake Kinect and microphone (3 frame pairs, 0.1 s).
AVFACE_FAKE_DEVICES='kinect,alsa' "$K" --duration 0.1 --record "$T/base" >"$T/base.frames"
check kgr_base_made test -s "$T/base/video.txt"
expect_ok kgr_base_replays -- "$K" --replay "$T/base"

# fresh NAME: a copy of the base recording at $T/NAME.
fresh() { rm -rf "$T/$1"; cp -r "$T/base" "$T/$1"; }
# set_line NAME N TEXT: replace the N-th frame line of video.txt.
set_line() {
    python3 - "$T/$1/video.txt" "$2" "$3" <<'PY'
import sys
path, n, text = sys.argv[1], int(sys.argv[2]), sys.argv[3]
lines = open(path).read().splitlines()
frames = [i for i, l in enumerate(lines) if l and not l.startswith("#")]
lines[frames[n]] = text
open(path, "w").write("\n".join(lines) + "\n")
PY
}

# Timestamps: decreasing is an error before any output; INT64_MAX replays (END saturates).
fresh dec; set_line dec 2 "2 1000 color/000002.png depth/000002.exr"
expect_error kgr_decreasing 1 "video.txt:4: time 1000 us is before the previous frame's" -- "$K" --replay "$T/dec"
fresh max; set_line max 2 "2 9223372036854775807 color/000002.png depth/000002.exr"
"$K" --replay "$T/max" --no-audio >"$T/max.frames" 2>"$T/max.err"
check kgr_int64_max_exit test $? -eq 0 -a ! -s "$T/max.err"
check kgr_int64_max_end bash -c "\"$FC\" --json \"$T/max.frames\" | tail -1 | grep -q '\"type\":\"END\".*\"t_us\":9223372036854775807'"
fresh over; set_line over 1 "1 9223372036854775808 color/000001.png depth/000001.exr"
expect_error kgr_int64_overflow 1 "video.txt:3: want \"index t_us color depth\"" -- "$K" --replay "$T/over"
fresh neg; set_line neg 0 "0 -5 color/000000.png depth/000000.exr"
expect_error kgr_negative_time 1 "negative time -5 us" -- "$K" --replay "$T/neg"
fresh junk; set_line junk 1 "1 abc color/000001.png"
expect_error kgr_bad_line 1 "video.txt:3: want" -- "$K" --replay "$T/junk"
fresh atx; printf '# first_sample t_us\n0 0\n160 10000\n320 5000\n' >"$T/atx/audio.txt"
expect_error kgr_audio_txt_order 1 "audio.txt:4: .*goes back" -- "$K" --replay "$T/atx" --no-video

# video.txt that is a directory; camera.json missing.
fresh vdir; rm "$T/vdir/video.txt"; mkdir "$T/vdir/video.txt"
expect_error kgr_video_txt_dir 1 "video.txt' is a directory" -- "$K" --replay "$T/vdir"
fresh nocam; rm "$T/nocam/camera.json"
expect_error kgr_no_camera 1 "is '.*nocam' a recording directory" -- "$K" --replay "$T/nocam"

# Paths stay inside the recording: no '..', no absolute path, no symlink out.
cp "$T/base/color/000000.png" "$T/outside.png"
fresh dots; set_line dots 0 "0 33333 ../outside.png depth/000000.exr"
expect_error kgr_dotdot 1 "leaves the recording directory" -- "$K" --replay "$T/dots"
fresh abs; set_line abs 0 "0 33333 $T/outside.png depth/000000.exr"
expect_error kgr_absolute 1 "is not a path relative to the recording" -- "$K" --replay "$T/abs"
fresh link; rm "$T/link/color/000001.png"; ln -s "$T/outside.png" "$T/link/color/000001.png"
expect_error kgr_symlink_out 1 "outside the recording directory" -- "$K" --replay "$T/link"
fresh inlink; rm "$T/inlink/color/000001.png"; ln -s 000000.png "$T/inlink/color/000001.png"
expect_ok kgr_symlink_inside -- "$K" --replay "$T/inlink"

# A 20000x20000 PNG header (truncated after IHDR: only the header may be read) is refused by
# its size, in little memory; so is a camera.json over the frame limit.
python3 - "$T/huge.png" <<'PY'
import struct, sys, zlib
ihdr = struct.pack(">IIBBBBB", 20000, 20000, 8, 2, 0, 0, 0)
chunk = struct.pack(">I", 13) + b"IHDR" + ihdr + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr))
open(sys.argv[1], "wb").write(b"\x89PNG\r\n\x1a\n" + chunk + b"\0\0\0\0IDAT")
PY
fresh huge; cp "$T/huge.png" "$T/huge/color/000002.png"
# (No address-space limit under AddressSanitizer, whose shadow memory needs terabytes of it.)
limit="ulimit -v 2000000;"
ldd "$K" 2>/dev/null | grep -q libasan && limit=
expect_error kgr_huge_png 1 "000002.png' is 20000x20000, over the 64 MiB frame limit" -- \
    bash -c "$limit exec \"$K\" --replay \"$T/huge\""
fresh hugecam; echo '{"width":20000,"height":20000,"fx":500,"fy":500,"cx":10000,"cy":10000}' >"$T/hugecam/camera.json"
expect_error kgr_huge_camera 1 "20000x20000.* over the.* 64 MiB frame" -- "$K" --replay "$T/hugecam"
fresh text; echo "not an image" >"$T/text/depth/000001.exr"
expect_error kgr_not_image 1 "is neither a PNG nor an OpenEXR image" -- "$K" --replay "$T/text"
# An EXR where the PNG should be: the colour reader wants a PNG-sized image, header first.
fresh swap; cp "$T/base/depth/000000.exr" "$T/swap/color/000000.png"
expect_error kgr_exr_as_colour 1 "000000.png' is an EXR; video.txt's colour column takes PNG" -- "$K" --replay "$T/swap"
