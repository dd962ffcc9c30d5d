#!/usr/bin/env bash
# --v-trust-mix for colour-only fusion now that the colour front has refined lips and a c^v
# trained on the measured occlusion label (issue 9; session 14), decided on the n15- takes of
# scripts/make-take, rendered after this rule was committed.
#
# Why: session 10 (bench.d/fusion-camtrust.sh) gave colour-only FITs --v-trust's plain factor
# (Eq. 1's beta x min(1, S / O)) instead of RGB-D's mix (beta x (c^v + (1 - c^v) f)) because
# the colour fit's c^v said little about it (clear c^v 0.55-0.62 then). Since d7140ce the
# colour front is facemark --refine-lips with a c^v trained on the measured label (clear
# c^v 0.77 on the n14- takes, better calibrated: Brier 0.228 -> 0.204). On the spent n13-
# takes with that front (a tuning look, not a decision; build/fusion13/takes), pooled colour
# fused mouth Avd: --tuned --no-depth 0.2059 cm, the same with the mix (the candidate) 0.2036
# (lower on four of six takes, at most +0.0004 on the others), --tuned (mix and lambda_z 1)
# 0.2072; on the tune take 0.1508 -> 0.1506.
# HYPOTHESIS: with the refined-lips colour front, the mix with lambda_z 0 beats --tuned
# --no-depth's plain factor.
# Candidate: lipregress -K 40 --average 40 --smooth 20 --v-trust 5000 --v-trust-mix
# --v-z-weight 0 (--tuned --no-depth with the mix). Base: lipregress --tuned --no-depth.
# Fronts: colour-only from each take's H.264 clip, `kinect-grab --replay take.mp4 --fov |
# facemark --refine-lips | mlfit --no-depth --drop-input | plp-extract | dnn-pspp` (today's
# colour front, scripts/demo --colour-only); each variant | compose | aveval against the truth.
# THE RULE (fixed before the n15- takes existed): the mix becomes --tuned --no-depth's choice
# only if, on the six n15- takes (n15-nycm n15-029m n15-wmdf n15-acathy n15-gcathy n15b-acathy),
#   1. pooled (frame-weighted) all-frames fused mouth Avd is lower with the candidate;
#   2. the candidate's pooled clear-frame fused Avd is no higher than visual-only's
#      (lipregress --visual-only --tuned; the issue-9 target);
#   3. no take's all-frames fused Avd is more than 0.01 cm higher with the candidate.
# (session 10's rule for the same choice, the other way.) Reported either way, and the first
# held-out measure of the colour front adopted on the n14- takes: per segment (all, clear,
# occluded, silent) visual-only, audio-only, naive blending and both fused variants, colour;
# and the RGB-D pipeline (facemark --refine-lips | mlfit, lipregress --tuned) on the same takes.
# RESULT (2026-12-17 16:35, the programs of 745ec5b from an exported tree; 2750 frames): ADOPTED
# (--tuned --no-depth keeps --v-trust-mix since the next commit). Colour fused all frames
# 0.1800 -> 0.1781 cm (per take -0.0072 ... +0.0079), clear 0.1748 -> 0.1726 vs visual-only
# 0.1927, occluded 0.2144 -> 0.2147 (visual-only 0.2809: ratio 0.76), Cor 0.719 -> 0.736. The
# colour front (chosen on n14-) measured here for the first time: visual-only 0.2042 / 0.690
# (clear 0.1927 / 0.745), audio-only 0.2232 / 0.513, blending 0.1911. RGB-D (not decided):
# fused 0.1413 / 0.850 (clear 0.1332 vs visual-only 0.1434; occluded 0.1952 vs 0.2431: 0.80),
# visual-only 0.1564, audio-only 0.2233 / 0.511, blending 0.1653.
# Lines: colour-mix15-take (take, camera, variant: all-frames Avd / Cor), colour-mix15
# (camera, variant: pooled per segment, the occluded ratio to visual-only), colour-mix15-decision.
# Environment: TAKES (default the six n15- takes; the decision line only for that set),
# MIX15_WORK (build/bench/mix15), BIN, TAKE_BIN. Needs the MediaPipe models and
# build/avdb/default.avdb (`make avdb`). About 3 minutes a take after the takes exist.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
. scripts/bench.d/needs.bash
needs_models colour-mix15 || exit 0
needs_avdb colour-mix15 || exit 0
W=${MIX15_WORK:-build/bench/mix15}
mkdir -p "$W"
deciding="n15-nycm n15-029m n15-wmdf n15-acathy n15-gcathy n15b-acathy"
read -r -a takes <<<"${TAKES:-$deciding}"
. scripts/bench.d/takes.bash
heldout_takes_ready colour-mix15 "${takes[@]}" || exit 0
cand=(-K 40 --average 40 --smooth 20 --v-trust 5000 --v-trust-mix --v-z-weight 0)
for t in "${takes[@]}"; do
    dir=$(take_dir "$t")
    for cam in colour rgbd; do
        f=$W/$t-$cam
        if [ $cam = colour ]; then
            "$B/kinect-grab" --replay "$dir/take.mp4" --fov "$(cat "$dir/fov.txt")" 2>/dev/null |
                "$B/facemark" --refine-lips | "$B/mlfit" --no-depth --drop-input | "$B/plp-extract" |
                "$B/dnn-pspp" >"$f.front"
            variants="base cand visual audio blend"
        else
            "$B/kinect-grab" --replay "$dir" 2>/dev/null | "$B/facemark" --refine-lips |
                "$B/mlfit" --drop-input | "$B/plp-extract" | "$B/dnn-pspp" >"$f.front"
            variants="base visual audio blend"
        fi
        for v in $variants; do
            case $v in
            base) o=(--tuned); [ $cam = colour ] && o+=(--no-depth) ;;
            cand) o=("${cand[@]}") ;;
            visual) o=(--visual-only --tuned) ;;
            audio) o=(--audio-only --tuned) ;;
            blend) o=(--blend --tuned) ;;
            esac
            "$B/lipregress" "${o[@]}" <"$f.front" | "$B/compose" |
                "$B/aveval" --truth "$dir/truth.frames" --recording "$dir" --json >"$f-$v.aveval"
        done
        rm -f "$f.front"
    done
