# Accuracy floors of the committed acoustic models on real held-out speech, inside the suite:
# six utterances of cathy's test split (arctic_b0440..b0445, never trained on; data/README.md),
# labelled by forced alignment (bin/dnn-align on the two-sided model's posteriors, the
# transcript through flite's front end) -- the reference bench.d/acoustic.sh uses for the
# whole split. That reference is itself a model's alignment: for the two-sided model the
# figure is partly circular (its own alignment), for the causal model it is not.
# Measured when the floors were set (models of HEAD 9a2c100): causal 69.0 % phone, 95.9 %
# speech/silence; two-sided 75.5 %, 96.9 % over 1899 frames. Floors about 5 points below.
. "$(dirname "$0")/lib.sh"
cathy=$(shared_path speech/cathy) || { skip cathy_floors "no $cathy (the shared data directory, \$AVFACE_SHARED)"; exit 0; }
two=$AVFACE_ROOT/data/acoustic-two-sided.model
if [ ! -f "$two" ]; then fail cathy_floors "no committed model $two"; exit 0; fi
for u in 440 441 442 443 444 445; do
    id=arctic_b0$u
    "$BIN/wav2frames" "$cathy/$id.flac" | "$BIN/plp-extract" >"$T/u.plp"
    "$BIN/dnn-pspp" --model "$two" <"$T/u.plp" >"$T/u.two"
    "$BIN/dnn-align" --transcripts "$cathy" --utt $id --phones --merge "$T/u.plp" <"$T/u.two" \
        >>"$T/test.frames" 2>>"$T/align.err" || echo "$id" >>"$T/failed"
done
check six_utterances_aligned test ! -e "$T/failed"
floor() { # model phone-floor silence-floor
    local model=$AVFACE_ROOT/data/$1 name=cathy_${1%.model}
    if [ ! -f "$model" ]; then fail "$name" "no committed model $model"; return; fi
    "$BIN/dnn-pspp" --model "$model" <"$T/test.frames" | "$BIN/pspp-eval" --model "$model" \
        --name "$name" >"$T/e" 2>"$T/err"
    echo "  $(cat "$T/e")"
    check "${name}_phone_accuracy_at_least_$2" python3 -c "
import json, sys; r = json.load(open('$T/e'))
sys.exit(not (r['frames'] > 1500 and r['phone_accuracy'] >= $2 and r['silence_detection'] >= $3))"
}
floor acoustic.model 0.64 0.92
floor acoustic-two-sided.model 0.70 0.92
