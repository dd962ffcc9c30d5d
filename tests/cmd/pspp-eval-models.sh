# Accuracy floors of the committed acoustic models (data/acoustic.model, causal, and
# data/acoustic-two-sided.model) on held-out speech inside the suite, so a retrained model
# that got worse fails CI: the ARCTIC prompts b0440..b0449 (never trained on; data/README.md)
# spoken by two voices no model heard -- flite awb and espeak-ng en-us+f3 -- labelled by the
# synthesiser itself (not by a model), through plp-extract | dnn-pspp | pspp-eval.
# Measured when the floors were set (models of b46491d): causal awb 62.9 %, en-us+f3 78.3 %;
# two-sided 65.2 %, 83.8 %; speech/silence 95.4 .. 98.1 %. Floors: about 5 points below.
. "$(dirname "$0")/lib.sh"
prompts=$(shared_path speech/cmuarctic.data) || { skip model_accuracy_floors "no $prompts (the shared data directory, \$AVFACE_SHARED)"; exit 0; }
awk '/^\( arctic_b044[0-9] /' "$prompts" >"$T/p.data"
check ten_held_out_prompts bash -c "[ \$(wc -l <'$T/p.data') -eq 10 ]"
for voice in "flite awb" "espeak en-us+f3"; do
    set -- $voice
    "$BIN/tts-label" --engine "$1" --voice "$2" "$T/p.data" 2>"$T/err" | "$BIN/plp-extract" >"$T/$2.plp"
done
# model, voice, phone floor, silence floor
floor() {
    local model=$AVFACE_ROOT/data/$1 voice=$2 pf=$3 sf=$4 name=${1%.model}_$2
    if [ ! -f "$model" ]; then fail "$name" "no committed model $model"; return; fi
    "$BIN/dnn-pspp" --model "$model" <"$T/$voice.plp" | "$BIN/pspp-eval" --model "$model" --name "$name" >"$T/e" 2>"$T/err"
    echo "  $(cat "$T/e")"
    check "${name}_phone_accuracy_at_least_$pf" python3 -c "
import json, sys; r = json.load(open('$T/e')); sys.exit(not (r['frames'] > 2500 and r['phone_accuracy'] >= $pf and r['silence_detection'] >= $sf))"
}
floor acoustic.model awb 0.58 0.93
floor acoustic.model en-us+f3 0.73 0.93
floor acoustic-two-sided.model awb 0.60 0.93
floor acoustic-two-sided.model en-us+f3 0.78 0.93
