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
