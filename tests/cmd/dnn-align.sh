# Program tests for dnn-align: options, end to end on synthetic PSPP frames (posteriors peaked
# at a known segmentation, with noise, written by tests/frames.py), labels tiling the PSPP span
# in time order, pass-through, utterances split by END, --merge, errors.
. "$(dirname "$0")/lib.sh"
P="$BIN/dnn-align"
J() { "$BIN/framecat" --json "$@"; }

expect_ok help -- "$P" --help
check help_usage grep -q '^Usage: dnn-align \[options\]' "$T/out"
check help_purpose bash -c "head -1 '$T/out' | grep -q '^dnn-align: '"
check help_says_offline grep -q 'Offline: nothing of an utterance is written before its END' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$P" --bogus
expect_error no_transcript 2 "no transcript: give --text, --text-file or --transcripts" -- "$P"
expect_error two_sources 2 "give only one of --text" -- "$P" --text a --text-file b
expect_error text_missing 2 "option '--text' needs a value" -- "$P" --text
expect_error utt_needs_dir 2 "--utt a0001 needs --transcripts DIR" -- "$P" --text a --utt a0001
expect_error bad_sil_mode 2 "--sil-between wants optional, none or required, got 'maybe'" -- "$P" --text a --sil-between maybe
expect_error self_loop_range 2 "--self-loop 1 is out of range" -- "$P" --text a --self-loop 1
expect_error stray_argument 2 "unexpected argument 'x.frames'" -- "$P" --text a x.frames
expect_error no_text_file 1 "cannot open transcript file 'nope.txt'" -- "$P" --text-file nope.txt
# issue 12 (lib/align/transcripts.c): a NUL byte (it cut the file short), a control byte (shown
# escaped, never raw), a line over 32768 bytes are refused naming the file and line.
printf 'hello world\nbye\000 now\nlast\n' >"$T/nul.txt"
expect_error text_file_nul 1 "transcript file '.*/nul.txt' line 2: a NUL byte" -- "$P" --text-file "$T/nul.txt"
printf 'hi \033[31m there\n' >"$T/esc.txt"
expect_error text_file_control 1 "line 1: control byte .x1b at byte 4 of 'hi .x1b\\[31m there'" -- "$P" --text-file "$T/esc.txt"
python3 -c "print('a ' * 20000)" >"$T/long.txt"
expect_error text_file_long 1 "transcript file '.*/long.txt' line 1: longer than 32768 bytes" -- "$P" --text-file "$T/long.txt"
mkdir -p "$T/trbad"
printf 'x\001y\n' >"$T/trbad/u1.txt"
expect_error transcripts_control 1 "transcript '.*/u1.txt' line 1: control byte .x01 at byte 2 of 'x.x01y'" -- "$P" --transcripts "$T/trbad" --utt u1 --show-phones

"$P" --default-classes >"$T/classes"
check default_classes bash -c "[ \$(wc -l <'$T/classes') -eq 120 ] && head -1 '$T/classes' | grep -qx sil_1"

# synth.py CLASSES PHONES OUT TRUTH SEED T0 PAUSES: PSPP frames every 10 ms from t_us = T0 for
# the words of PHONES (dnn-align --show-phones), each state 1..6 frames, silence of
# PAUSES[i] frames before word i (the last entry: after the last word; 0 = none), posteriors
# peaked (0.25..0.7) at the true state with random mass elsewhere; an opaque frame in the
# middle, END at the end. TRUTH gets the true state labels "t_us duration state phone".
cat >"$T/synth.py" <<'EOF'
import random, struct, sys
from frames import frame, end
classes = [l.strip() for l in open(sys.argv[1]) if l.strip()]
idx = {c: i for i, c in enumerate(classes)}
words = [l.split() for l in open(sys.argv[2]) if l.strip()]
out, truth_path, seed, t0 = sys.argv[3], sys.argv[4], int(sys.argv[5]), int(sys.argv[6])
pauses = [int(x) for x in sys.argv[7].split(',')]
rnd = random.Random(seed)
path = []  # (phone, state, frames)
for w, ph in enumerate(words):
    if pauses[w]:
        path.append(('sil', 0, pauses[w]))
    for p in ph:
        for s in (1, 2, 3):
            path.append((p, s, rnd.randint(1, 6)))
