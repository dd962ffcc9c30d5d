# Program tests for wav2frames: formats, rates, channels, timestamps, errors.
. "$(dirname "$0")/lib.sh"
W="$BIN/wav2frames"

expect_ok help -- "$W" --help
check help_usage grep -q '^Usage: wav2frames' "$T/out"
expect_error no_input 2 "no input file" -- "$W"
expect_error bad_chunk 2 "--chunk 0 is out of range" -- "$W" --chunk 0 x.wav
expect_error bad_option 2 "unknown option '--frobnicate'" -- "$W" --frobnicate x.wav
expect_error missing_file 1 "cannot read '/nonexistent.wav'" -- "$W" /nonexistent.wav
head -c 5000 /dev/urandom >"$T/garbage.wav"
expect_error garbage_file 1 "cannot read '.*garbage.wav'" -- "$W" "$T/garbage.wav"

# 1.5 s of 44.1 kHz stereo -> 16 kHz mono: 24000 samples in 150 frames of 160, 10 ms apart.
sox -n -r 44100 -c 2 "$T/st.wav" synth 1.5 sine 440 sine 660
"$W" "$T/st.wav" >"$T/st.frames" 2>"$T/err"
"$BIN/framecat" --count "$T/st.frames" >"$T/count"
check resample_frame_count grep -qx 'AUDIO 150' "$T/count"
check ends_with_end grep -qx 'END 1' "$T/count"
"$BIN/framecat" --json "$T/st.frames" >"$T/st.json"
check timestamps_10ms bash -c "grep '\"AUDIO\"' '$T/st.json' | sed -n '1p;2p;150p' | grep -o '\"t_us\":[0-9]*' | tr '\n' ' ' | grep -qx '\"t_us\":0 \"t_us\":10000 \"t_us\":1490000 '"
check end_time bash -c "grep -q '\"type\":\"END\",\"seq\":150,\"t_us\":1500000,\"frames\":150' '$T/st.json'"
check valid_stream "$BIN/framecat" --validate "$T/st.frames"

# Downmix: left = +x, right = -x cancels; --channel 1 keeps the right channel.
sox -n -r 16000 -c 1 "$T/l.wav" synth 0.5 sine 300
sox "$T/l.wav" "$T/r.wav" vol -1
sox -M "$T/l.wav" "$T/r.wav" "$T/lr.wav"
"$W" --chunk 8000 "$T/lr.wav" | "$BIN/framecat" --json | grep '"AUDIO"' >"$T/lr.json"
check downmix_cancels bash -c "head -1 '$T/lr.json' | grep -o '\"samples\":\[.*\]' | tr -d '[]\"a-z:' | tr ',' '\n' | awk '{ if (\$1 > 1e-6 || \$1 < -1e-6) bad=1 } END { exit bad }'"
"$W" --chunk 8000 --channel 1 "$T/lr.wav" | "$BIN/framecat" --json | grep '"AUDIO"' | head -1 >"$T/ch1.json"
"$W" --chunk 8000 "$T/r.wav" | "$BIN/framecat" --json | grep '"AUDIO"' | head -1 >"$T/r.json"
check channel_select cmp -s "$T/ch1.json" "$T/r.json"
expect_error channel_out_of_range 1 "--channel 2 but .* has 2 channels" -- "$W" --channel 2 "$T/lr.wav"
# The downmix by absolute values: 16 kHz stereo s16 with left = 16384 (0.5), right = 8192
# (0.25) averages to exactly 0.375 (a sum would be 0.75); three channels 0.5, 0.25, -0.15
# (16384, 8192, -4915) to (16384 + 8192 - 4915) / 3 / 32768 = 0.2000020.
python3 - "$T" <<'PY'
import struct, sys, wave
for name, vals in (('dc2', (16384, 8192)), ('dc3', (16384, 8192, -4915))):
    w = wave.open('%s/%s.wav' % (sys.argv[1], name), 'wb')
    w.setnchannels(len(vals)); w.setsampwidth(2); w.setframerate(16000)
    w.writeframes(struct.pack('<%dh' % len(vals), *vals) * 1600)
    w.close()
