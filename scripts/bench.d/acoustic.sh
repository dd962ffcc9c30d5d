# Acoustic model (paper Sec. 4.1, 6.1.1 Table 2): frame phone accuracy of the causal default
# model and the two-sided comparison model on speech never trained on (flite awb and espeak-ng
# en-us+f3 are held-out voices; every set uses the held-out prompts b0440-b0539; kal16 is a
# training voice on those unseen prompts), clean and at 10 dB SNR white noise; dnn-pspp time
# per 10 ms frame on one core for the default model and, in the same run, for a random network
# of the paper's size (143 -> 7 x 2048 -> 9304); training frames/s of dnn-train.
# Prints {"name":"acoustic-accuracy",...} per test set, {"name":"dnn-pspp-speed",...} and
# {"name":"dnn-train-speed",...}; the GRID line also scores the lead-in before the first word
# (the stream's first half second: the room alone).
set -euo pipefail
root=${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}
bin=${BIN:-$root/bin}
cd "$root"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export OPENBLAS_NUM_THREADS=1
pin=()
command -v taskset >/dev/null && pin=(taskset -c 0)
causal=data/acoustic.model
two=data/acoustic-two-sided.model

WORK="$tmp" STAGE=testdata scripts/train-acoustic >/dev/null 2>&1

acc() { # model file set -> phone accuracy, silence detection
    "$bin/dnn-pspp" --model "$1" <"$2" | "$bin/pspp-eval" --model "$1" |
        python3 -c 'import json,sys; d=json.loads(sys.stdin.readline()); print(d["phone_accuracy"], d["silence_detection"], d["frames"])'
}
for set in awb es-en-us+f3 kal16; do
    for cond in clean 10db; do
        f="$tmp/test-$set-$cond.frames"
        read -r a s n < <(acc "$causal" "$f")
        line="{\"name\":\"acoustic-accuracy\",\"voice\":\"${set#es-}\",\"held_out_voice\":$([ "$set" = kal16 ] && echo false || echo true),\"condition\":\"$cond\",\"frames\":$n,\"causal_phone_accuracy\":$a,\"causal_silence_detection\":$s"
        if [ -f "$two" ]; then
            read -r a2 s2 _ < <(acc "$two" "$f")
            line="$line,\"two_sided_phone_accuracy\":$a2,\"two_sided_silence_detection\":$s2"
        fi
        echo "$line}"
    done
done

