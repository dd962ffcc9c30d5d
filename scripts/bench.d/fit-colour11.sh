#!/usr/bin/env bash
# mlfit's colour-only output map (issue 10; session 11), decided on takes rendered after this
# rule was committed.
#
# Why (session 11's error split, spent and tuning takes only): on H.264 colour through
# facemark the clear-frame mouth error is mostly the detector's (all 468 points true: alt-hand
# 0.351 -> 0.209 cm, alt-box 0.338 -> 0.227, awb-hand 0.203 -> 0.153, n10-acathy 0.262 ->
# 0.191, n10-gcathy 0.270 -> 0.200), then the solve's shrinkage (true points, --exp-reg-2d 1:
# 0.185 / 0.103 / 0.144 / 0.176 on alt-box / awb-hand / n10-acathy / n10-gcathy), identity
# and pose last (true points + true identity + true pose, `mlfit --w-id --pose-oracle`: 0.162 /
# 0.188 / 0.126 / 0.131 / 0.147; with the detector's points the true identity and pose do not
# help consistently: alt-box 0.338 -> 0.320, alt-hand 0.351 -> 0.361, n10-acathy 0.262 ->
# 0.215). Per coefficient (slope of fitted on true over clear frames, detector points):
# jawOpen 0.41-0.88 (mean error -0.00 to -0.10, the largest share on most takes), mouthPucker
# 0.00-0.06 (never fitted), mouthStretch_L/R 0.03-0.19, mouthFunnel 0.04-0.30: a mouth too
# small and shapes the detector's lip contour does not show. A per-coefficient gain or offset
# fixes little (the pucker has no signal to scale; leave-one-take-out on the tuning renders,
# per-coefficient gains capped at 2: 0.2573 -> 0.2457 cm; a global gain 1.2: 0.2559). The
# weights that do move carry the rest linearly: a map w_out = w + M (w - r) (mlfit
# --exp-map-2d, data/fit-map-2d.txt, scripts/train-fit-map), M by ridge regression of the
# true minus the fitted weights on the fitted minus r, r the fit's mean weights at rest
# (anchored there so that a resting mouth keeps the fit's weights: through 0 instead, the
# fit's rest shapes — mouthLeft + mouthRight, mouthRollLower, mouthShrugLower at 0.03-0.05 —
# came out as mouthPress 0.15 in the tuning renders' pauses), over the mouth's own weights,
# learned on the fit's 14 tuning renders of both coarticulation models (tune, cathy-tune,
# train-1..6, look-1..6); lambda 10 chosen there: the lowest leave-one-take-out pooled clear
# Avd (0.2573 -> 0.2392) among the lambdas whose held-out rest frames' largest mean mouth
# weight rose by at most 0.01 on every tuning take (lambda 3: 0.2347 but +0.014 on tune; 1
# through 0: 0.2329, +0.02 to +0.10). On the ten spent held-out takes (diagnosis only, the
# map trained without them): pooled 0.2808 -> 0.2512, every take lower (n10b-g2cathy only
# 0.227 -> 0.225), Cor up on every take.
#
# Candidate C = FIT11_CAND (default "--exp-map-2d data/fit-map-2d.txt") against mlfit's
# defaults with --exp-map-2d none (base, session 10's fit), per take: colour-only from the
# H.264 take.mp4 (`kinect-grab --replay take.mp4 --fov | facemark | mlfit --no-depth [C]`)
# and RGB-D as rendered; scored by
# `test_fit --frames` and fit_summary.py as fit-heldout.sh (clear-frame mouth Avd, Cor, c^v
# clear / occluded window, AUC over the window and over the frames the RGB-D detector's depth
# test shows the lips hidden, mlfit fit CPU ms per frame from --stats).
# THE RULE (fixed before the n11v- takes existed): C becomes mlfit's default only if, on the
# five n11v- takes (n11v-acathy n11v-gcathy n11vb-gcathy n11vb-acathy n11v-g2cathy),
#   1. pooled (frame-weighted) colour clear-frame mouth Avd is lower with C than base;
#   2. no take's colour clear-frame mouth Avd is more than 0.005 cm higher with C;
#   3. the neutral-at-rest bias target still holds colour-only with C: on fit-rest.sh's take
#      (seed 5203, rest frames = true lips within 0.045 cm of the neutral face's) every mouth
#      and jaw weight's mean <= 0.05;
#   4. RGB-D is unchanged: the RGB-D FIT streams with C are byte-identical to base's (C acts
#      colour-only by construction; checked, not assumed).
# Lines: fit-colour11-take (take, camera, variant: fit_summary.py's figures), fit-colour11-
# pooled (camera, variant: clear Avd, Cor pooled over the takes' clear frames), fit-colour11-
# rest (variant: the four largest mean mouth weights at rest), fit-colour11-decision.
# Environment: TAKES (default the five n11v- takes; the decision line only for that set),
# FIT11_CAND, FIT11_WORK (build/bench/colour11), BIN, TAKE_BIN (make-take's programs, default
# BIN), BUILD. Needs the MediaPipe models. About 3 minutes a take after the takes exist (each
# take's render: 1-2 min).
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
BD=${BUILD:-build}
. scripts/bench.d/needs.bash
needs_models fit-colour11 || exit 0
needs_test_fit
W=${FIT11_WORK:-build/bench/colour11}
mkdir -p "$W"
read -r -a takes <<<"${TAKES:-n11v-acathy n11v-gcathy n11vb-gcathy n11vb-acathy n11v-g2cathy}"
read -r -a cand <<<"${FIT11_CAND:---exp-map-2d data/fit-map-2d.txt}"
. scripts/bench.d/takes.bash
heldout_takes_ready fit-colour11 "${takes[@]}" || exit 0
for t in "${takes[@]}"; do
    dir=$(take_dir "$t")
    occ=$(awk '$1 == "occlude" {printf "%s%s:%s", s, $2, $3; s = ","}' "$dir/recording.txt")
    "$B/kinect-grab" --replay "$dir" | "$B/facemark" >"$W/$t-rgbd.lm"
    # the frames whose RGB-D landmarks have at least 20 of the 40 lip points zeroed by facemark's
    # depth test (fit-heldout.sh's "hidden")
    "$B/framecat" --json --only LANDMARKS "$W/$t-rgbd.lm" | python3 scripts/bench.d/hidden_lips.py >"$W/$t.hidden"
    "$B/kinect-grab" --replay "$dir/take.mp4" --fov "$(cat "$dir/fov.txt")" 2>/dev/null |
        "$B/facemark" >"$W/$t-colour.lm"
    for cam in rgbd colour; do
        nd=(); [ $cam = colour ] && nd=(--no-depth)
        for v in base cand; do
            opts=("${nd[@]}" --exp-map-2d none); [ $v = cand ] && opts+=("${cand[@]}")
            f=$W/$t-$cam-$v
            "$B/mlfit" ${opts[@]+"${opts[@]}"} --drop-input --stats <"$W/$t-$cam.lm" >"$f.fit" 2>"$f.stats"
            cpu=$(sed -n 's/.*fit \([0-9.]*\) ms per frame.*/\1/p' "$f.stats")
            "$BD/tests/test_fit" --frames "$dir" "$f.fit" "$occ" >"$f.pf"
            python3 scripts/bench.d/fit_summary.py "$f.pf" "fit-colour11-take" "${cpu:-0}" - "$W/$t.hidden" |
                python3 -c 'import json, sys; j = json.load(sys.stdin); j.update(take=sys.argv[1], camera=sys.argv[2], variant=sys.argv[3]); print(json.dumps(j))' "$t" $cam $v |
                tee "$f.json"
        done
        rm -f "$W/$t-$cam.lm"
    done
    cmp -s "$W/$t-rgbd-base.fit" "$W/$t-rgbd-cand.fit" && echo same >"$W/$t.rgbd-same" || echo differ >"$W/$t.rgbd-same"
    rm -f "$W/$t"-*.fit
