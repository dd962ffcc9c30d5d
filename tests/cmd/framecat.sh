# Program tests for framecat (and, through it, the frame reader on real byte streams).
. "$(dirname "$0")/lib.sh"

expect_ok help -- "$BIN/framecat" --help
check help_usage grep -q '^Usage: framecat' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$BIN/framecat" --bogus
expect_error missing_file 1 "cannot open '/nonexistent'" -- "$BIN/framecat" /nonexistent

# Garbage input: not frames.
head -c 100 /dev/urandom >"$T/garbage"
printf 'RIFF....WAVEfmt ' >"$T/wav"
expect_error garbage 1 "byte 0: not an avface frame" -- "$BIN/framecat" --json "$T/wav"
expect_error garbage_validate 1 "not an avface frame" -- "$BIN/framecat" --validate "$T/wav"
: >"$T/empty"
expect_error empty_has_no_end 1 "empty: input ended without END \(upstream stopped\?\) after 0 frames" -- "$BIN/framecat" --count "$T/empty"
expect_error empty_validate 1 "input ended without END" -- "$BIN/framecat" --validate "$T/empty"

# Streams written by the independent Python writer (tests/frames.py).
mk() { PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "from frames import *; import sys, struct; sys.stdout.buffer.write($1)" >"$2"; }
mk "frame('AUDIO',0,0,audio([0.5,-0.5]))+frame(777,1,5,b'opaque')+frame('END',2,125,end(2))" "$T/good"
expect_ok validate_good -- "$BIN/framecat" --validate "$T/good"
check validate_summary grep -q '^valid: 3 frames' "$T/out"
"$BIN/framecat" --json "$T/good" >"$T/good.json"
check json_audio grep -qx '{"type":"AUDIO","seq":0,"t_us":0,"sample_rate":16000,"n_samples":2,"samples":\[0.5,-0.5\]}' "$T/good.json"
check json_unknown grep -qx '{"type":"unknown-777","seq":1,"t_us":5,"len":6}' "$T/good.json"
"$BIN/framecat" --count "$T/good" >"$T/cnt"
check count_lines bash -c "[ \"\$(cat '$T/cnt' | tr '\n' ' ')\" = 'AUDIO 1 END 1 unknown-777 1 ' ]"

mk "frame('AUDIO',0,0,audio([0.5]))+frame('AUDIO',2,10,audio([0.5]))" "$T/gap"
expect_error validate_seq_gap 1 "frame 1 at byte 44: sequence number 2, want 1" -- "$BIN/framecat" --validate "$T/gap"
mk "frame('AUDIO',0,0,audio([float('nan')]))" "$T/nan"
expect_error validate_nan 1 "frame 0 at byte 0: AUDIO field samples\[0\] is NaN" -- "$BIN/framecat" --validate "$T/nan"
mk "frame('AUDIO',0,0,audio([0.1])[:-2])" "$T/short"
expect_error validate_schema 1 "AUDIO payload too short for field samples" -- "$BIN/framecat" --validate "$T/short"
expect_error json_schema 1 "AUDIO payload too short" -- "$BIN/framecat" --json "$T/short"
# A frame after the last END: the stream was cut before its own END.
mk "frame('END',0,0,end(0))+frame('AUDIO',1,0,audio([0.1]))" "$T/afterend"
expect_error validate_after_end 1 "afterend: input ended without END \(upstream stopped\?\) after 2 frames" -- "$BIN/framecat" --validate "$T/afterend"
mk "frame('AUDIO',0,0,audio([0.1]),crc=1)" "$T/crc"
expect_error bad_crc 1 "byte 0: payload CRC .* does not match" -- "$BIN/framecat" --validate "$T/crc"
mk "frame('AUDIO',0,0,b'')[:8]+struct.pack('<I',0x7fffffff)+bytes(20)" "$T/huge"
expect_error oversized 1 "payload length 2147483647 over the" -- "$BIN/framecat" "$T/huge"
mk "frame('AUDIO',0,0,audio([0.1,0.2]))[:-3]" "$T/trunc"
expect_error truncated 1 "byte 0: truncated frame: payload has" -- "$BIN/framecat" --count "$T/trunc"