# Real voices never heard (no labels needed): the cathy test split (b0440-b0539, read speech,
# silence trimmed, so mostly speech) should come out as speech (silence element < 0.4), and
# 3 s of faint room noise (white, -60 dBFS) as silence.
cathy=../shared/speech/cathy
[ -d "$cathy" ] || cathy=/work/shared/speech/cathy
if [ -d "$cathy" ]; then
    for u in $(seq 440 539); do "$bin/wav2frames" "$cathy/arctic_b0$u.flac"; done >"$tmp/cathy.audio"
    sox -R -n -r 16000 -c 1 "$tmp/quiet.wav" synth 3 whitenoise vol 0.001 # -R: the same noise every run
    "$bin/wav2frames" "$tmp/quiet.wav" >"$tmp/quiet.audio"
    speechfrac() { "$bin/plp-extract" <"$1" | "$bin/dnn-pspp" --model "$2" | "$bin/framecat" --json |
        python3 -c 'import json,sys; v=[json.loads(l)["silence"] < 0.4 for l in sys.stdin if "\"PSPP\"" in l]; print(round(sum(v)/len(v),4), len(v))'; }
    read -r sc nc < <(speechfrac "$tmp/cathy.audio" "$causal")
    read -r sq nq < <(speechfrac "$tmp/quiet.audio" "$causal")
    # Frame phone accuracy on the cathy test split against labels from forced alignment
    # (bin/dnn-align on the two-sided model's posteriors of the clean speech, transcripts
    # through flite's front end): indicative only, the reference is itself a model's
    # alignment, not hand labels. Clean, and with white noise at 10 dB SNR per utterance
    # (bin/speech-augment; the labels of the clean speech).
    for u in $(seq 440 539); do
        id=arctic_b0$u
        "$bin/wav2frames" "$cathy/$id.flac" >"$tmp/u.audio"
        "$bin/plp-extract" <"$tmp/u.audio" >"$tmp/u.plp"
        "$bin/speech-augment" --noise-snr 10 --seed 7 <"$tmp/u.audio" | "$bin/plp-extract" >"$tmp/u10.plp"
        "$bin/dnn-pspp" --model "$two" <"$tmp/u.plp" >"$tmp/u.two"
        "$bin/dnn-align" --transcripts "$cathy" --utt $id --phones --skip-failures \
            --merge "$tmp/u.plp" <"$tmp/u.two" 2>/dev/null >>"$tmp/cathy-test.frames"
        "$bin/dnn-align" --transcripts "$cathy" --utt $id --phones --skip-failures \
            --merge "$tmp/u10.plp" <"$tmp/u.two" 2>/dev/null >>"$tmp/cathy-test-10db.frames"
    done
    pacc() { "$bin/dnn-pspp" --model "$1" <"$2" | "$bin/pspp-eval" --model "$1" |
        python3 -c 'import json,sys; d=json.loads(sys.stdin.readline()); print(d["phone_accuracy"], d["silence_detection"], d["frames"])'; }
    for cond in clean 10db; do
        f=$tmp/cathy-test.frames
        [ $cond = 10db ] && f=$tmp/cathy-test-10db.frames
        read -r a s n < <(pacc "$causal" "$f")
        read -r a2 s2 _ < <(pacc "$two" "$f")
        echo "{\"name\":\"acoustic-accuracy\",\"voice\":\"cathy\",\"held_out_voice\":false,\"condition\":\"$cond\",\"set\":\"test split b0440-b0539, labels by dnn-align on the two-sided model\",\"frames\":$n,\"causal_phone_accuracy\":$a,\"causal_silence_detection\":$s,\"two_sided_phone_accuracy\":$a2,\"two_sided_silence_detection\":$s2}"
    done
    echo "{\"name\":\"acoustic-real-voice\",\"set\":\"cathy b0440-b0539\",\"frames\":$nc,\"causal_speech_fraction\":$sc,\"quiet_noise_frames\":$nq,\"causal_quiet_noise_silence_fraction\":$(python3 -c "print(round(1-$sq,4))")}"
fi

# A real voice never heard, with an independent reference: the GRID clip's speech (MP2 at 44.1
# kHz through kinect-grab) against its word alignment, per PSPP frame: silence-labelled frames
# with silence >= 0.4, word frames below it.
grid=../shared/av-real
[ -d "$grid" ] || grid=/work/shared/av-real
if [ -f "$grid/id2_vcd_swwp2s.mpg" ] && [ -f "$grid/swwp2s.align" ]; then
    "$bin/kinect-grab" --replay "$grid/id2_vcd_swwp2s.mpg" 2>/dev/null >"$tmp/grid.frames"
    # The plain posterior, dnn-pspp --silence-score (issue 16: the calibrated silence) and
    # --silence-head (issue 16: the trained silence head).
    for score in "" --silence-score --silence-head; do
        keep=()
        [ -n "$score" ] && keep=(--keep-audio)
        "$bin/plp-extract" "${keep[@]}" <"$tmp/grid.frames" |
            "$bin/dnn-pspp" --model "$causal" $score | "$bin/framecat" --json |
            python3 scripts/bench.d/grid_silence.py "$grid/swwp2s.align" acoustic-real-voice silence "${score:-posterior}"
    done
fi