done
# The neutral-at-rest take of fit-rest.sh (seed 5203), colour-only, both variants.
. scripts/bench.d/rest-take.bash
rec=$W/rest
fov=$(rest_take "$rec")
"$B/kinect-grab" --replay "$rec/take.mp4" --fov "$fov" 2>/dev/null | "$B/facemark" >"$W/rest.lm"
for v in base cand; do
    opts=(--no-depth --exp-map-2d none); [ $v = cand ] && opts+=("${cand[@]}")
    "$B/mlfit" "${opts[@]}" --drop-input <"$W/rest.lm" >"$W/rest-$v.fit"
    "$BD/tests/test_fit" --frames "$rec" "$W/rest-$v.fit" >"$W/rest-$v.pf"
    "$B/framecat" --json --only FIT "$W/rest-$v.fit" >"$W/rest-$v.fitjson"
    python3 scripts/bench.d/rest_weights.py "$W/rest-$v.pf" "$W/rest-$v.fitjson" fit-colour11-rest "$v" | tee "$W/rest-$v.json"
done
rm -f "$W/rest.lm" "$W"/rest-*.fit "$W"/rest-*.fitjson
python3 - "$W" "${takes[@]}" <<'PY'
import json, sys
W, takes = sys.argv[1], sys.argv[2:]
def pooled(cam, v):
    n = s = 0; cors = []
    for t in takes:
        lines = open('%s/%s-%s-%s.pf' % (W, t, cam, v)).read().splitlines()
        rows = [list(map(float, l.split())) for l in lines[1:] if l.strip()]
        clear = [r for r in rows if r[1] > 0 and r[2] == 0]
        n += len(clear); s += sum(r[4] for r in clear)
        cors.append((len(clear), json.load(open('%s/%s-%s-%s.json' % (W, t, cam, v)))['cor_clear']))
    return s / n, sum(k * c for k, c in cors) / n
P = {}
for cam in ('colour', 'rgbd'):
    for v in ('base', 'cand'):
        P[cam, v] = pooled(cam, v)
        print(json.dumps({'name': 'fit-colour11-pooled', 'camera': cam, 'variant': v, 'takes': takes,
                          'clear_avd_cm': round(P[cam, v][0], 4),
                          'clear_cor_frame_weighted': round(P[cam, v][1], 3)}))
if sorted(takes) == sorted(['n11v-acathy', 'n11v-gcathy', 'n11vb-gcathy', 'n11vb-acathy', 'n11v-g2cathy']):
    per = {t: json.load(open('%s/%s-colour-cand.json' % (W, t)))['avd_clear_cm'] -
              json.load(open('%s/%s-colour-base.json' % (W, t)))['avd_clear_cm'] for t in takes}
    rest = json.load(open('%s/rest-cand.json' % W))
    c1 = P['colour', 'cand'][0] < P['colour', 'base'][0]
    c2 = max(per.values()) <= 0.005
    c3 = rest['rest_frames'] > 0 and all(v <= 0.05 for _, v in rest['largest_mean_mouth_weights'])
    c4 = all(open('%s/%s.rgbd-same' % (W, t)).read().strip() == 'same' for t in takes)
    print(json.dumps({'name': 'fit-colour11-decision', 'pooled_colour_clear_lower': c1,
                      'colour_clear_change_per_take_cm': {t: round(d, 4) for t, d in per.items()},
                      'no_take_worse': c2, 'rest_target': c3, 'rgbd_identical': c4,
                      'adopt': c1 and c2 and c3 and c4}))
PY
