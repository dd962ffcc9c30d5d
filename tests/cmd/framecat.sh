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
expect_ok empty_ok -- "$BIN/framecat" --count "$T/empty"
check empty_counts_nothing test ! -s "$T/out"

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
expect_error validate_nan 1 "AUDIO field samples is NaN" -- "$BIN/framecat" --validate "$T/nan"
mk "frame('AUDIO',0,0,audio([0.1])[:-2])" "$T/short"
expect_error validate_schema 1 "AUDIO payload too short for field samples" -- "$BIN/framecat" --validate "$T/short"
expect_error json_schema 1 "AUDIO payload too short" -- "$BIN/framecat" --json "$T/short"
mk "frame('END',0,0,end(0))+frame('AUDIO',1,0,audio([0.1]))" "$T/afterend"
expect_error validate_after_end 1 "AUDIO after END" -- "$BIN/framecat" --validate "$T/afterend"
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