# Per listening condition on the cathy test split (scripts/acoustic-conditions: noise types x
# SNR, reverb, sample rates, level, clipping, telephone band, MP3, a lead-in of room noise
# before the first word), both models: {"name":"acoustic-condition",...} per condition and
# model. About 30 conditions x 2 models, several minutes.
BIN="$bin" scripts/acoustic-conditions --work "$tmp/conditions" --models "$causal,$two"
# The same with dnn-pspp --silence-score (lib/dnn/silence.h; the lines carry
# "dnn_pspp_options":"--silence-score"), causal model, for the silence targets' conditions.
BIN="$bin" PSPP_OPTS=--silence-score scripts/acoustic-conditions --work "$tmp/conditions" \
    --models "$causal" --conditions clean,babble-10db,babble-5db,babble-20db,fan-10db,street-10db,hum-10db,white-10db,lead-in-room,lead-in-silent,lead-in-babble-10db,lead-in-fan-10db
# And with dnn-pspp --silence-head (the silence head of scripts/acoustic-silence-head; lines
# carry "dnn_pspp_options":"--silence-head"), the same conditions and reverb.
BIN="$bin" PSPP_OPTS=--silence-head scripts/acoustic-conditions --work "$tmp/conditions" \
    --models "$causal" --conditions clean,babble-10db,babble-5db,babble-20db,fan-10db,street-10db,hum-10db,white-10db,lead-in-room,lead-in-silent,lead-in-babble-10db,lead-in-fan-10db,reverb-0.5s

# dnn-pspp --posterior-smooth 0.25 (issue 16: the causal one-pole average of the posteriors,
# chosen on the dev set), causal model, phone accuracy per condition ("dnn_pspp_options").
BIN="$bin" PSPP_OPTS="--posterior-smooth 0.25" scripts/acoustic-conditions --work "$tmp/conditions" \
    --models "$causal" --conditions clean,babble-10db,fan-10db,street-10db,hum-10db,white-10db,reverb-0.5s,rate-8000,telephone

# ACOUSTIC_ENSEMBLE=A,B (issue 16, session 17; the members are not shipped: train them with
# scripts/train-acoustic STAGE=wide): the shipped causal model averaged with them (dnn-pspp
# --ensemble; lines carry "dnn_pspp_options":"--ensemble ..."), the phone-accuracy conditions
# and the lead-in, and its forward pass per frame ({"name":"dnn-pspp-ensemble-speed",...}).
if [ -n "${ACOUSTIC_ENSEMBLE:-}" ]; then
    BIN="$bin" PSPP_OPTS="--ensemble $ACOUSTIC_ENSEMBLE" scripts/acoustic-conditions --work "$tmp/conditions" \
        --models "$causal" --conditions clean,babble-10db,fan-10db,street-10db,lead-in-room
    "${pin[@]}" "$bin/dnn-pspp" --model "$causal" --ensemble "$ACOUSTIC_ENSEMBLE" --stats \
        <"$tmp/test-awb-clean.frames" 2>"$tmp/ens-stats" >/dev/null
    printf '{"name":"dnn-pspp-ensemble-speed","members":%d,"ms_per_frame":%s}\n' \
        $(($(tr -cd , <<<"$ACOUSTIC_ENSEMBLE" | wc -c) + 2)) \
        "$(sed -n 's/.* \([0-9.]*\) ms per frame.*/\1/p' "$tmp/ens-stats")"
fi

