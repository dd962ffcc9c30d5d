# Program tests for plp-extract: frame rate and shape, timestamps, chunking, pass-through and
# order, END handling, bad input.
. "$(dirname "$0")/lib.sh"
P="$BIN/plp-extract"
W="$BIN/wav2frames"
J() { "$BIN/framecat" --json "$@"; }
# Streams written by the independent Python writer (tests/frames.py).
mk() { PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "from frames import *; import sys, struct; sys.stdout.buffer.write($1)" >"$2"; }

expect_ok help -- "$P" --help
check help_usage grep -q '^Usage: plp-extract \[options\]' "$T/out"
check help_purpose bash -c "head -1 '$T/out' | grep -q '^plp-extract: '"
check help_says_causal grep -q 'no lookahead beyond the 25 ms' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$P" --bogus
expect_error window_zero 2 "--window-frames 0 is out of range" -- "$P" --window-frames 0
expect_error window_not_number 2 "--window-frames wants an integer, got 'x'" -- "$P" --window-frames x
expect_error window_missing 2 "--window-frames needs a value" -- "$P" --window-frames
expect_error stray_argument 2 "unexpected argument 'in.frames'" -- "$P" in.frames

# 2 s of a vowel-like tone: (32000 - 400) / 160 + 1 = 198 windows, 100 per second.
sox -n -r 16000 -c 1 "$T/a.wav" synth 2 sawtooth 140 vol 0.5 lowpass 3000
"$W" "$T/a.wav" >"$T/a.frames"
"$P" <"$T/a.frames" >"$T/a.plp" 2>"$T/err"
check exit_clean test ! -s "$T/err"
"$BIN/framecat" --count "$T/a.plp" >"$T/cnt"
check frame_count bash -c "[ \"\$(tr '\n' ' ' <'$T/cnt')\" = 'PLP 198 END 1 ' ]"
valid() { "$BIN/framecat" --validate "$1" >/dev/null; }
check valid_stream valid "$T/a.plp"
J "$T/a.plp" >"$T/a.json"
check thirteen_values bash -c "grep '\"PLP\"' '$T/a.json' | sed 's/.*\"coeffs\":\[//; s/\]}//' | awk -F, 'NF != 13 { bad = 1 } END { exit bad }'"
check n_coeffs_13 bash -c "[ \$(grep -c '\"n_coeffs\":13,' '$T/a.json') -eq 198 ]"
check normalised_flag bash -c "[ \$(grep -c '\"normalised\":1,' '$T/a.json') -eq 198 ]"
# Window centres: 12.5 ms, then every 10 ms (100 frames/s).
grep '"PLP"' "$T/a.json" | sed 's/.*"t_us":\([0-9-]*\),.*/\1/' >"$T/t"
check first_t_us bash -c "[ \"\$(head -1 '$T/t')\" = 12500 ]"
check hop_10ms bash -c "awk 'NR > 1 && \$1 - p != 10000 { bad = 1 } { p = \$1 } END { exit bad }' '$T/t'"
check end_last bash -c "tail -1 '$T/a.json' | grep -q '\"type\":\"END\",\"seq\":198,\"t_us\":2000000'"

# Timestamps follow the first AUDIO frame's t_us; raw mode says normalised 0.
"$W" --start-us 1000000 "$T/a.wav" | "$P" --no-norm | J >"$T/raw.json"
check start_offset bash -c "grep -m1 '\"PLP\"' '$T/raw.json' | grep -q '\"t_us\":1012500,\"normalised\":0,'"
check raw_all_zero_flag bash -c "[ \$(grep -c '\"normalised\":0,' '$T/raw.json') -eq 198 ]"

# The chunking of the audio does not change a single value.
for c in 1 7 1000 32000; do
    "$W" --chunk $c "$T/a.wav" | "$P" | J | grep '"PLP"' >"$T/c$c.json"
    check "chunk_${c}_identical" cmp -s "$T/c$c.json" <(grep '"PLP"' "$T/a.json")
