# avsynth --cm-seal (lib/actor/viseme.h viseme_seal): the Cohen-Massaro actor's lips sealed
# through /p b m/ (mouthClose = jawOpen, ARKit's closed lips over an open jaw) and the lower
# lip at the teeth through /f v/; the plain actor's are not; the rest of the face unchanged.
. "$(dirname "$0")/lib.sh"
A="$BIN/avsynth"
cd "$AVFACE_ROOT"

expect_error seal_gestural 2 "--cm-seal is for --coart cohen-massaro" -- "$A" --out "$T/x" --coart gestural --cm-seal
check seal_in_help grep -q -- '--cm-seal' <("$A" --help)

# A recorded utterance with a long bilabial and a short labiodental between open vowels.
sox -n -r 16000 -c 1 "$T/u.wav" synth 1.6 sine 220
printf '0.10 0.35 aa\n0.35 0.55 m\n0.55 0.80 aa\n0.80 0.86 f\n0.86 1.30 aa\n' >"$T/u.phones"
for v in plain seal; do
    o=(); [ $v = seal ] && o=(--cm-seal)
    expect_ok "seal_run_$v" -- "$A" -q --out "$T/$v" --audio "$T/u.wav" --phones "$T/u.phones" --seed 3 "${o[@]}"
    "$BIN/face2csv" --model-names <"$T/$v/truth.frames" >"$T/$v.csv"
done
check seal_recording_key grep -qx 'cm_seal 1' "$T/seal/recording.txt"
check plain_recording_key bash -c "! grep -q cm_seal '$T/plain/recording.txt'"
# mean jawOpen, mouthClose, mouthRollLower over the middle of each segment, both actors
python3 - "$T/plain.csv" "$T/seal.csv" >"$T/seal.txt" <<'PY'
import csv, sys
def rows(p):
    r = list(csv.DictReader(open(p)))
    return r
def mean(r, a, b, k):
    v = [float(x[k]) for x in r if a <= float(x["t"]) < b]
    return sum(v) / len(v)
P, S = rows(sys.argv[1]), rows(sys.argv[2])
for name, r in (("plain", P), ("seal", S)):
    print(name, "m", "%.4f %.4f" % (mean(r, 0.40, 0.50, "jawOpen"), mean(r, 0.40, 0.50, "mouthClose")),
          "f", "%.4f" % mean(r, 0.82, 0.84, "mouthRollLower"))
# outside the contacts and their 40 ms ramps the mouth is the same
same = all(abs(float(p[k]) - float(s[k])) < 1e-6 for p, s in zip(P, S)
           if 0.15 <= float(p["t"]) < 0.30 for k in p)
print("vowel_same", int(same), "eyes_same", int(all(p["eyeBlink_L"] == s["eyeBlink_L"] for p, s in zip(P, S))))
PY
# sealed: mouthClose within 1 % of jawOpen through /m/; plain: the lips apart (under half)
# (each: the one line of that actor must be there and hold)
row() { awk -v who="$1" '$1 == who { n++; ok = ('"$2"') } END { exit !(n == 1 && ok) }' "$T/seal.txt"; }
check seal_bilabial_sealed row seal '$3 > 0.05 && ($3 - $4) < 0.01 * $3'
check plain_bilabial_open row plain '$3 > 0.05 && $4 < 0.5 * $3'
# articulation is 0.85..1.15: the lower lip rolled >= 0.35 x 0.85 through the short /f/ (a
# floor: /f/'s strong dominance mostly gets there alone, so it never rolls less than plain)
check seal_labiodental row seal '$6 >= 0.297'
plain_f=$(awk '$1 == "plain" { print $6 }' "$T/seal.txt")
check seal_labiodental_floor row seal "\$6 >= ${plain_f:-9}"

check seal_vowel_unchanged grep -q 'vowel_same 1 eyes_same 1' "$T/seal.txt"