# --only / --drop: a filter that keeps whole frames of the named types, renumbered.
mk "frame('AUDIO',0,0,audio([0.5]))+frame(777,1,5,b'x')+frame('AUDIO',2,10,audio([0.25]))+frame('END',3,12,end(3))" "$T/mix"
"$BIN/framecat" --only END,AUDIO "$T/mix" >"$T/only" 2>"$T/only.err"
check only_writes_valid_stream bash -c "'$BIN/framecat' --validate '$T/only' | grep -q '^valid: 3 frames'"
check only_keeps_types bash -c "[ \"\$('$BIN/framecat' --count '$T/only' | tr '\n' ' ')\" = 'AUDIO 2 END 1 ' ]"
"$BIN/framecat" --drop AUDIO --json "$T/mix" >"$T/drop.json"
check drop_json_lines bash -c "[ \$(wc -l <'$T/drop.json') -eq 2 ] && ! grep -q AUDIO '$T/drop.json'"
check only_count bash -c "[ \"\$('$BIN/framecat' --only AUDIO --count '$T/mix')\" = 'AUDIO 2' ]"
expect_error only_unknown_type 2 "unknown frame type 'FOO'" -- "$BIN/framecat" --only FOO "$T/mix"
expect_error only_with_validate 2 "does not take --only" -- "$BIN/framecat" --only END --validate "$T/mix"
expect_error only_twice 2 "one of --only / --drop" -- "$BIN/framecat" --only END --drop END "$T/mix"
# --head N[:TYPE]: the first N frames (or N frames of TYPE and what follows each), a whole
# stream: an END added at the last kept frame's time when the cut left none; the rest unread.
"$BIN/framecat" --head 2 "$T/mix" >"$T/head2"
check head_valid_stream bash -c "'$BIN/framecat' --validate '$T/head2' | grep -q '^valid: 3 frames'"
check head_first_frames bash -c "[ \"\$('$BIN/framecat' --json '$T/head2' | python3 -c 'import json, sys; print(\" \".join(\"%s/%d/%d\" % (o[\"type\"], o[\"seq\"], o[\"t_us\"]) for o in map(json.loads, sys.stdin)))')\" = 'AUDIO/0/0 unknown-777/1/5 END/2/5' ]"
"$BIN/framecat" --head 1:AUDIO "$T/mix" >"$T/head1a"
check head_type_keeps_following bash -c "[ \"\$('$BIN/framecat' --count '$T/head1a' | tr '\n' ' ')\" = 'AUDIO 1 END 1 unknown-777 1 ' ]"
check head_json_count bash -c "[ \"\$('$BIN/framecat' --head 1 --count '$T/mix')\" = 'AUDIO 1' ]"
check head_with_only bash -c "[ \"\$('$BIN/framecat' --only AUDIO,END --head 3 --count '$T/mix' | tr '\n' ' ')\" = 'AUDIO 2 END 1 ' ]"
"$BIN/framecat" --head 4 "$T/mix" >"$T/head4"
check head_past_end_same bash -c "[ \"\$('$BIN/framecat' --count '$T/head4' | tr '\n' ' ')\" = 'AUDIO 2 END 1 unknown-777 1 ' ]"
# the rest is not read: a stream cut after its first frames is fine to take the head of
{ head -c 44 "$T/mix"; printf 'garbage'; } >"$T/headcut"
expect_ok head_rest_unread -- "$BIN/framecat" --head 1 --count "$T/headcut"
expect_error head_bad_n 2 "--head wants an integer, got 'x'" -- "$BIN/framecat" --head x "$T/mix"
expect_error head_bad_type 2 "--head: unknown frame type 'FOO'" -- "$BIN/framecat" --head 1:FOO "$T/mix"
expect_error head_with_validate 2 "does not take --only / --drop / --head" -- "$BIN/framecat" --head 1 --validate "$T/mix"