# Speed: forward pass per frame inside dnn-pspp (--stats), and wall time per frame of the
# whole program on a held-out set (frame decoding and encoding included).
f="$tmp/test-awb-clean.frames"
t0=$(date +%s.%N)
"${pin[@]}" "$bin/dnn-pspp" --model "$causal" --stats <"$f" 2>"$tmp/stats" >/dev/null
t1=$(date +%s.%N)
ms=$(sed -n 's/.* \([0-9.]*\) ms per frame.*/\1/p' "$tmp/stats")
n=$(sed -n 's/^dnn-pspp: \([0-9]*\) frames.*/\1/p' "$tmp/stats")
# --silence-score's own cost: the whole program on the cathy test audio with and without it.
if [ -f "$tmp/cathy.audio" ]; then
    "$bin/plp-extract" <"$tmp/cathy.audio" >"$tmp/cathy.plp"
    "$bin/plp-extract" --keep-audio <"$tmp/cathy.audio" >"$tmp/cathy.plpa"
    s0=$(date +%s.%N); "${pin[@]}" "$bin/dnn-pspp" --model "$causal" <"$tmp/cathy.plp" >/dev/null; s1=$(date +%s.%N)
    "${pin[@]}" "$bin/dnn-pspp" --model "$causal" --silence-score <"$tmp/cathy.plpa" >/dev/null; s2=$(date +%s.%N)
    "${pin[@]}" "$bin/dnn-pspp" --model "$causal" --silence-head <"$tmp/cathy.plpa" >/dev/null; s3=$(date +%s.%N)
    nf=$("$bin/framecat" --count "$tmp/cathy.plp" | awk '$1 == "PLP" { print $2 }')
    python3 -c "
import json
a, b, c, d, n = float('$s0'), float('$s1'), float('$s2'), float('$s3'), int('$nf')
print(json.dumps({'name': 'dnn-pspp-silence-score-speed', 'frames': n,
    'program_ms_per_frame': round(1e3 * (b - a) / n, 4),
    'program_ms_per_frame_silence_score': round(1e3 * (c - b) / n, 4),
    'program_ms_per_frame_silence_head': round(1e3 * (d - c) / n, 4)}, separators=(',', ':')))"
fi
# The paper-size network on the first 300 PLP frames (about 4 s at 15 ms per frame).
python3 - "$f" "$tmp/head.frames" <<'EOF'
import struct, sys
src, dst = sys.argv[1:3]
data = open(src, 'rb').read()
out, off, plp = bytearray(), 0, 0
while off + 32 <= len(data) and plp < 300:
    ftype, length = struct.unpack_from('<H', data, off + 6)[0], struct.unpack_from('<I', data, off + 8)[0]
    out += data[off:off + 32 + length]
    plp += ftype == 2
    off += 32 + length
open(dst, 'wb').write(out)
EOF
"${pin[@]}" "$bin/dnn-pspp" --random-net 2048x7,9304 --stats <"$tmp/head.frames" 2>"$tmp/stats2" >/dev/null
ms2=$(sed -n 's/.* \([0-9.]*\) ms per frame.*/\1/p' "$tmp/stats2")
layers=$(sed -n 's/.*network \([0-9-]*\)).*/\1/p' "$tmp/stats")
python3 -c "
import json, sys
ms, ms2, n, wall = float('$ms'), float('$ms2'), int('$n'), float('$t1') - float('$t0')
print(json.dumps({'name': 'dnn-pspp-speed', 'network': '$layers', 'ms_per_frame': round(ms, 4),
    'program_ms_per_frame': round(1e3 * wall / n, 4), 'frames': n,
    'paper_size_network': '143-7x2048-9304', 'paper_size_ms_per_frame': round(ms2, 3),
    'speedup_vs_paper_size': round(ms2 / ms, 1),
    'cpu': '${pin[*]:-unpinned}', 'threads': 1}, separators=(',', ':')))"

# Training speed: one sweep of the default network over the kal16 and awb test sets.
"$bin/dnn-train" --epochs 1 --val-frac 0.05 -o "$tmp/speed.model" "$tmp/test-kal16-clean.frames" \
    "$tmp/test-awb-clean.frames" 2>"$tmp/train.err"
fps=$(sed -n 's/.*training \([0-9]*\) frames\/s.*/\1/p' "$tmp/train.err")
echo "{\"name\":\"dnn-train-speed\",\"network\":\"$layers\",\"batch\":256,\"frames_per_s\":$fps,\"threads\":1}"