if pauses[len(words)]:
    path.append(('sil', 0, pauses[len(words)]))
seq, frames, truth, i = 0, b'', [], 0
for p, s, n in path:
    states = [s] * n if s else [1 + k * 3 // n for k in range(n)]
    spans = {}
    for st in states:
        c = idx['%s_%d' % (p, st)]
        peak = rnd.uniform(0.25, 0.7)
        other = [rnd.random() * rnd.random() for _ in classes]
        tot = sum(other)
        post = [(1 - peak) * o / tot for o in other]
        post[c] += peak
        sil = sum(post[idx['sil_%d' % k]] for k in (1, 2, 3))
        t = t0 + 10000 * i
        frames += frame('PSPP', seq, t, struct.pack('<fI', sil, len(classes)) +
                        struct.pack('<%df' % len(classes), *post))
        seq += 1
        if i == 7:
            frames += frame(999, seq, t, b'opaque'); seq += 1
        spans.setdefault(st, [t - 5000, 0])[1] += 10000
        i += 1
    for st in sorted(spans):
        truth.append('%d %d %d %s' % (spans[st][0], spans[st][1], st, p))
frames += frame('END', seq, t0 + 10000 * i, end(seq))
open(out, 'wb').write(frames)
open(truth_path, 'w').write('\n'.join(truth) + '\n')
EOF
synth() { PYTHONPATH="$AVFACE_ROOT/tests" python3 "$T/synth.py" "$T/classes" "$@"; }
# label lines "t_us duration state name" of a JSON dump
labels() { grep '"LABEL"' "$1" | sed 's/.*"t_us":\([0-9-]*\),"duration_us":\([0-9]*\),"state":\([0-9]*\),.*"name":"\([a-z]*\)".*/\1 \2 \3 \4/'; }

text="Hello, quick world."
"$P" --text "$text" --show-phones >"$T/ph"
check show_phones bash -c "[ \"\$(tr '\n' '|' <'$T/ph')\" = 'hh ah l ow|k w ih k|w er l d|' ]"
synth "$T/ph" "$T/a.pspp" "$T/a.truth" 1 12500 0,12,0,25
"$P" --text "$text" <"$T/a.pspp" >"$T/a.out" 2>"$T/err"
check exit_clean test ! -s "$T/err"
check valid bash -c "'$BIN/framecat' --validate '$T/a.out' >/dev/null"
J "$T/a.out" >"$T/a.json"
labels "$T/a.json" >"$T/a.lab"
# Truth silences are one span; the aligner's have three states: compare boundaries only.
bounds() { awk '{ print $1 } END { print $1 + $2 }' "$1" | sort -n | uniq; }
check label_count bash -c "[ \$(wc -l <'$T/a.lab') -eq \$(( (12 + 2) * 3 )) ]"
check phone_bounds_exact bash -c "cmp -s <(awk '\$3 == 1 { print \$1 }' '$T/a.lab') <(awk '\$3 == 1 { print \$1 }' '$T/a.truth')"
check state_bounds_within_1_frame bash -c "awk 'NR == FNR { if (\$4 != \"sil\") t[++n] = \$1; next } \$4 != \"sil\" { m++; d = \$1 - t[m]; if (d < 0) d = -d; if (d > 10000) bad = 1 } END { exit bad || m != n }' '$T/a.truth' '$T/a.lab'"
check first_label_at_span_start bash -c "head -1 '$T/a.lab' | grep -q '^7500 '"
npspp=$(grep -c "\"PSPP\"" <(J "$T/a.pspp"))
last_t=$(grep '"PSPP"' <(J "$T/a.pspp") | tail -1 | sed 's/.*"t_us":\([0-9]*\),.*/\1/')
check covers_span_exactly bash -c "awk -v e=$((last_t + 5000)) 'NR == 1 { t = \$1 } \$1 != t { bad = 1 } { t = \$1 + \$2 } END { exit bad || t != e }' '$T/a.lab'"
check states_1_to_3 bash -c "awk '\$3 < 1 || \$3 > 3 { bad = 1 } END { exit bad }' '$T/a.lab'"
check no_leading_sil bash -c "head -1 '$T/a.lab' | grep -q ' hh$'"
want_sil=$(awk '$4 == "sil" && $3 == 1 { print $1 }' "$T/a.truth" | tr '\n' ' ')
check sil_only_where_pauses bash -c "[ \"\$(awk '\$3 == 1 && \$4 == \"sil\" { print \$1 }' '$T/a.lab' | tr '\n' ' ')\" = '$want_sil' ]"
check pspp_consumed bash -c "! grep -q '\"PSPP\"' '$T/a.json'"
check opaque_passed bash -c "grep -c '\"unknown-999\"' '$T/a.json' | grep -qx 1"
check end_last bash -c "tail -1 '$T/a.json' | grep -q '\"type\":\"END\"'"
check time_order bash -c "sed 's/.*\"t_us\":\([0-9-]*\),.*/\1/' '$T/a.json' | awk 'NR > 1 && \$1 < p { bad = 1 } { p = \$1 } END { exit bad }'"

# --keep-pspp passes them on, in order among the labels; --phones gives whole phones.
"$P" --text "$text" --keep-pspp <"$T/a.pspp" | J >"$T/k.json"
check keep_pspp bash -c "[ \$(grep -c '\"PSPP\"' '$T/k.json') -eq $npspp ]"
check keep_time_order bash -c "sed 's/.*\"t_us\":\([0-9-]*\),.*/\1/' '$T/k.json' | awk 'NR > 1 && \$1 < p { bad = 1 } { p = \$1 } END { exit bad }'"
"$P" --text "$text" --phones <"$T/a.pspp" | J >"$T/p.json"
labels "$T/p.json" >"$T/p.lab"
check phones_count bash -c "[ \$(wc -l <'$T/p.lab') -eq 14 ]"
check phones_state0 bash -c "awk '\$3 != 0 { bad = 1 } END { exit bad }' '$T/p.lab'"
check phones_same_bounds bash -c "cmp -s <(awk '{ print \$1 }' '$T/p.lab') <(awk '\$3 == 1 { print \$1 }' '$T/a.lab')"

# Whole-phone classes (40, named by --classes), and the same for a class file of states.
sed -n 's/_1$//p' "$T/classes" >"$T/classes40"
PYTHONPATH="$AVFACE_ROOT/tests" python3 - "$T/a.pspp" "$T/a40.pspp" <<'EOF'
import struct, sys, zlib
from frames import frame
d, out, o, seq = open(sys.argv[1], 'rb').read(), b'', 0, 0
while o < len(d):
    typ, ln = struct.unpack_from('<HI', d, o + 6)
    seq_t = struct.unpack_from('<Qq', d, o + 16)
    pay = d[o + 32:o + 32 + ln]
    if typ == 3:
        sil, n = struct.unpack_from('<fI', pay)
        p = struct.unpack_from('<%df' % n, pay, 8)
        q = [p[3 * i] + p[3 * i + 1] + p[3 * i + 2] for i in range(n // 3)]
        pay = struct.pack('<fI', sil, len(q)) + struct.pack('<%df' % len(q), *q)
    out += frame(typ, seq, seq_t[1], pay)
    seq += 1
    o += 32 + ln
open(sys.argv[2], "wb").write(out)
EOF
"$P" --text "$text" --phones <"$T/a40.pspp" | J >"$T/p40.json"
labels "$T/p40.json" >"$T/p40.lab"
check forty_classes_default bash -c "[ \$(wc -l <'$T/p40.lab') -eq 14 ]"
# (each output to a file first: no PIPESTATUS index to get wrong)
"$P" --text "$text" --phones --classes "$T/classes40" <"$T/a40.pspp" >"$T/n40.out"
J "$T/n40.out" >"$T/n40.json"
check forty_classes_named bash -c "grep -q LABEL '$T/p40.json' && cmp -s '$T/n40.json' '$T/p40.json'"
"$P" --text "$text" --classes "$T/classes" <"$T/a.pspp" >"$T/cf.out"
check class_file_default_order cmp -s "$T/cf.out" "$T/a.out"
head -100 "$T/classes" >"$T/classes100"
expect_error class_count 1 "class file '.*' names 100 classes but the PSPP frames have 120" -- "$P" --text "$text" --classes "$T/classes100" <"$T/a.pspp"

# Two utterances split by END, each on its own clock, transcripts from a file / a directory.
"$P" --text "Good day." --show-phones >"$T/ph2"
synth "$T/ph2" "$T/b.pspp" "$T/b.truth" 2 3012500 10,0,10
cat "$T/a.pspp" "$T/b.pspp" >"$T/ab.pspp"
printf '%s\n\n%s\n' "$text" "Good day." >"$T/ab.txt"
"$P" --text-file "$T/ab.txt" <"$T/ab.pspp" | J >"$T/ab.json"
check two_utterances_two_ends bash -c "[ \$(grep -c '\"END\"' '$T/ab.json') -eq 2 ]"
check first_utterance_same bash -c "cmp -s <(sed -n '1,/\"END\"/p' '$T/ab.json') '$T/a.json'"
check second_utterance_clock bash -c "sed '1,/\"END\"/d' '$T/ab.json' | grep -m1 '\"LABEL\"' | grep -q '\"t_us\":3007500,'"
mkdir -p "$T/tr"
echo "$text" >"$T/tr/x0001.txt"
echo "Good day." >"$T/tr/x0002.txt"
"$P" --transcripts "$T/tr" <"$T/ab.pspp" | J >"$T/trd.json"
check transcripts_dir_in_order bash -c "grep -q LABEL '$T/ab.json' && cmp -s '$T/trd.json' '$T/ab.json'"
"$P" --transcripts "$T/tr" --utt x0002 <"$T/b.pspp" | J >"$T/b.json"
check transcripts_utt bash -c "[ \$(grep -c '\"LABEL\"' '$T/b.json') -eq \$(( (3 + 2 + 2) * 3 )) ]"
# (the first utterance is out before the second shows up)
"$P" --text "$text" <"$T/ab.pspp" >"$T/one.out" 2>"$T/err"
rc=$?
check text_one_utterance bash -c "[ $rc -eq 1 ] && grep -q '^dnn-align: the stream has a second utterance but --text gives one transcript' '$T/err' && cmp -s '$T/one.out' '$T/a.out'"
expect_error utt_missing 1 "no transcript '.*/x0009.txt' for --utt x0009" -- "$P" --transcripts "$T/tr" --utt x0009

# --merge: another stream's frames join the output by t_us, its END dropped.
PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
from frames import *; import sys
sys.stdout.buffer.write(b''.join(frame(998, i, 12500 + 10000 * i, b'plp') for i in range(5)) + frame('END', 5, 62500, end(5)))" >"$T/m.frames"
"$P" --text "$text" --merge "$T/m.frames" <"$T/a.pspp" | J >"$T/m.json"
check merge_count bash -c "[ \$(grep -c '\"unknown-998\"' '$T/m.json') -eq 5 ] && [ \$(grep -c '\"END\"' '$T/m.json') -eq 1 ]"
check merge_time_order bash -c "sed 's/.*\"t_us\":\([0-9-]*\),.*/\1/' '$T/m.json' | awk 'NR > 1 && \$1 < p { bad = 1 } { p = \$1 } END { exit bad }'"
labels "$T/m.json" >"$T/m.lab"
check merge_labels_same cmp -s "$T/m.lab" "$T/a.lab"

# A transcript longer than the audio allows: one clear error, nothing written.
synth "$T/ph2" "$T/c.pspp" "$T/c.truth" 3 0 0,0,0
expect_error too_short 1 "utterance 1 .*the transcript needs at least [0-9]+ frames .* but the utterance has [0-9]+ \(wrong transcript" -- "$P" --text "$text Good day and a long tail of words." <"$T/c.pspp"
# PSPP frames out of time order; a truncated stream.
cat "$T/c.pspp" "$T/c.pspp" | PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys; d = sys.stdin.buffer.read(); i = d.rfind(b'AVFR', 0, len(d) // 2); sys.stdout.buffer.write(d[:i] + d[len(d) // 2:])" >"$T/dup.pspp"
expect_error time_order_error 1 "PSPP frame at t_us=[0-9]+ does not follow the previous one" -- "$P" --text "Good day." <"$T/dup.pspp"
head -c 1000 "$T/a.pspp" >"$T/trunc"
expect_error truncated 1 "stdin: byte [0-9]+: truncated frame" -- "$P" --text "$text" <"$T/trunc"
: >"$T/empty"
expect_error empty_input 1 "input ended without END" -- "$P" --text "$text" <"$T/empty"
check empty_no_output test ! -s "$T/out"
"$P" --text "$text Good day and a long tail of words." --skip-failures <"$T/c.pspp" >"$T/skip.out" 2>"$T/err"
rc=$?
J "$T/skip.out" >"$T/skip.json"
check skip_failures bash -c "[ $rc -eq 0 ] && grep -q '^dnn-align: utterance 1 left unlabelled' '$T/err' && ! grep -q LABEL '$T/skip.json' && tail -1 '$T/skip.json' | grep -q END"

# A wide beam keeps the best path; equal priors from a file are the uniform ones.
"$P" --text "$text" --beam 1000 <"$T/a.pspp" >"$T/beam.out"
check wide_beam_same cmp -s "$T/beam.out" "$T/a.out"
for i in $(seq 120); do echo 0.00833; done >"$T/priors"
"$P" --text "$text" --priors "$T/priors" <"$T/a.pspp" >"$T/pri.out"
check equal_priors_file_same cmp -s "$T/pri.out" "$T/a.out"
head -50 "$T/priors" >"$T/priors50"
expect_error priors_count 1 "prior file '.*' has 50 values but the PSPP frames have 120 classes" -- "$P" --text "$text" --priors "$T/priors50" <"$T/a.pspp"
expect_ok priors_mean -- "$P" --text "$text" --priors mean <"$T/a.pspp"

# Flat posteriors (every class 1/120, 24 frames): only the transitions decide. "Good day." is
# g uh d | d ey: 5 phones (15 states), plus three optional silences (ends, between) = 24
# states. By hand: visiting one more state turns a self-loop into a move, log(1 - p) - log(p);
# a silence is 3 more states and costs log(sil-prob) - log(1 - sil-prob) to enter.
#   --self-loop 0.2: +3 ln 4 = +4.16 per silence against ln(.3/.7) = -0.85: all three taken,
#     one frame per state (24 labels of 10 ms, 9 of them sil).
#   --self-loop 0.9: -3 ln 9 = -6.6 per silence: none taken (15 labels, no sil).
#   --self-loop 0.2 --sil-prob 0.001: ln(.001/.999) = -6.9 < -4.16: none taken.
PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
from frames import *; import struct, sys
p = struct.pack('<fI', 0.025, 120) + struct.pack('<120f', *([1 / 120] * 120))
sys.stdout.buffer.write(b''.join(frame('PSPP', i, 5000 + 10000 * i, p) for i in range(24)) + frame('END', 24, 245000, end(24)))" >"$T/flat.pspp"
flat() { "$P" --text "Good day." "$@" <"$T/flat.pspp" | J | labels /dev/stdin; }
flat --self-loop 0.2 >"$T/f1.lab"
check flat_advance_takes_silences bash -c "[ \$(wc -l <'$T/f1.lab') -eq 24 ] && [ \$(grep -c ' sil\$' '$T/f1.lab') -eq 9 ] && ! grep -qv ' 10000 ' '$T/f1.lab'"
check flat_advance_order bash -c "[ \"\$(awk '\$3 == 1 { print \$4 }' '$T/f1.lab' | tr '\n' ' ')\" = 'sil g uh d sil d ey sil ' ]"
flat --self-loop 0.9 >"$T/f2.lab"
check flat_self_loop_skips_silences bash -c "[ \$(wc -l <'$T/f2.lab') -eq 15 ] && ! grep -q ' sil\$' '$T/f2.lab'"
flat --self-loop 0.2 --sil-prob 0.001 >"$T/f3.lab"
check flat_rare_silence_skipped bash -c "[ \$(wc -l <'$T/f3.lab') -eq 15 ] && ! grep -q ' sil\$' '$T/f3.lab'"
