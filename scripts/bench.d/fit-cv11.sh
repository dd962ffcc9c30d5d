#!/usr/bin/env bash
# c^v retrained through the colour-only output map (issues 10, 14; session 11), decided on takes
# rendered after this rule was committed.
#
# Why: session 11 (0b31d9d) put the colour-only output map (data/fit-map-2d.txt, mlfit
# --exp-map-2d) on by default: colour clear-frame mouth Avd pooled 0.2393 -> 0.2148 cm on the
# n11v- takes. data/fit-cv.txt (84f4c4a) was trained before the map existed. Its label
# (scripts/train-cv) is "the FIT's lip vector within 0.25 cm of the truth, outside the
# occlusion windows" (test_fit --frames reads the FIT's lip vector, which lib/fit/track.c
# output_weights() computes from the OUTPUT weights w_out = the map of the internal w_exp);
# its cues (lib/fit/confidence.c ft_frame_cues) are the internal fit's (Eq. 2's landmark
# misfit, mouth seen, detector confidences, yaw, recovery ramp, the step of the internal
# mouth weights, prev_conf, held) and do not see the map. So the shipped model describes the
# pre-map output: with the map, colour clear frames are right more often (e.g. 0.24 -> 0.42
# within 0.25 cm on one take) while colour c^v stayed 0.55-0.62 — under-confident.
# HYPOTHESIS: retraining by scripts/train-cv, recipe unchanged (same tuning renders: tune,
# cathy-tune, train-1..8, look-1, look-2; same cues, label, L2), with mlfit's current defaults
# (map on) re-calibrates colour c^v on clear frames without losing its separation of
# occluded frames. RGB-D FIT is unchanged by the map, so the RGB-D block should come out
# (nearly) as shipped.
#
# Candidate NEW = CV11_NEW (default build/train-cv11/fit-cv.txt, written by
# `WORK=build/train-cv11 scripts/train-cv build/train-cv11/fit-cv.txt`) against OLD = CV11_OLD
# (default the shipped file of 84f4c4a, `git show 84f4c4a:data/fit-cv.txt`), both with every
# other mlfit default (the map on), per take and camera: RGB-D as rendered and colour-only
# from the H.264 take.mp4 (`kinect-grab --replay take.mp4 --fov | facemark | mlfit --no-depth
# --cv-model M`), the same LANDMARKS for both models; scored by `test_fit --frames` and
# fit_summary.py (clear mouth Avd / Cor, share right, c^v clear / occluded window, AUC
# window / hidden lips, reliability bins). c^v also feeds the fit (the last confident
# expression, c^v >= 0.5, is what a hold keeps), so Avd is scored for both models too.
# THE RULE (fixed before the n11w- takes existed): NEW replaces data/fit-cv.txt only if, on
# the three n11w- takes (n11w-acathy n11w-gcathy n11wb-gcathy), pooled over their frames,
#   1. colour clear-frame c^v is calibrated no worse: |mean c^v - share of clear frames within
#      0.25 cm| with NEW <= 0.05 or <= that gap with OLD;
#   2. colour occluded-window mean c^v with NEW <= 0.3;
#   3. per take and camera, AUC of c^v (clear vs occluded window, and clear vs hidden lips)
#      with NEW not lower than OLD's by more than 0.01;
#   4. RGB-D clear-frame mean c^v with NEW not lower than OLD's by more than 0.02;
#   5. the fit does not suffer through the hold: per camera, pooled clear-frame mouth Avd with
#      NEW <= OLD's + 0.005 cm.
# Also (reported, not deciding): the GRID clips' mean c^v with both models (../shared/av-real,
# as fit-heldout.sh's fit-grid).
# RESULT (session 11, 08:35-08:38, at 20a23c1 with 0b31d9d's fit): NOT ADOPTED, data/fit-cv.txt
# stays as shipped (84f4c4a). Candidate: `WORK=build/train-cv11 scripts/train-cv`, recipe
# unchanged, 4298 frames a mode (train-7, train-8 rendered for it; the rest reused): RGB-D 0.688
# right, log-loss 0.388, AUC 0.817 (the shipped model on the same cues: 0.389, 0.816); colour
# 0.547 right, log-loss 0.563, AUC 0.717 (shipped: 0.575, 0.714; its mean c^v 0.491, clear
# 0.574 vs 0.689 right; the candidate's clear 0.635). On the n11w- takes (1001 clear, 183
# window frames pooled; mouth Avd identical with both models: colour 0.245 cm, RGB-D 0.1697):
#   1. colour clear: 0.582 right; c^v old 0.587 (gap 0.005), new 0.650 (gap 0.067): FAILS;
#      per take right / old / new: n11w-acathy 0.571 / 0.617 / 0.670, n11w-gcathy 0.605 /
#      0.553 / 0.623, n11wb-gcathy 0.572 / 0.594 / 0.656; reliability (share right and clear)
#      new: bin 0.6 (604 frames) 0.546, bin 0.7 (267) 0.678; old: bin 0.5 (270) 0.478, 0.6 (637) 0.644;
#   2. colour window c^v new 0.183 (old 0.156): holds;
#   3. AUC window old -> new: colour 0.955 -> 0.957, 0.876 -> 0.894, 0.832 -> 0.824; RGB-D
#      0.863 -> 0.858, 0.864 -> 0.844, 0.897 -> 0.886: FAILS (n11w-gcathy and n11wb-gcathy
#      RGB-D); hidden lips 1.000 everywhere with both;
#   4. RGB-D clear c^v 0.843 -> 0.842: holds;  5. clear Avd unchanged: holds.
# GRID (not deciding) old -> new: bbaf2n 0.652 -> 0.696, brbk7n 0.666 -> 0.709, id2_vcd_swwp2s
# 0.643 -> 0.693. Why the training calibration does not carry over: the tuning renders' colour
# clear frames are right more often (0.689) than the held-out ones (0.582); the candidate, fit
# to the former, is over-confident on the latter, where the shipped one happens to sit on the
# share right. A c^v that is calibrated cannot average >= 0.7 on clear frames while only
# 0.58 of them are within 0.25 cm: issue 10's c^v target needs the colour fit first.
# On the tuning renders the colour cues carry no take-level difficulty: per take, share of clear
# frames right 0.29 (look-1) to 0.82 (train-7) while the candidate's clear c^v is 0.57-0.67
# (r = 0.09 over the 12 takes): retraining moves c^v's level, not what it knows, so whether it
# is calibrated on a new take depends on that take's difficulty against the training mix.
# The candidate also fails test_fit's test_extreme_pose (RGB-D, yaw 45 take: c^v beyond 25 deg
# 0.500 against 0.797 frontal, the test wants < 0.6 x; the shipped model 0.407 / 0.804): the
# RGB-D block, which the map does not touch, should not be retrained with it.
# Lines: fit-cv11-take (take, camera, model: fit_summary.py's figures), fit-cv11-pooled
# (camera, model: clear Avd, right share, c^v clear / occluded, calibration gap, reliability
# pooled), fit-cv11-grid (clip, model: mean c^v), fit-cv11-decision.
# Environment: TAKES (default the three n11w- takes; the decision line only for that set),
# CV11_NEW, CV11_OLD, CV11_WORK (build/bench/cv11), BIN, TAKE_BIN (make-take's programs,
# default BIN), BUILD. Needs the MediaPipe models. About 2 minutes a take after the takes
# exist (each take's render: 1-2 min).
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
BD=${BUILD:-build}
. scripts/bench.d/needs.bash
needs_models fit-cv11 || exit 0
needs_test_fit
W=${CV11_WORK:-build/bench/cv11}
mkdir -p "$W"
NEW=${CV11_NEW:-build/train-cv11/fit-cv.txt}
OLD=${CV11_OLD:-}
if [ -z "$OLD" ]; then
    OLD=$W/fit-cv-old.txt
    git show 84f4c4a:data/fit-cv.txt >"$OLD"
