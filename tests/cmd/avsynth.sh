# Program tests for avsynth and kinect-grab: usage, errors, the recording they exchange.
. "$(dirname "$0")/lib.sh"
A="$BIN/avsynth" K="$BIN/kinect-grab"
cd "$AVFACE_ROOT"

expect_ok avsynth_help -- "$A" --help
check avsynth_usage grep -q '^Usage: avsynth --out DIR' "$T/out"
expect_error avsynth_no_out 2 "--out DIR is required" -- "$A"
expect_error avsynth_bad_option 2 "unknown option '--bogus'" -- "$A" --out "$T/x" --bogus
expect_error avsynth_bad_markers 2 "--markers 20 is out of range" -- "$A" --out "$T/x" --markers 20
expect_error avsynth_bad_range 2 "--occlude wants T0:T1" -- "$A" --out "$T/x" --occlude 3:1
# issue 12 (cmd/common cli_ranges_parse, cli_size_parse): overlapping windows, NaN, garbage
expect_error avsynth_overlapping_ranges 2 "'1.5:3' starts before the range before it ends" -- "$A" --out "$T/x" --occlude 1:2,1.5:3
expect_error avsynth_nan_range 2 "--light-change wants T0:T1 .*'nan:2' is not T0:T1" -- "$A" --out "$T/x" --light-change nan:2
expect_error avsynth_size_garbage 2 "--size wants WxH between 16x16 and 4096x4096, got '640x480junk'" -- "$A" --out "$T/x" --size 640x480junk
expect_error avsynth_bad_voice 1 "unknown flite voice 'nobody'" -- "$A" -q --out "$T/x" --voice nobody
expect_error avsynth_missing_model 1 "cannot open.*/nonexistent.model" -- "$A" -q --out "$T/x" --model /nonexistent.model
printf 'not prompts\n' >"$T/p.data"
expect_error avsynth_no_prompts 1 "no prompts read from" -- "$A" -q --out "$T/x" --prompts "$T/p.data"
# a bad line after a good one (lib/tts/prompts): refused, not skipped
printf '( a "Hello." )\n( b "cut short\n' >"$T/cut.data"
expect_error avsynth_cut_prompt 1 "cut.data:2: want a festival prompt" -- "$A" -q --out "$T/x" --count 2 --prompts "$T/cut.data"

# A recorded utterance with its alignment instead of TTS.
sox -n -r 16000 -c 1 "$T/u.wav" synth 1.2 sine 220
printf '0.10 0.30 m\n0.30 0.60 aa\n0.60 0.80 pau\n' >"$T/u.phones"
expect_ok avsynth_recorded -- "$A" -q --out "$T/rec" --audio "$T/u.wav" --phones "$T/u.phones"
"$BIN/framecat" --json "$T/rec/truth.frames" | grep '"LABEL"' | grep -o '"name":"[a-z]*"' | tr '\n' ' ' >"$T/labels"
check recorded_labels grep -q '"name":"sil" "name":"m" "name":"aa" "name":"sil"' "$T/labels"
printf '0.5 0.2 aa\n' >"$T/bad.phones"
expect_error avsynth_bad_alignment 1 "bad.phones:1: want" -- "$A" -q --out "$T/rec2" --audio "$T/u.wav" --phones "$T/bad.phones"
# NaN and far-off times (all comparisons with NaN are false; 1e300 s would overflow the clock)
printf '0.10 nan aa\n' >"$T/nan.phones"
expect_error avsynth_nan_alignment 1 "nan.phones:1: want.*within the audio's 1.20 s" -- "$A" -q --out "$T/rec3" --audio "$T/u.wav" --phones "$T/nan.phones"
printf 'nan 0.3 aa\n' >"$T/nan2.phones"
expect_error avsynth_nan_start_alignment 1 "nan2.phones:1: want" -- "$A" -q --out "$T/rec4" --audio "$T/u.wav" --phones "$T/nan2.phones"
printf '0.10 0.30 m\n0.30 1e300 aa\n' >"$T/far.phones"
expect_error avsynth_far_alignment 1 "far.phones:2: want" -- "$A" -q --out "$T/rec5" --audio "$T/u.wav" --phones "$T/far.phones"

expect_ok kinect_help -- "$K" --help
expect_error kinect_bad_option 2 "unknown option '--bogus'" -- "$K" --bogus
expect_error kinect_not_a_recording 1 "is '/nonexistent' a recording directory" -- "$K" --replay /nonexistent
expect_error kinect_no_device 1 "no Kinect found" -- "$K"
# Without --render there are no images: replay says so in one line, after no partial frame.
expect_error kinect_unrendered 1 "recording incomplete" -- "$K" --replay "$T/rec"
"$K" --replay "$T/rec" --no-video | "$BIN/framecat" --count >"$T/c"
check kinect_audio_only bash -c "grep -q '^AUDIO 120$' '$T/c' && ! grep -q COLOR '$T/c'"