done
"$P" --window-frames 50 <"$T/a.frames" | J | grep '"PLP"' >"$T/w50.json"
check window_option_changes_output bash -c "! cmp -s '$T/w50.json' <(grep '\"PLP\"' '$T/a.json')"
# Without the warm start, the first 50 frames of a 50- and a 300-frame window are the same
# statistics; with it they differ (the prior fades over the window's length).
"$P" --window-frames 50 --warmup-frames 0 <"$T/a.frames" | J | grep '"PLP"' >"$T/w50p.json"
"$P" --warmup-frames 0 <"$T/a.frames" | J | grep '"PLP"' >"$T/w300p.json"
check window_option_same_start bash -c "cmp -s <(head -50 '$T/w50p.json') <(head -50 '$T/w300p.json')"
check warmup_changes_start bash -c "! cmp -s <(head -50 '$T/w300p.json') <(head -50 '$T/a.json')"
# Plain window: the first frame normalises to all zeros; the warm start without the c0 floor
# rule leaves only c0 at zero (its own mean); with the rule (default) c0 starts below zero.
check no_warmup_first_frame_zero bash -c "head -1 '$T/w300p.json' | grep -q '\"coeffs\":\[0,0,0,0,0,0,0,0,0,0,0,0,0\]'"
"$P" --c0-floor 0 <"$T/a.frames" | J | grep '"PLP"' >"$T/nofloor.json"
check warmup_first_frame_not_zero bash -c "head -1 '$T/nofloor.json' | grep -q '\"coeffs\":\[0,' && ! head -1 '$T/nofloor.json' | grep -q '\"coeffs\":\[0,0,0,0,0,0,0,0,0,0,0,0,0\]'"
check c0_floor_first_frame_below_zero bash -c "grep -m1 '\"PLP\"' '$T/a.json' | grep -q '\"coeffs\":\[-[0-9.]*,'"
check c0_floor_only_c0_and_start python3 -c "
import json
a = [json.loads(l)['coeffs'] for l in open('$T/a.json') if '\"PLP\"' in l]
b = [json.loads(l)['coeffs'] for l in open('$T/nofloor.json')]
assert len(a) == len(b) > 0
assert any(x[0] != y[0] for x, y in zip(a, b)), 'the rule changed nothing'
assert all(x[1:] == y[1:] for x, y in zip(a, b)), 'the c0 rule changed c1..c12'"
expect_error c0_floor_range 2 "--c0-floor -1 is out of range" -- "$P" --c0-floor -1
expect_error c0_floor_missing 2 "--c0-floor needs a value" -- "$P" --c0-floor
expect_error warmup_range 2 "--warmup-frames -1 is out of range" -- "$P" --warmup-frames -1
expect_error warmup_missing 2 "--warmup-frames needs a value" -- "$P" --warmup-frames

# Real speech (the bundled CC0 utterance): finite, valid, 100 frames/s.
speech="$AVFACE_ROOT/data/speech/arctic_a0001.flac"
if [ -f "$speech" ]; then
    "$W" "$speech" | "$P" >"$T/sp.plp"
    check speech_valid valid "$T/sp.plp"
else
    fail speech_valid "no bundled utterance $speech (committed in data/speech)"
fi

# Pass-through and order: PLP frames come right after the AUDIO frame completing their
# window, other frames keep their place and bytes, END comes after the last PLP frame.
# 800 samples complete windows 0..2; 1600 complete windows 3..7.
mk "frame('AUDIO',0,0,audio([0.1*((i*37)%11-5) for i in range(800)]))\
+frame('LABEL',1,30000,struct.pack('<III',20000,1,2)+b'aa')\
+frame(999,2,40000,b'opaque bytes')\
+frame('AUDIO',3,50000,audio([0.1*((i*53)%7-3) for i in range(800)]))\
+frame('END',4,100000,end(2))" "$T/mixed"
"$P" <"$T/mixed" >"$T/mixed.out" 2>"$T/err"
check mixed_exit_clean test ! -s "$T/err"
J "$T/mixed.out" >"$T/mixed.json"
check order bash -c "[ \"\$(sed 's/^{\"type\":\"\([^\"]*\)\".*/\1/' '$T/mixed.json' | tr '\n' ' ')\" = 'PLP PLP PLP LABEL unknown-999 PLP PLP PLP PLP PLP END ' ]"
check plp_times bash -c "[ \"\$(grep '\"PLP\"' '$T/mixed.json' | sed 's/.*\"t_us\":\([0-9]*\),.*/\1/' | tr '\n' ' ')\" = '12500 22500 32500 42500 52500 62500 72500 82500 ' ]"
check label_untouched grep -qx '{"type":"LABEL","seq":3,"t_us":30000,"duration_us":20000,"state":1,"name_len":2,"name":"aa"}' "$T/mixed.json"
check unknown_untouched grep -qx '{"type":"unknown-999","seq":4,"t_us":40000,"len":12}' "$T/mixed.json"
check unknown_bytes bash -c "grep -c 'opaque bytes' '$T/mixed.out' | grep -qx 1"
check end_untouched grep -qx '{"type":"END","seq":10,"t_us":100000,"frames":2}' "$T/mixed.json"
check mixed_valid valid "$T/mixed.out"

