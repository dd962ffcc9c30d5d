# Program tests for kinect-grab's live capture (lib/capture) through the scripted fakes at the
# device layer (AVFACE_FAKE_DEVICES: fake V4L2 ioctls and buffers, fake ALSA pcm, fake
# libfreenect on a virtual clock): --list, --device, every device error (not found, no
# permission, busy, disconnected mid-stream). Formats, drift and --record: kinect-grab-live.sh.
. "$(dirname "$0")/lib.sh"
K="$BIN/kinect-grab" FC="$BIN/framecat"
export AVFACE_FAKE_DEVICES

expect_ok kg_help -- "$K" --help
for opt in --device --list --record --duration; do
    check "kg_help_${opt#--}" grep -q -- "$opt" "$T/out"
done

# --list: the devices, or how to get one working.
AVFACE_FAKE_DEVICES='kinect!notfound' expect_ok kg_list_none -- "$K" --list
check kg_list_none_says grep -q "no capture devices found" "$T/out"
check kg_list_none_udev grep -q 'ATTR{idVendor}=="045e"' "$T/out"
AVFACE_FAKE_DEVICES='kinect,v4l2:mjpeg,v4l2:z16,alsa' expect_ok kg_list -- "$K" --list
check kg_list_specs test "$(cut -d' ' -f1 "$T/out" | tr '\n' ' ')" = \
    "kinect:0 v4l2:/dev/video0 v4l2:/dev/video1 alsa:hw:0 "
check kg_list_formats grep -q "Z16 depth" "$T/out"

# No device at all: the one-line error of before ("no Kinect found") with where to look.
AVFACE_FAKE_DEVICES='kinect!notfound' expect_error kg_none 1 "no Kinect found.*--list" -- "$K"
AVFACE_FAKE_DEVICES='v4l2' expect_error kg_bad_spec 2 "unknown device 'usb3'" -- "$K" --device usb3
AVFACE_FAKE_DEVICES='v4l2' expect_error kg_bad_kinect_spec 2 "bad Kinect spec" -- "$K" --device kinect:x
AVFACE_FAKE_DEVICES='v4l2:rgb24' expect_error kg_bad_fake 2 "AVFACE_FAKE_DEVICES: bad fake device" -- "$K"
expect_error kg_replay_and_device 2 "not both" -- "$K" --replay /tmp --device kinect
expect_error kg_bad_size 2 "--size" -- "$K" --size 12x9
# issue 12 (cmd/common cli_size_parse): overflow, zero, sign, trailing garbage, over the frame
expect_error kg_size_overflow 2 "--size '99999999999x1': want WxH.*: width 99999999999 is over 8192" -- "$K" --size 99999999999x1
expect_error kg_size_zero 2 "--size '640x0': .*height 0 is below 16" -- "$K" --size 640x0
expect_error kg_size_negative 2 "'-640x480' is not WxH" -- "$K" --size -640x480
expect_error kg_size_garbage 2 "'640x480junk' is not WxH" -- "$K" --size 640x480junk
expect_error kg_size_pixels 2 "8192x8192 is 67108864 pixels, over the frame limit" -- "$K" --size 8192x8192

# Every device error, each backend: one line with the fix, exit 1, nothing on stdout.
for b in "v4l2 --device /dev/video0" "alsa --device alsa:default" "kinect --device kinect"; do
    set -- $b
    AVFACE_FAKE_DEVICES="$1!notfound" expect_error "kg_${1}_notfound" 1 "(no camera at|no ALSA capture|no Kinect found)" -- "$K" "$2" "$3"
    AVFACE_FAKE_DEVICES="$1!perm" expect_error "kg_${1}_perm" 1 "no permission.*(udev rule|rules.d)" -- "$K" "$2" "$3"
    AVFACE_FAKE_DEVICES="$1!busy" expect_error "kg_${1}_busy" 1 "busy" -- "$K" "$2" "$3"
done
AVFACE_FAKE_DEVICES='kinect!perm' expect_error kg_kinect_perm_rule 1 'ATTR\{idProduct\}=="02ae", MODE="0666"' -- "$K"
AVFACE_FAKE_DEVICES='kinect,kinect' expect_error kg_kinect_index 1 "no Kinect #5: 2 found" -- "$K" --device kinect:5

# Summary of a stream: counts per type, whether times never decrease, END's t.
summary() {
    "$FC" --json "$1" | python3 -c '
import json, sys
n, last, ok, end = {}, -1, 1, None
for l in sys.stdin:
    j = json.loads(l); k = j["type"]; n[k] = n.get(k, 0) + 1
    if k == "END": end = j["t_us"]; continue
    ok &= j["t_us"] >= last; last = j["t_us"]
print(" ".join("%s=%d" % kv for kv in sorted(n.items())), "order=%d" % ok, "end_t=%s" % end)'
}

