#!/usr/bin/env bash
# dnn-pspp's silence heads side by side (issue 16; paper Sec. 5.3's c^a: lipregress trusts the
# audio only where the silence element is < 0.4): session 9's shipped head (--silence-head)
# and the heads of HEADS, each a file of --silence-head-weights text (lines starting with '#'
# are comments: the command that rebuilt it; default: every data/silence-head-*.weights), on
# the cathy test split (b0440-b0539, never trained or tuned
# on; scripts/acoustic-conditions: silences found, clear speech called silence, frames inside
# words called silence, lead-in called silence) for the silence targets' conditions, and on
# the GRID clip id2_vcd_swwp2s against its word alignment (word frames kept as speech, silence
# frames and the lead-in called silence; scored as bench.d/acoustic.sh scores it).
# voice-low and voice-high (the test split as another voice, scripts/acoustic-conditions: a
# stranger's stand-in) tell on the cathy data what GRID tells: how many word frames a head
# takes from a voice the model is less sure of.
# {"name":"acoustic-condition",...,"silence_head":NAME} per condition and head and
# {"name":"silence-head-grid",...} per head. CONDITIONS overrides the list; WORK, a work
# directory of scripts/acoustic-conditions to reuse (its reference labels and noises). About
# 3 min a head on an idle core, and a few to build the reference labels.
# Session 10's finding: the 24-feature heads find 1-2.6 points more of the 10 dB babble pauses
# (92.9 / 93.6 %, session 9's 91.0) and 95.2 % of the babble lead-in (93.5), with clear speech
# called silence still 1.3 % in babble and the GRID clip's word frames at 80.8 / 83.7 % (81.4):
# short of the targets, not shipped.
set -euo pipefail
root=${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}
bin=${BIN:-$root/bin}
cd "$root"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export OPENBLAS_NUM_THREADS=1
causal=data/acoustic.model
conds=${CONDITIONS:-clean,babble-10db,babble-5db,babble-20db,fan-10db,street-10db,hum-10db,white-10db,reverb-0.5s,lead-in-room,lead-in-silent,lead-in-babble-10db,lead-in-fan-10db,voice-low,voice-high}
heads=${HEADS:-$(ls data/silence-head-*.weights 2>/dev/null || true)}
grid=../shared/av-real
[ -d "$grid" ] || grid=/work/shared/av-real
have_grid=0
if [ -f "$grid/id2_vcd_swwp2s.mpg" ] && [ -f "$grid/swwp2s.align" ]; then
    "$bin/kinect-grab" --replay "$grid/id2_vcd_swwp2s.mpg" 2>/dev/null | "$bin/plp-extract" --keep-audio >"$tmp/grid.plpa"
    have_grid=1
fi
for h in session9 $heads; do
    opts=(--silence-head)
    name=$h
    if [ "$h" != session9 ]; then
        opts+=(--silence-head-weights "$(grep -v '^#' "$h" | tr -d '\n')")
        name=$(basename "$h" .weights)
    fi
    BIN="$bin" PSPP_OPTS="${opts[*]}" scripts/acoustic-conditions --work "${WORK:-$tmp/conditions}" \
        --models "$causal" --conditions "$conds" |
        NAME=$name python3 -c '
import json, os, sys
for l in sys.stdin:
    d = json.loads(l)
    d.pop("dnn_pspp_options", None)
    d["silence_head"] = os.environ["NAME"]
    print(json.dumps(d, separators=(",", ":")))'
    [ $have_grid = 1 ] || continue
    "$bin/dnn-pspp" --model "$causal" "${opts[@]}" <"$tmp/grid.plpa" | "$bin/framecat" --json |
        python3 scripts/bench.d/grid_silence.py "$grid/swwp2s.align" silence-head-grid silence_head "$name"
done