fi
[ -s "$NEW" ] || { echo '{"name":"fit-cv11","error":"no candidate model '"$NEW"'"}'; exit 0; }
read -r -a takes <<<"${TAKES:-n11w-acathy n11w-gcathy n11wb-gcathy}"
. scripts/bench.d/takes.bash
heldout_takes_ready fit-cv11 "${takes[@]}" || exit 0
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
        for v in old new; do
            m=$OLD; [ $v = new ] && m=$NEW
            f=$W/$t-$cam-$v
            "$B/mlfit" ${nd[@]+"${nd[@]}"} --cv-model "$m" --drop-input <"$W/$t-$cam.lm" >"$f.fit"
            "$BD/tests/test_fit" --frames "$dir" "$f.fit" "$occ" >"$f.pf"
            python3 scripts/bench.d/fit_summary.py "$f.pf" "fit-cv11-take" 0 - "$W/$t.hidden" |
                python3 -c 'import json, sys; j = json.load(sys.stdin); j.update(take=sys.argv[1], camera=sys.argv[2], model=sys.argv[3]); print(json.dumps(j))' "$t" $cam $v |
                tee "$f.json"
        done
        rm -f "$W/$t-$cam.lm"
    done
    rm -f "$W/$t"-*.fit
done
# The real GRID clips, colour-only (reported, not deciding).
shared=${AVFACE_SHARED:-../shared}
[ -d "$shared/av-real" ] || shared=/work/shared
for clip in "$shared"/av-real/*.mpg; do
    [ -f "$clip" ] || continue
    c=$(basename "$clip" .mpg)
    "$B/kinect-grab" --replay "$clip" 2>/dev/null | "$B/facemark" >"$W/grid.lm"
    for v in old new; do
        m=$OLD; [ $v = new ] && m=$NEW
        "$B/mlfit" --no-depth --cv-model "$m" --drop-input <"$W/grid.lm" |
            "$B/framecat" --json --only FIT | python3 -c '
import json, sys
f = [json.loads(l) for l in sys.stdin]
print(json.dumps({"name": "fit-cv11-grid", "clip": sys.argv[1], "model": sys.argv[2], "frames": len(f),
                  "tracked": sum(1 for j in f if j["tracked"]),
                  "c_visual_mean": round(sum(j["c_visual"] for j in f) / max(1, len(f)), 3)}))' "$c" $v
    done
    rm -f "$W/grid.lm"
done
python3 - "$W" "${takes[@]}" <<'PY'
import json, sys
W, takes = sys.argv[1], sys.argv[2:]
T, TR, OCC, CV, AVD = 0, 1, 2, 3, 4
def rows(t, cam, v):
    lines = open('%s/%s-%s-%s.pf' % (W, t, cam, v)).read().splitlines()
    return [list(map(float, l.split()[:8])) for l in lines[1:] if l.strip()]
mean = lambda a: sum(a) / len(a) if a else float('nan')
P = {}
for cam in ('colour', 'rgbd'):
    for v in ('old', 'new'):
        R = [r for t in takes for r in rows(t, cam, v) if r[TR] > 0]
        clear = [r for r in R if r[OCC] == 0]; occ = [r for r in R if r[OCC] == 1]
        right = mean([r[AVD] < .25 for r in clear]); cvc = mean([r[CV] for r in clear])
        rel = []
        for k in range(10):
            b = [r for r in R if k / 10 <= r[CV] < (k + 1) / 10 or (k == 9 and r[CV] >= 1)]
            if b: rel.append([k / 10, len(b), round(mean([r[AVD] < .25 and r[OCC] == 0 for r in b]), 3)])
        P[cam, v] = dict(avd_clear=mean([r[AVD] for r in clear]), right=right, cv_clear=cvc,
                         cv_occ=mean([r[CV] for r in occ]), gap=abs(cvc - right))
        print(json.dumps({'name': 'fit-cv11-pooled', 'camera': cam, 'model': v, 'takes': takes,
                          'clear_frames': len(clear), 'occluded_frames': len(occ),
                          'clear_avd_cm': round(P[cam, v]['avd_clear'], 4),
                          'right_share_clear': round(right, 3), 'c_visual_clear': round(cvc, 3),
                          'c_visual_occluded': round(P[cam, v]['cv_occ'], 3),
                          'calibration_gap_clear': round(abs(cvc - right), 3),
                          'reliability_bin_frames_right_and_clear': rel}))
if sorted(takes) == sorted(['n11w-acathy', 'n11w-gcathy', 'n11wb-gcathy']):
    J = {(t, cam, v): json.load(open('%s/%s-%s-%s.json' % (W, t, cam, v)))
         for t in takes for cam in ('colour', 'rgbd') for v in ('old', 'new')}
    c1 = P['colour', 'new']['gap'] <= 0.05 or P['colour', 'new']['gap'] <= P['colour', 'old']['gap']
    c2 = P['colour', 'new']['cv_occ'] <= 0.3
    auc = {}
    c3 = True
    for t in takes:
        for cam in ('colour', 'rgbd'):
            for a in ('auc_occluded', 'auc_hidden'):
                o, n = J[t, cam, 'old'][a], J[t, cam, 'new'][a]
                auc['%s %s %s' % (t, cam, a)] = [o, n]
                if o is not None and (n is None or n < o - 0.01):
                    c3 = False
    c4 = P['rgbd', 'new']['cv_clear'] >= P['rgbd', 'old']['cv_clear'] - 0.02
    c5 = all(P[cam, 'new']['avd_clear'] <= P[cam, 'old']['avd_clear'] + 0.005 for cam in ('colour', 'rgbd'))
    print(json.dumps({'name': 'fit-cv11-decision',
                      'colour_calibration_gap_old_new': [round(P['colour', v]['gap'], 3) for v in ('old', 'new')],
                      'calibrated_no_worse': c1,
                      'colour_occluded_cv_new': round(P['colour', 'new']['cv_occ'], 3), 'occluded_le_0.3': c2,
                      'auc_old_new': auc, 'auc_not_lower': c3,
                      'rgbd_clear_cv_old_new': [round(P['rgbd', v]['cv_clear'], 3) for v in ('old', 'new')],
                      'rgbd_clear_cv_kept': c4,
                      'clear_avd_old_new': {cam: [round(P[cam, v]['avd_clear'], 4) for v in ('old', 'new')]
                                            for cam in ('colour', 'rgbd')},
                      'fit_not_worse': c5, 'adopt': c1 and c2 and c3 and c4 and c5}))
PY