# Default set-up: a Kinect and the microphone; 0.5 s of capture time at 30 fps, 10 ms chunks.
AVFACE_FAKE_DEVICES='kinect,alsa' "$K" --duration 0.5 >"$T/k.frames" 2>"$T/k.err"
check kg_default_exit test $? -eq 0 -a ! -s "$T/k.err"
check kg_default_valid bash -c "\"$FC\" --validate \"$T/k.frames\" >/dev/null"
summary "$T/k.frames" >"$T/k.sum"
check kg_default_counts grep -q "AUDIO=50 COLOR=15 DEPTH=15 END=1 order=1" "$T/k.sum"
# The device's focal length from its registration data: 120 mm / (2 x 0.1042 mm).
"$FC" --json "$T/k.frames" | grep -m1 '"DEPTH"' | grep -o '"fx":[0-9.]*' >"$T/fx"
check kg_kinect_fx python3 -c "import sys; sys.exit(abs(float(open('$T/fx').read().split(':')[1]) - 575.816) > 0.01)"

# Disconnected mid-stream: what came is written, then END, exit 1, one line.
AVFACE_FAKE_DEVICES='v4l2!disconnect@5,alsa' "$K" --record "$T/cut" >"$T/d.frames" 2>"$T/d.err"
check kg_disconnect_exit test $? -eq 1
check kg_disconnect_one_line test "$(wc -l <"$T/d.err")" -eq 1
check kg_disconnect_msg grep -q "^kinect-grab: /dev/video0 was disconnected" "$T/d.err"
check kg_disconnect_valid bash -c "\"$FC\" --validate \"$T/d.frames\" >/dev/null"
summary "$T/d.frames" >"$T/d.sum"
check kg_disconnect_frames grep -q "COLOR=5 END=1 order=1" "$T/d.sum"
check kg_disconnect_recorded test "$(grep -vc '^#' "$T/cut/video.txt")" -eq 5
"$K" --replay "$T/cut" >"$T/dr.frames"
"$FC" --drop END "$T/d.frames" >"$T/d1" 2>/dev/null
"$FC" --drop END "$T/dr.frames" >"$T/d2" 2>/dev/null
check kg_disconnect_nothing_lost cmp -s "$T/d1" "$T/d2"
AVFACE_FAKE_DEVICES='alsa!disconnect@3' "$K" --device alsa:hw:0 >"$T/a.frames" 2>"$T/a.err"
check kg_mic_disconnect test $? -eq 1 -a "$(wc -l <"$T/a.err")" -eq 1
check kg_mic_disconnect_end grep -q "AUDIO=3 END=1" <(summary "$T/a.frames")
AVFACE_FAKE_DEVICES='kinect!disconnect@4' "$K" --device kinect >"$T/kd.frames" 2>"$T/kd.err"
check kg_kinect_disconnect test $? -eq 1 -a "$(wc -l <"$T/kd.err")" -eq 1
check kg_kinect_disconnect_end grep -q "COLOR=4 DEPTH=4 END=1" <(summary "$T/kd.frames")


# The real device layer, as far as it goes without hardware (libc/V4L2, alsa-lib, libfreenect
# and libusb are called; nothing of the kind is attached on the test machines): nodes and
# cards that do not exist give the one-line "not found" with where to look.
AVFACE_FAKE_DEVICES= expect_error kg_real_v4l2_missing 1 "no camera at /dev/video99" -- "$K" --device /dev/video99
AVFACE_FAKE_DEVICES= expect_error kg_real_alsa_missing 1 "no ALSA capture device 'hw:99'" -- "$K" --device alsa:hw:99
AVFACE_FAKE_DEVICES= expect_error kg_real_kinect_missing 1 "no Kinect( #63)? found|no Kinect #63" -- "$K" --device kinect:63
AVFACE_FAKE_DEVICES= expect_ok kg_real_list -- "$K" --list
check kg_real_list_lines test "$(wc -l <"$T/out")" -ge 1

# Stopped by SIGTERM (or Ctrl-C) mid-session: END, the recording closed, exit 0.
AVFACE_FAKE_DEVICES='v4l2,alsa' "$K" --size 16x16 --record "$T/term" >"$T/term.frames" 2>"$T/term.err" &
kpid=$!
for i in $(seq 100); do [ -s "$T/term.frames" ] && break; sleep 0.1; done  # capturing
kill -TERM "$kpid"
wait "$kpid"
check kg_sigterm_exit test $? -eq 0 -a ! -s "$T/term.err"
check kg_sigterm_end bash -c "\"$FC\" --count \"$T/term.frames\" | grep -q '^END 1$'"
check kg_sigterm_recording_replays bash -c "\"$K\" --replay \"$T/term\" | \"$FC\" --count | grep -q '^COLOR [1-9]'"