PY
samples() { "$W" --chunk 1600 "$1" | "$BIN/framecat" --json | grep '"AUDIO"' | head -1 | sed 's/.*"samples":\[//; s/\].*//' | tr ',' '\n'; }
samples "$T/dc2.wav" >"$T/dc2.txt"
check downmix_average_value bash -c "[ \$(wc -l <'$T/dc2.txt') -eq 1600 ] && awk '{ d = \$1 - 0.375; if (d > 1e-6 || d < -1e-6) bad = 1 } END { exit bad }' '$T/dc2.txt'"
samples "$T/dc3.wav" >"$T/dc3.txt"
check downmix_three_channels bash -c "[ \$(wc -l <'$T/dc3.txt') -eq 1600 ] && awk '{ d = \$1 - 0.2000020; if (d > 1e-6 || d < -1e-6) bad = 1 } END { exit bad }' '$T/dc3.txt'"

# FLAC and 8 kHz input; chunking changes framing, not samples.
sox -n -r 8000 -c 1 "$T/n8.flac" synth 0.25 whitenoise
"$W" --chunk 1000 "$T/n8.flac" | "$BIN/framecat" --count >"$T/c8"
check flac_8k_upsampled grep -qx 'AUDIO 4' "$T/c8"
"$W" --chunk 7 "$T/l.wav" | "$BIN/framecat" --json | grep '"AUDIO"' | sed 's/.*"samples":\[//; s/\]}//' | tr ',' '\n' >"$T/s7"
"$W" --chunk 8000 "$T/l.wav" | "$BIN/framecat" --json | grep '"AUDIO"' | sed 's/.*"samples":\[//; s/\]}//' | tr ',' '\n' >"$T/s8000"
check chunking_same_samples cmp -s "$T/s7" "$T/s8000"
check sample_count_kept bash -c "[ \$(wc -l <'$T/s7') -eq 8000 ]"

# A float WAV holding a NaN is refused with the sample index, after the good frames only.
python3 - "$T/nan.wav" <<'PY'
import struct, sys
n = 400
data = b''.join(struct.pack('<f', 0.1) for _ in range(300)) + struct.pack('<I', 0x7fc00000) + b''.join(struct.pack('<f', 0.1) for _ in range(n - 301))
hdr = b'RIFF' + struct.pack('<I', 36 + len(data)) + b'WAVE' + b'fmt ' + struct.pack('<IHHIIHH', 16, 3, 1, 16000, 64000, 4, 32) + b'data' + struct.pack('<I', len(data))
open(sys.argv[1], 'wb').write(hdr + data)
PY
"$W" --chunk 100 "$T/nan.wav" >"$T/nan.frames" 2>"$T/nan.err"; rc=$?
check nan_exit_1 test "$rc" -eq 1
check nan_message grep -q '^wav2frames: .*sample 300 is NaN' "$T/nan.err"
# whole frames up to the bad sample, then no END (the stream failed): valid as a cut stream
check nan_no_partial_frames "$BIN/framecat" --validate --partial "$T/nan.frames"
check nan_no_end bash -c "! '$BIN/framecat' --validate '$T/nan.frames' 2>/dev/null"

# Downstream closing the pipe is not an error.
sox -n -r 16000 -c 1 "$T/long.wav" synth 30 sine 200
( "$W" "$T/long.wav"; echo $? >"$T/rc" ) | head -c 100 >/dev/null
check epipe_quiet_exit_0 grep -qx 0 "$T/rc"

# Bytes that libsndfile's MPEG probe takes for audio (two inputs found by fuzz_wav): libmpg123
# prints its resync notes on stderr itself, hundreds of lines; wav2frames keeps stderr to its
# own one line. The first decodes (as MPEG: exit 0, a valid stream, stderr empty), the second
# is refused with one line.
"$W" "$TESTDATA/mpeg-noise-decodes.bin" >"$T/mp1.frames" 2>"$T/mp1.err"; rc=$?
check mpeg_noise_exit_0 test "$rc" -eq 0
check mpeg_noise_stderr_quiet test ! -s "$T/mp1.err"
check mpeg_noise_valid "$BIN/framecat" --validate "$T/mp1.frames"
expect_error mpeg_noise_refused 1 "cannot read .*mpeg-noise-refused.bin.: not in any audio format" -- "$W" "$TESTDATA/mpeg-noise-refused.bin"