done
python3 - "$W" "$deciding" "${takes[@]}" <<'PY'
import json, sys
sys.path.insert(0, 'scripts/bench.d')
import aveval_pool as ap
W, deciding, takes = sys.argv[1], sys.argv[2].split(), sys.argv[3:]
get = lambda t, cam, v: ap.load('%s/%s-%s-%s.aveval' % (W, t, cam, v))
P = {}
for cam, variants in (('colour', ('base', 'cand', 'visual', 'audio', 'blend')), ('rgbd', ('base', 'visual', 'audio', 'blend'))):
    for v in variants:
        for t in takes:
            a = get(t, cam, v).get('all', {})
            print(json.dumps({'name': 'colour-mix15-take', 'take': t, 'camera': cam, 'variant': v,
                              'avd_cm': a.get('avd_cm'), 'cor': a.get('cor')}))
        P[cam, v] = ap.pool([get(t, cam, v) for t in takes], ('all', 'clear', 'occluded', 'silent'))
    for v in variants:
        p = P[cam, v]
        vo = P[cam, 'visual'].get('occluded', {}).get('avd_cm')
        ratio = round(p['occluded']['avd_cm'] / vo, 3) if vo and 'occluded' in p else None
        print(json.dumps({'name': 'colour-mix15', 'camera': cam, 'variant': v, 'takes': takes,
                          **p, 'occluded_ratio_to_visual': ratio}))
if sorted(takes) == sorted(deciding):
    b, c, vis = P['colour', 'base'], P['colour', 'cand'], P['colour', 'visual']
    d = {t: get(t, 'colour', 'cand')['all']['avd_cm'] - get(t, 'colour', 'base')['all']['avd_cm'] for t in takes}
    c1 = c['all']['avd_cm'] < b['all']['avd_cm']
    c2 = c['clear']['avd_cm'] <= vis['clear']['avd_cm']
    c3 = max(d.values()) <= 0.01
    print(json.dumps({'name': 'colour-mix15-decision', 'pooled_lower': c1,
                      'clear_not_worse_than_visual': c2,
                      'change_per_take_cm': {t: round(x, 4) for t, x in d.items()},
                      'no_take_worse': c3, 'adopt': c1 and c2 and c3}))
PY
