# Program tests for tts-label: both engines, label coverage, augmentation, determinism, errors.
. "$(dirname "$0")/lib.sh"
P="$BIN/tts-label"

printf '( t1 "Hello world, this is a test." )\n\n( t2 "The quick brown fox jumps over the lazy dog." )\n' >"$T/p.data"
printf 'Judge the pleasure of measure.\nWho are you, boy?\n' >"$T/p.txt"

expect_ok help -- "$P" --help
check help_usage grep -q '^Usage: tts-label' "$T/out"
expect_error bad_option 2 "unknown option '--frobnicate'" -- "$P" --frobnicate "$T/p.data"
expect_error needs_value 2 "option '--speed' needs a value" -- "$P" --speed
expect_error bad_engine 2 "--engine wants flite or espeak, got 'festival'" -- "$P" --engine festival "$T/p.data"
expect_error speed_range 2 "--speed 9 is out of range" -- "$P" --speed 9 "$T/p.data"
expect_error unknown_flite_voice 1 "unknown flite voice 'bogus'" -- "$P" --voice bogus "$T/p.data"
expect_error unknown_espeak_voice 1 "unknown espeak-ng voice 'xx-bogus'" -- "$P" --engine espeak --voice xx-bogus "$T/p.data"
expect_error missing_prompts 1 "cannot open prompts '/nonexistent'" -- "$P" /nonexistent
expect_error plain_text_without_flag 1 "p.txt:1: want a festival prompt .*--text-lines" -- "$P" "$T/p.txt"
: >"$T/empty"
expect_error no_prompts 1 "no prompts in" -- "$P" "$T/empty"

# cover.py JSON: labels tile [0, end of audio) exactly, frames are in time order, AUDIO is one
# contiguous 16 kHz clock, END sits at the end; prints "<samples> <labels> <non-sil labels>
# <speech/silence power ratio in dB>".
cat >"$T/cover.py" <<'PY'
import json, math, sys
t_prev, t_lab, t_aud, n = -1, 0, 0, 0
labels, samples, end = [], [], None
for line in open(sys.argv[1]):
    f = json.loads(line)
    assert f['t_us'] >= t_prev, 'out of time order at seq %d' % f['seq']
    t_prev = f['t_us']
    if f['type'] == 'LABEL':
        assert f['t_us'] == t_lab, 'label at %d, want %d (gap or overlap)' % (f['t_us'], t_lab)
        assert f['duration_us'] > 0 and f['state'] == 0
        t_lab += f['duration_us']
        labels.append((f['t_us'], t_lab, f['name']))
    elif f['type'] == 'AUDIO':
        assert f['sample_rate'] == 16000
        assert f['t_us'] == n * 125 // 2, 'audio clock broken at seq %d' % f['seq']
        n += f['n_samples']
        samples += f['samples']
    elif f['type'] == 'END':
        end = f['t_us']
assert end == n * 125 // 2 == t_lab, 'labels end %d, audio %d, END %s' % (t_lab, n * 125 // 2, end)
def power(names):
    e, m = 0.0, 0
    for s, t, nm in labels:
        if (nm == 'sil') == (names == 'sil'):
            a, b = s * 2 // 125, t * 2 // 125
            e += sum(x * x for x in samples[a:b]); m += b - a
    return e / max(m, 1)
speech, sil = power('speech'), power('sil')
ratio = 10 * math.log10(speech / sil) if sil > 0 else 99
print(n, len(labels), sum(1 for l in labels if l[2] != 'sil'), '%.1f' % ratio)
PY
covers() { # NAME FRAMES -> $T/NAME.cov
    "$BIN/framecat" --json "$2" >"$T/$1.json" && python3 "$T/cover.py" "$T/$1.json" >"$T/$1.cov" 2>"$T/$1.coverr"
    check "$1_labels_cover_audio" test $? -eq 0 -a -s "$T/$1.cov"
    echo "  $1: samples labels non-sil speech/sil-dB: $(cat "$T/$1.cov") $(cat "$T/$1.coverr")"
    check "$1_valid_stream" "$BIN/framecat" --validate "$2"
}
nonsil() { awk '{ exit !($3 >= 10) }' "$T/$1.cov"; }
speechy() { awk '{ exit !($4 >= 20) }' "$T/$1.cov"; } # speech labels 20 dB above sil ones

"$P" "$T/p.data" >"$T/fl.frames" 2>"$T/err"
check flite_exit_0 test $? -eq 0
covers flite "$T/fl.frames"
check flite_non_sil_labels nonsil flite
check flite_labels_align_with_energy speechy flite
"$BIN/framecat" --count "$T/fl.frames" >"$T/fl.count"
check flite_one_end grep -qx 'END 1' "$T/fl.count"