# Streams that end without END (a producer that stopped between frames): shown, counted or
# filtered up to where they stop, then one error line and exit 1.
mk "frame('AUDIO',0,0,audio([0.5]))+frame('AUDIO',1,10,audio([0.25]))" "$T/noend"
"$BIN/framecat" --json "$T/noend" >"$T/noend.json" 2>"$T/noend.err"
check noend_json_exit1 test $? -eq 1
check noend_json_shows_all bash -c "[ \$(grep -c '\"type\":\"AUDIO\"' '$T/noend.json') -eq 2 ]"
check noend_json_one_line bash -c "[ \$(wc -l <'$T/noend.err') -eq 1 ] && grep -q '^framecat: .*noend: input ended without END (upstream stopped?) after 2 frames' '$T/noend.err'"
"$BIN/framecat" --count "$T/noend" >"$T/noend.cnt" 2>/dev/null
check noend_count_prints_counts bash -c "[ \"\$(cat '$T/noend.cnt')\" = 'AUDIO 2' ]"
"$BIN/framecat" --count "$T/noend" >/dev/null 2>&1
check noend_count_exit1 test $? -eq 1
expect_error noend_validate 1 "input ended without END" -- "$BIN/framecat" --validate "$T/noend"
expect_ok noend_partial -- "$BIN/framecat" --validate --partial "$T/noend"
check noend_partial_summary grep -q '^valid: 2 frames, .*(no END: cut between frames)' "$T/out"
expect_error partial_needs_validate 2 "--partial goes with --validate" -- "$BIN/framecat" --partial --json "$T/noend"
"$BIN/framecat" --only AUDIO "$T/noend" >"$T/noend.only" 2>/dev/null
check noend_only_exit1 test $? -eq 1
check noend_only_wrote_both bash -c "'$BIN/framecat' --validate --partial '$T/noend.only' | grep -q '^valid: 2 frames'"

# Concatenated utterances: several ENDs, numbering continued or restarted after each.
mk "frame('LABEL',0,0,struct.pack('<III',10,0,1)+b'a')+frame('END',1,10,end(1))+frame('LABEL',2,20,struct.pack('<III',10,0,1)+b'b')+frame('END',3,30,end(1))" "$T/two"
cat "$T/two" "$T/good" >"$T/cat"
expect_ok validate_two_utterances -- "$BIN/framecat" --validate "$T/two"
check two_utterances_summary grep -q '^valid: 4 frames' "$T/out"
expect_ok validate_concatenated_files -- "$BIN/framecat" --validate "$T/cat"
check concatenated_summary grep -q '^valid: 7 frames' "$T/out"
mk "frame('END',0,0,end(0))+frame('AUDIO',5,1,audio([0.1]))+frame('END',6,2,end(1))" "$T/badrestart"
expect_error validate_restart_not_zero 1 "frame 1 at byte 40: sequence number 5, want 1" -- "$BIN/framecat" --validate "$T/badrestart"

# END is checked by the reader: 8 bytes, whatever the program.
mk "frame('AUDIO',0,0,audio([0.5]))+frame('END',1,10,b'1234')" "$T/badend"
expect_error bad_end_payload 1 "byte 44: END frame with a 4-byte payload, want 8" -- "$BIN/framecat" --count "$T/badend"

# Non-finite numbers: every float field, named with its index; Inf as well as NaN.
mk "frame('PSPP',0,0,struct.pack('<fIff',0.5,2,0.5,float('-inf')))+frame('END',1,0,end(1))" "$T/inf"
expect_error validate_inf 1 "frame 0 at byte 0: PSPP field posteriors\[1\] is -Inf" -- "$BIN/framecat" --validate "$T/inf"
mk "frame('PSPP',0,0,struct.pack('<fIff',float('nan'),2,0.5,0.5))+frame('END',1,0,end(1))" "$T/nans"
expect_error validate_nan_scalar 1 "PSPP field silence is NaN" -- "$BIN/framecat" --validate "$T/nans"
# MARKERS positions are `nonfinite` in the schema (a marker not seen): NaN there is data.
mk "frame('MARKERS',0,0,struct.pack('<Iffff',1,float('nan'),0,0,-1.0))+frame('END',1,0,end(1))" "$T/mk"
expect_ok markers_nan_allowed -- "$BIN/framecat" --validate "$T/mk"
mk "frame('MARKERS',0,0,struct.pack('<Iffff',1,0,0,0,float('nan')))+frame('END',1,0,end(1))" "$T/mkres"
expect_error markers_residual_nan 1 "MARKERS field residual\[0\] is NaN" -- "$BIN/framecat" --validate "$T/mkres"

# A reader that stops early (head): quiet exit 0, not SIGPIPE.
mk "b''.join(frame('AUDIO',k,10*k,audio([0.5]*64)) for k in range(3000))+frame('END',3000,0,end(3000))" "$T/long"
check json_head_quiet bash -c "set -o pipefail; '$BIN/framecat' --json '$T/long' 2>'$T/head.err' | head -1 >/dev/null; [ \$? -eq 0 ] && [ ! -s '$T/head.err' ]"
check count_closed_stdout_quiet bash -c "'$BIN/framecat' --count '$T/long' 2>'$T/head.err' | true; [ \${PIPESTATUS[0]} -eq 0 ] && [ ! -s '$T/head.err' ]"