# Frames only, no AUDIO: passed straight through. Empty input: empty output.
mk "frame(999,0,5,b'x')+frame('END',1,6,end(1))" "$T/noaudio"
"$P" <"$T/noaudio" | J >"$T/noaudio.json"
check no_audio_pass bash -c "[ \"\$(wc -l <'$T/noaudio.json')\" -eq 2 ]"
: >"$T/empty"
# An empty input is a cut stream (no END): the frame reader's error (issue 12), no output.
expect_error empty_input 1 "input ended without END" -- "$P" <"$T/empty"
check empty_no_output test ! -s "$T/out"

# END starts a new stream: the second source gets its own time origin and history.
"$W" --start-us 5000000 "$T/a.wav" >"$T/b.frames"
cat "$T/a.frames" "$T/b.frames" | "$P" | J >"$T/ab.json"
check two_streams_count bash -c "[ \$(grep -c '\"PLP\"' '$T/ab.json') -eq 396 ]"
check second_stream_restarts bash -c "cmp -s <(grep '\"PLP\"' '$T/ab.json' | tail -198 | sed 's/\"seq\":[0-9]*,\"t_us\":[0-9]*,//') <(grep '\"PLP\"' '$T/a.json' | sed 's/\"seq\":[0-9]*,\"t_us\":[0-9]*,//')"
check second_stream_time bash -c "grep '\"PLP\"' '$T/ab.json' | sed -n 199p | grep -q '\"t_us\":5012500,'"

# Bad input: one line, exit 1, nothing on stdout.
mk "frame('AUDIO',0,20000,audio([0.0]*441,rate=44100))" "$T/rate"
expect_error wrong_rate 1 "AUDIO frame at t_us=20000 has sample rate 44100 Hz, want 16000 \(resample with wav2frames\)$" -- "$P" <"$T/rate"
mk "frame('AUDIO',0,0,audio([0.1]*100+[float('nan')]+[0.1]*400))" "$T/nan"
# (The frame reader may catch it first, naming the field: "samples[100] is NaN".)
expect_error nan_sample 1 "AUDIO frame at t_us=0: .*(sample 100 of 501 is NaN or infinite|samples\[100\] is NaN)" -- "$P" <"$T/nan"
mk "frame('AUDIO',0,0,audio([0.1]*10+[float('inf')]))" "$T/inf"
expect_error inf_sample 1 "(sample 10 of 11 is NaN or infinite|samples\[10\] is \+Inf)" -- "$P" <"$T/inf"
mk "frame('AUDIO',0,0,audio([0.1]*3)[:-2])" "$T/short"
expect_error bad_payload 1 "AUDIO frame at t_us=0: .*too short" -- "$P" <"$T/short"
# Truncated inside the third AUDIO frame (two 160-sample frames make no window yet).
"$W" "$T/a.wav" | head -c 1500 >"$T/trunc"
expect_error truncated 1 "stdin: byte 1360: truncated frame" -- "$P" <"$T/trunc"
printf 'RIFF....WAVEfmt garbage' >"$T/garbage"
expect_error garbage 1 "not an avface frame" -- "$P" <"$T/garbage"

# Downstream closing the pipe is not an error.
"$W" "$T/a.wav" | "$P" | head -c 100 >/dev/null
check epipe_quiet test "${PIPESTATUS[1]}" -eq 0

# END restarts the extractor (normalisation history, time origin): a recording after another
# one and its END gives exactly the PLP frames it gives alone.
sox -n -r 16000 -c 1 "$T/b.wav" synth 1 square 220 vol 0.3 lowpass 2500
"$W" "$T/b.wav" >"$T/b.frames"
cat "$T/a.frames" "$T/b.frames" | "$P" | J | sed '1,/"END"/d' | sed 's/"seq":[0-9]*,//' >"$T/after.json"
"$P" <"$T/b.frames" | J | sed 's/"seq":[0-9]*,//' >"$T/alone.json"
check end_resets_extractor bash -c "[ \$(grep -c '\"PLP\"' '$T/alone.json') -eq 98 ] && cmp -s '$T/after.json' '$T/alone.json'"