"$P" --engine espeak --voice en-us "$T/p.data" >"$T/es.frames" 2>"$T/err"
check espeak_exit_0 test $? -eq 0
covers espeak "$T/es.frames"
check espeak_non_sil_labels nonsil espeak
check espeak_labels_align_with_energy speechy espeak
"$P" --engine espeak --voice en-gb-scotland+f2 --text-lines - <"$T/p.txt" >"$T/es2.frames" 2>"$T/err"
check espeak_variant_text_lines_stdin test $? -eq 0
covers espeak_variant "$T/es2.frames"
check espeak_variant_non_sil nonsil espeak_variant
# A language name with a variant (en-gb+f5: what the espeak-ng command accepts; the library
# needs the language's voice file, gmw/en, to take the variant): speech, and unlike en-gb's own
"$P" --engine espeak --voice en-gb+f5 --text-lines - <"$T/p.txt" >"$T/es3.frames" 2>"$T/err"
check espeak_language_variant_exit_0 test $? -eq 0
covers espeak_language_variant "$T/es3.frames"
check espeak_language_variant_non_sil nonsil espeak_language_variant
"$P" --engine espeak --voice en-gb --text-lines - <"$T/p.txt" >"$T/es4.frames" 2>"$T/err"
check espeak_language_variant_is_another_voice bash -c "test -s '$T/es4.frames' && ! cmp -s '$T/es3.frames' '$T/es4.frames'"
"$P" --engine espeak --voice en-gb+nosuchvariant --text-lines - <"$T/p.txt" >"$T/es5.frames" 2>"$T/err"
check espeak_unknown_variant_refused test $? -ne 0
check espeak_unknown_variant_one_line bash -c "test \$(wc -l <'$T/err') -eq 1 && grep -q \"unknown espeak-ng voice variant 'nosuchvariant' in 'en-gb+nosuchvariant'\" '$T/err'"
grep -o '"name":"[a-z]*"' "$T/espeak_variant.json" | sort -u | tr '\n' ' ' >"$T/names"
check espeak_jh_zh_mapped bash -c "grep -q '\"jh\"' '$T/names' && grep -q '\"zh\"' '$T/names' && grep -q '\"oy\"' '$T/names'"

# The gap: two prompts = first + gap + second, to the sample.
printf '( a "Hello world, this is a test." )\n' >"$T/a.data"
printf '( b "The quick brown fox jumps over the lazy dog." )\n' >"$T/b.data"
na=$("$P" "$T/a.data" | "$BIN/framecat" --json | python3 "$T/cover.py" /dev/stdin | cut -d' ' -f1)
nb=$("$P" "$T/b.data" | "$BIN/framecat" --json | python3 "$T/cover.py" /dev/stdin | cut -d' ' -f1)
nab=$("$P" --gap 0.5 "$T/p.data" | "$BIN/framecat" --json | python3 "$T/cover.py" /dev/stdin | cut -d' ' -f1)
check gap_adds_silence test "$nab" -eq $((na + nb + 8000))
nac=$("$P" --chunk 777 "$T/a.data" | "$BIN/framecat" --json | python3 "$T/cover.py" /dev/stdin | cut -d' ' -f1)
check chunk_same_length test "$nac" -eq "$na"

# --speed scales the duration by 1/F and the labels with it.
"$P" --speed 1.25 "$T/a.data" >"$T/fast.frames"
covers speed "$T/fast.frames"
ns=$(cut -d' ' -f1 "$T/speed.cov")
check speed_duration_scaled awk -v a="$na" -v s="$ns" 'BEGIN { r = a / s; exit !(r > 1.245 && r < 1.255) }'

# Every augmentation at once still gives a valid, exactly labelled stream.
"$P" --engine espeak --speed 0.9 --pitch 2 --vtlp 1.1 --reverb --rt60 0.3 --noise-snr 20 --noise-color pink --gain -3 "$T/p.data" >"$T/aug.frames" 2>"$T/err"
check all_augment_exit_0 test $? -eq 0
covers augmented "$T/aug.frames"

# Deterministic for a seed; another seed differs.
"$P" --augment-random --seed 5 "$T/p.data" >"$T/r5a.frames"
"$P" --augment-random --seed 5 "$T/p.data" >"$T/r5b.frames"
"$P" --augment-random --seed 6 "$T/p.data" >"$T/r6.frames"
check seed_deterministic bash -c "test -s '$T/r5a.frames' && cmp -s '$T/r5a.frames' '$T/r5b.frames'"
check seed_changes_output bash -c "! cmp -s '$T/r5a.frames' '$T/r6.frames'"
covers random "$T/r5a.frames"
"$P" --engine espeak --augment-random --seed 5 "$T/p.data" >"$T/e5a.frames"
"$P" --engine espeak --augment-random --seed 5 "$T/p.data" >"$T/e5b.frames"
check espeak_seed_deterministic bash -c "test -s '$T/e5a.frames' && cmp -s '$T/e5a.frames' '$T/e5b.frames'"

# Downstream closing the pipe is not an error.
for i in 1 2 3 4 5 6 7 8; do cat "$T/p.data"; done >"$T/long.data"
( "$P" "$T/long.data"; echo $? >"$T/rc" ) | head -c 100 >/dev/null
check epipe_quiet_exit_0 grep -qx 0 "$T/rc"
