# Known-answer tests for pspp-eval (paper Sec. 6.1.1, Table 2): a hand-made stream whose every
# figure was counted by hand below -- frames inside LABEL spans only, the phone decision by
# the summed state posteriors (not the arg-max class's phone), the state of a whole-phone span
# by its thirds, speech/silence by the silence element < 0.4, utterances apart at END, the
# confusion matrix, the "all" line over several inputs.
. "$(dirname "$0")/lib.sh"
P="$BIN/pspp-eval"
PYTHONPATH="$AVFACE_ROOT/tests/ref" python3 -c "import dnn_sgd; dnn_sgd.init_model('$T/m.model', 1, 2)"

# Utterance 1: LABEL sil [0, 30 ms) whole phone, aa [30, 90 ms) whole phone, iy [90, 120 ms)
# state 2. Each PSPP frame: t_us, {class: posterior} (the rest spread evenly, < 0.01 each),
# silence element, and by hand: the true phone_state, the phone decided, hits.
#   t      truth  arg-max (decided phone)      silence  phone state speech/sil
#   5000   sil_1  sil_1 (sil)                  0.9      hit   hit   hit
#   15000  sil_2  sil_3 (sil)                  0.3      hit   miss  miss (speech)
#   25000  sil_3  aa_1 (aa)                    0.3      miss  miss  miss
#   35000  aa_1   aa_1 (aa)                    0.1      hit   hit   hit
#   45000  aa_1   aa_2 (aa)                    0.4      hit   miss  miss (0.4 is silence)
#   55000  aa_2   aa_2 (aa)                    0.05     hit   hit   hit
#   65000  aa_2   iy_1 .3, aa_1 .25, aa_2 .25 (aa)  0.1 hit   miss  hit
#   75000  aa_3   iy_3 .3, aa_1..3 .2 each (aa)     0.1 hit   miss  hit
#   85000  aa_3   aa_3 (aa)                    0.39     hit   hit   hit
#   95000  iy_2   iy_2 (iy)                    0.1      hit   hit   hit
#   105000 iy_2   iy_1 (iy)                    0.6      hit   miss  miss
#   115000 iy_2   sil_1 (sil)                  0.2      miss  miss  hit
#   125000, -5000: outside every span, not counted
# -> 12 frames, phone 10/12, state 5/12, speech/silence 8/12. (65000 and 75000: an arg-max
# phone decision would miss both.)
# END, then utterance 2 on its own clock: iy [0, 40 ms) whole phone; frames 5000..35000 with
# arg-max iy_1 iy_2 iy_2 iy_3 (its thirds), silence 0.1: 4 frames, all hits. Input a = both
# utterances: 16 frames, 14/16, 9/16, 12/16. Input b = utterance 2 alone: 4, 1, 1, 1.
# All: 20 frames, 18/20, 13/20, 16/20.
PYTHONPATH="$AVFACE_ROOT/tests" python3 - "$T" <<'PY'
import struct, sys
from frames import frame, end
T = sys.argv[1]
ph = ['sil', 'aa', 'ae', 'ah', 'ao', 'aw', 'ay', 'b', 'ch', 'd', 'dh', 'eh', 'er', 'ey', 'f',
      'g', 'hh', 'ih', 'iy', 'jh', 'k', 'l', 'm', 'n', 'ng', 'ow', 'oy', 'p', 'r', 's', 'sh',
      't', 'th', 'uh', 'uw', 'v', 'w', 'y', 'z', 'zh']  # schemas/phones.md
cls = lambda n: ph.index(n[:-2]) * 3 + int(n[-1]) - 1
def pspp(t, spec, sil):
    if isinstance(spec, str):
        spec = {spec: 0.9}
    rest = (1 - sum(spec.values())) / (120 - len(spec))
    p = [rest] * 120
    for n, v in spec.items():
        p[cls(n)] = v
    return frame('PSPP', 0, t, struct.pack('<fI120f', sil, 120, *p))
def label(t, dur, state, name):
    return frame('LABEL', 0, t, struct.pack('<III', dur, state, len(name)) + name.encode())
