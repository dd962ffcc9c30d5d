# avsynth --voice espeak:NAME: an espeak-ng voice speaks the prompts (other voices for the
# database, scripts/build-avdb EXTRA_VOICES); the phones it reports drive the mouth.
. "$(dirname "$0")/lib.sh"
A="$BIN/avsynth"
cd "$AVFACE_ROOT"

expect_error espeak_unknown_voice 1 "unknown espeak-ng voice 'nobody'" -- "$A" -q --out "$T/x" --voice espeak:nobody
expect_ok espeak_run -- "$A" -q --out "$T/e" --voice espeak:en-us --count 1 --seed 4
expect_ok flite_run -- "$A" -q --out "$T/f" --voice slt --count 1 --seed 4
check espeak_recording_voice grep -qx 'voice espeak:en-us' "$T/e/recording.txt"
# the same prompt, another synthesiser: other audio, and phones that are speech (not only sil)
check espeak_other_audio bash -c "! cmp -s '$T/e/audio.wav' '$T/f/audio.wav'"
"$BIN/framecat" --json "$T/e/truth.frames" | grep '"LABEL"' | grep -o '"name":"[a-z]*"' | sort -u >"$T/ph"
check espeak_phones bash -c "[ \$(grep -vc '\"sil\"' '$T/ph') -ge 8 ]"
# the mouth opens during speech (jawOpen well above its rest in some frames)
"$BIN/face2csv" --model-names <"$T/e/truth.frames" >"$T/e.csv"
check espeak_mouth_moves python3 -c "
import csv, sys
r = list(csv.DictReader(open('$T/e.csv')))
j = [float(x['jawOpen']) for x in r]
sys.exit(0 if max(j) > 0.3 and min(j) < 0.1 else 1)"
