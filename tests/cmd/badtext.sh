# Pathological text (issue 12 item 7) through dnn-align and tts-label: a long word or an
# oversized transcript is refused before flite's front end sees it (one line, exit 1, no
# stdout, the text's bytes escaped, not echoed raw); words up to the 256-byte limit still go
# through. Before the limits, 64k letters cost dnn-align over a minute of CPU.
. "$(dirname "$0")/lib.sh"
A="$BIN/dnn-align"
L="$BIN/tts-label"
word() { python3 -c "import sys; sys.stdout.write('$1' * $2)"; }

expect_error align_64k_letter_word 1 'a word of 65536 bytes at byte 0 of the text is over the 256-byte limit' -- "$A" --text "$(word a 65536)" --show-phones
expect_error align_257_letter_word 1 'a word of 257 bytes at byte 6 of the text is over the 256-byte limit' -- "$A" --text "hello $(word b 257) world" --show-phones
expect_ok align_256_letter_word -- "$A" --text "hello $(word b 256)" --show-phones
# flite spells an unknown run of one letter out: "hello", then 256 words "b iy"
check align_256_letter_word_has_phones bash -c "head -1 '$T/out' | grep -qx 'hh ah l ow' && [ \$(grep -cx 'b iy' '$T/out') -eq 256 ]"
expect_error align_36kb_transcript 1 'a transcript of 36000 bytes is over the limit of 4096 phones' -- "$A" --text "$(word 'hello ' 6000)" --show-phones
# a control byte and a cut UTF-8 sequence in the echoed transcript are escaped
expect_error align_binary_escaped 1 'transcript "x\\x01y\\xc3 x{10}' -- "$A" --text "$(printf 'x\001y\303 ')$(word x 300)" --show-phones
check align_binary_no_raw_bytes bash -c "! LC_ALL=C grep -q \$'[\\x01\\xc3]' '$T/err'"

printf '( long "%s" )\n' "$(word a 5000)" >"$T/long-word.data"
expect_error tts_5000_letter_word 1 'a word of 5000 bytes at byte 0 of the text is over the 256-byte limit' -- "$L" "$T/long-word.data"
word a 20000 >"$T/long-line.txt"
expect_error tts_line_over_buffer 1 'long-line.txt:1: line longer than 8190 bytes' -- "$L" --text-lines "$T/long-line.txt"
printf 'hello %s\n' "$(word e 256)" >"$T/ok-word.txt"
expect_ok tts_256_letter_word -- "$L" --text-lines "$T/ok-word.txt"
check tts_256_letter_word_valid bash -c "'$BIN/framecat' --validate '$T/out' >/dev/null"