u1 = label(0, 30000, 0, 'sil') + label(30000, 60000, 0, 'aa') + label(90000, 30000, 2, 'iy')
u1 += pspp(-5000, 'aa_1', 0.1)
for t, spec, sil in [(5000, 'sil_1', 0.9), (15000, 'sil_3', 0.3), (25000, 'aa_1', 0.3),
                     (35000, 'aa_1', 0.1), (45000, 'aa_2', 0.4), (55000, 'aa_2', 0.05),
                     (65000, {'iy_1': .3, 'aa_1': .25, 'aa_2': .25}, 0.1),
                     (75000, {'iy_3': .3, 'aa_1': .2, 'aa_2': .2, 'aa_3': .2}, 0.1),
                     (85000, 'aa_3', 0.39), (95000, 'iy_2', 0.1), (105000, 'iy_1', 0.6),
                     (115000, 'sil_1', 0.2), (125000, 'aa_1', 0.1)]:
    u1 += pspp(t, spec, sil)
u1 += frame(999, 0, 130000, b'opaque') + frame('END', 0, 130000, end(0))
u2 = label(0, 40000, 0, 'iy')
for t, n in [(5000, 'iy_1'), (15000, 'iy_2'), (25000, 'iy_2'), (35000, 'iy_3')]:
    u2 += pspp(t, n, 0.1)
u2 += frame('END', 0, 40000, end(0))
open(T + '/a.frames', 'wb').write(u1 + u2)
open(T + '/b.frames', 'wb').write(u2)
PY
expect_ok help -- "$P" --help
check help_usage grep -q '^Usage: pspp-eval \[options\]' "$T/out"
"$P" --model "$T/m.model" --name hand <"$T/a.frames" >"$T/a.out" 2>"$T/err"
check one_stream_exit_0 test ! -s "$T/err"
check one_stream_figures grep -qx '{"input":"hand","frames":16,"phone_accuracy":0.8750,"state_accuracy":0.5625,"silence_detection":0.7500}' "$T/a.out"
"$P" --model "$T/m.model" "$T/a.frames" "$T/b.frames" >"$T/ab.out"
check two_inputs_three_lines bash -c "[ \$(wc -l <'$T/ab.out') -eq 3 ]"
check input_b_figures grep -qx "{\"input\":\"$T/b.frames\",\"frames\":4,\"phone_accuracy\":1.0000,\"state_accuracy\":1.0000,\"silence_detection\":1.0000}" "$T/ab.out"
check all_figures bash -c "tail -1 '$T/ab.out' | grep -qx '{\"input\":\"all\",\"frames\":20,\"phone_accuracy\":0.9000,\"state_accuracy\":0.6500,\"silence_detection\":0.8000}'"
# Confusion rows: truth sil -> sil 2, aa 1; aa -> aa 6, iy 0; iy -> iy 2 + 4, sil 1.
"$P" --model "$T/m.model" --confusion <"$T/a.frames" >"$T/conf"
cell() { awk -F'\t' -v r="$1" -v c="$2" 'NR == 2 { for (i = 2; i <= NF; i++) col[$i] = i } $1 == r { print $(col[c]) }' "$T/conf"; }
check confusion_header bash -c "sed -n 2p '$T/conf' | grep -q '^truth\\\\decided	sil	aa	ae'"
check confusion_cells bash -c "[ '$(cell sil sil) $(cell sil aa) $(cell aa aa) $(cell aa iy) $(cell iy iy) $(cell iy sil) $(cell aa sil)' = '2 1 6 0 6 1 0' ]"
check confusion_total bash -c "awk -F'\t' 'NR > 2 { for (i = 2; i <= NF; i++) s += \$i } END { exit s != 16 }' '$T/conf'"
PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "from frames import *; import sys; sys.stdout.buffer.write(frame('END', 0, 0, end(0)))" >"$T/end-only"
expect_error no_scored_frames 1 "hand: no PSPP frame inside a LABEL span" -- "$P" --model "$T/m.model" --name hand <"$T/end-only"
expect_error bad_option 2 "unknown option '--bogus'" -- "$P" --bogus
