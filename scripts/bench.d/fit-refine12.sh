#!/usr/bin/env bash
# facemark's refined lips (MediaPipe's attention mesh, `facemark --refine-lips`; issues 10, 14
# and 9; session 12), decided on takes rendered after this rule was committed.
#
# Why (session 11's error split, spent and tuning takes only): the colour-only clear-frame
# mouth error is mostly the detector's: mean of ten spent held-out takes 0.280 cm with the
# detector's 468 points against 0.200 with all points true (the solve, identity and pose take
# it to 0.148). facemark runs MediaPipe's plain face mesh. The same pinned npm package holds
# MediaPipe's attention mesh, which crops the lips (and eyes) out of its own feature map and
# refines their 80 points with a sub-network; MediaPipe overwrites the mesh's lip points' x,y
# with them. Hypothesis: a more accurate lip contour lowers the mouth error of the fit, colour
# and RGB-D, without harming c^v's separation of occluded frames.
#
# Candidate: facemark $REFINE12_FACEMARK (default --refine-lips --map
# data/face-mediapipe-lips.map) and mlfit $REFINE12_MLFIT (default --map
# data/face-mediapipe-lips.map --exp-map-2d data/fit-map-2d-lips.txt; chosen on the tuning
# renders only, before any n12- take was scored: see CHOSEN below), against base =
# facemark and mlfit at their defaults. Per take and camera: colour-only from the H.264
# take.mp4 (`kinect-grab --replay take.mp4 --fov | facemark | mlfit --no-depth`) and RGB-D
# as rendered (`kinect-grab --replay DIR | facemark | mlfit`); scored by `test_fit --frames`
# and fit_summary.py as fit-heldout.sh (clear-frame mouth Avd, Cor, c^v, AUC over the
# occluder's window, Avd in the window), plus facemark's user CPU seconds a frame.
# THE RULE (fixed before the n12- takes existed), for each camera separately: the candidate
# becomes that camera's default (facemark's default, or the option in the pipelines of that
# camera) only if, on the six n12- takes (n12-rp n12-029 n12-acathy n12-gcathy n12b-gcathy
# n12-awb),
#   1. pooled (frame-weighted) clear-frame mouth Avd is lower with the candidate;
#   2. no take's clear-frame mouth Avd is more than 0.005 cm higher;
#   3. no take's c^v AUC over the occluder's window (clear vs covered) is more than 0.01
#      lower;
#   4. the mouth in the occluder's window is not worse: pooled covered-window Avd at most
#      0.01 cm higher;
#   5. colour only: the neutral-at-rest bias target still holds (fit-rest.sh's take, seed
#      5203: every mouth and jaw weight's mean over rest frames <= 0.05).
# CHOSEN (tuning renders only, before any n12- take was scored; bench.d/fit_map_loto.py's
# leave-one-take-out over the 14 renders of data/fit-map-2d.txt, the lip-vector distance
# train-fit-map's lambda was chosen with; the helper's fit-heldout-style figures on 15 tuning
# renders): the refined points sit elsewhere on the lips than the plain mesh's, so they get
# their own correspondence map (data/face-mediapipe-lips.map, `mlcorrespond --refine-lips`;
# passed to facemark and mlfit as --map) and their own colour output map
# (data/fit-map-2d-lips.txt, `FACEMARK_OPTS='--refine-lips --map data/face-mediapipe-lips.map'
# MLFIT_OPTS='--map data/face-mediapipe-lips.map' scripts/train-fit-map --lambda 10`, the
# shipped map's lambda). Left-one-out pooled clear colour: plain mesh 0.2390 cm; refined
# points on the plain correspondence 0.2205; on their own 0.2101 (12 of 14 renders lower than
# plain; look-3 +0.024, look-5 +0.023). RGB-D (helper, 15 renders, mean clear Avd): plain
# 0.1671, refined on the plain correspondence 0.1694, on their own 0.1553 (11 of 15 lower).
# An earlier candidate (the refined points on the plain correspondence) was started on the
# n12- takes and stopped before any of its output was read, when the correspondence finding
# came in; its files were deleted unread.
# RESULT (2026-12-17 11:03, the programs at daa3e02 from an exported tree; six takes, clear
# frames pooled): RGB-D ADOPTED (every criterion): clear mouth Avd 0.1432 -> 0.1336 cm, Cor
# 0.795 -> 0.809, every take lower (-0.002 ... -0.020), c^v AUC over the window up on every
# take (+0.003 ... +0.063), the window's Avd 0.238 -> 0.228; facemark 2.36 -> 2.76 ms CPU a
# frame. Colour-only NOT ADOPTED: the fit is better (clear 0.2181 -> 0.1960 cm, Cor 0.60 ->
# 0.67, no take worse than +0.001, the window 0.293 -> 0.300, rest target held: largest rest
# weight 0.034) but criterion 3 fails: c^v's window AUC fell on n12-acathy -0.050, n12-awb
# -0.019, n12-029 -0.016, n12-gcathy -0.013 (n12b-gcathy +0.123, n12-rp +0.020), and clear
# c^v fell 0.58 -> 0.51 (data/fit-cv.txt was trained on the plain mesh's fits). Fused on the
# same takes (lipregress --tuned, all frames; not part of the rule): RGB-D 0.1383 -> 0.1299 cm,
# colour 0.1877 -> 0.1889 (the colour fusion leans on c^v).
# The fused figures with the decided defaults are measured on the same takes afterwards
# (bench.d/fusion.sh); they do not take part in this decision.
# Lines: fit-refine12-take (take, camera, variant), fit-refine12-pooled (camera, variant),
# fit-refine12-rest (variant), fit-refine12-decision (camera).
# Environment: TAKES (default the six n12- takes; the decision lines only for that set),
# REFINE12_FACEMARK, REFINE12_MLFIT, REFINE12_WORK (build/bench/refine12), BIN, TAKE_BIN,
# BUILD. Needs the MediaPipe models (scripts/fetch-face-models). About 4 minutes a take after
# the takes exist (each take's render: 1-2 min).
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export AVFACE_ROOT=$PWD OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
BD=${BUILD:-build}
. scripts/bench.d/needs.bash
needs_models fit-refine12 || exit 0
needs_test_fit
W=${REFINE12_WORK:-build/bench/refine12}
mkdir -p "$W"
deciding="n12-rp n12-029 n12-acathy n12-gcathy n12b-gcathy n12-awb"
read -r -a takes <<<"${TAKES:-$deciding}"
read -r -a fm_cand <<<"${REFINE12_FACEMARK:---refine-lips --map data/face-mediapipe-lips.map}"
read -r -a ml_cand <<<"${REFINE12_MLFIT:---map data/face-mediapipe-lips.map --exp-map-2d data/fit-map-2d-lips.txt}"
. scripts/bench.d/takes.bash
heldout_takes_ready fit-refine12 "${takes[@]}" || exit 0
# facemark VARIANT SOURCE... > LANDMARKS, its user CPU seconds a frame in $W/cpu.tmp
landmarks() {
    local v=$1; shift
    local fo=(); [ "$v" = cand ] && fo=("${fm_cand[@]}")
    "$@" 2>/dev/null | /usr/bin/time -f %U -o "$W/cpu.tmp" "$B/facemark" ${fo[@]+"${fo[@]}"}
}
for t in "${takes[@]}"; do
    dir=$(take_dir "$t")
    occ=$(awk '$1 == "occlude" {printf "%s%s:%s", s, $2, $3; s = ","}' "$dir/recording.txt")
    n=$(find "$dir/color" -name '*.png' | wc -l)
    for v in base cand; do
        for cam in rgbd colour; do
            if [ $cam = rgbd ]; then
                landmarks $v "$B/kinect-grab" --replay "$dir" >"$W/$t-$cam-$v.lm"
            else
                landmarks $v "$B/kinect-grab" --replay "$dir/take.mp4" --fov "$(cat "$dir/fov.txt")" >"$W/$t-$cam-$v.lm"
            fi
            fm_cpu=$(python3 -c "import sys; print(round(float(sys.argv[1]) / int(sys.argv[2]) * 1000, 3))" "$(cat "$W/cpu.tmp")" "$n")
            opts=(); [ $cam = colour ] && opts+=(--no-depth)
            [ $v = cand ] && opts+=(${ml_cand[@]+"${ml_cand[@]}"})
            f=$W/$t-$cam-$v
            "$B/mlfit" ${opts[@]+"${opts[@]}"} --drop-input --stats <"$f.lm" >"$f.fit" 2>"$f.stats"
            cpu=$(sed -n 's/.*fit \([0-9.]*\) ms per frame.*/\1/p' "$f.stats")
            "$BD/tests/test_fit" --frames "$dir" "$f.fit" "$occ" >"$f.pf"
            python3 scripts/bench.d/fit_summary.py "$f.pf" "fit-refine12-take" "${cpu:-0}" "$occ" |
                python3 -c 'import json, sys; j = json.load(sys.stdin); j.update(take=sys.argv[1], camera=sys.argv[2], variant=sys.argv[3], facemark_cpu_ms_per_frame=float(sys.argv[4])); print(json.dumps(j))' "$t" $cam $v "$fm_cpu" |
                tee "$f.json"
            rm -f "$f.lm" "$f.fit"
        done
    done
done
# The neutral-at-rest take of fit-rest.sh (seed 5203), colour-only, both variants.
. scripts/bench.d/rest-take.bash
rec=$W/rest
fov=$(rest_take "$rec")
for v in base cand; do
    landmarks $v "$B/kinect-grab" --replay "$rec/take.mp4" --fov "$fov" >"$W/rest-$v.lm"
    opts=(--no-depth); [ $v = cand ] && opts+=(${ml_cand[@]+"${ml_cand[@]}"})
    "$B/mlfit" "${opts[@]}" --drop-input <"$W/rest-$v.lm" >"$W/rest-$v.fit"
    "$BD/tests/test_fit" --frames "$rec" "$W/rest-$v.fit" >"$W/rest-$v.pf"
    "$B/framecat" --json --only FIT "$W/rest-$v.fit" >"$W/rest-$v.fitjson"
    python3 scripts/bench.d/rest_weights.py "$W/rest-$v.pf" "$W/rest-$v.fitjson" fit-refine12-rest "$v" | tee "$W/rest-$v.json"
    rm -f "$W/rest-$v.lm" "$W/rest-$v.fit" "$W/rest-$v.fitjson"
done
python3 - "$W" "$deciding" "${takes[@]}" <<'PY'
import json, sys
W, deciding, takes = sys.argv[1], sys.argv[2].split(), sys.argv[3:]
def rows_of(t, cam, v):
    lines = open('%s/%s-%s-%s.pf' % (W, t, cam, v)).read().splitlines()
    return [list(map(float, l.split())) for l in lines[1:] if l.strip()]
def js(t, cam, v): return json.load(open('%s/%s-%s-%s.json' % (W, t, cam, v)))
def pooled(cam, v):
    n = s = nc = sc = 0; cors = 0.0
    for t in takes:
        rows = rows_of(t, cam, v)
        clear = [r for r in rows if r[1] > 0 and r[2] == 0]
        n += len(clear); s += sum(r[4] for r in clear)
        cors += len(clear) * js(t, cam, v)['cor_clear']
        j = js(t, cam, v)
        if j['avd_covered_cm'] is not None:
            k = sum(1 for r in rows if r[1] > 0 and r[2] == 1)
            nc += k; sc += k * j['avd_covered_cm']
    return s / n, cors / n, (sc / nc if nc else float('nan'))
P = {}
for cam in ('colour', 'rgbd'):
    for v in ('base', 'cand'):
        P[cam, v] = pooled(cam, v)
        fm = sum(js(t, cam, v)['facemark_cpu_ms_per_frame'] for t in takes) / len(takes)
        print(json.dumps({'name': 'fit-refine12-pooled', 'camera': cam, 'variant': v, 'takes': takes,
                          'clear_avd_cm': round(P[cam, v][0], 4),
                          'clear_cor_frame_weighted': round(P[cam, v][1], 3),
                          'occluded_window_avd_cm': round(P[cam, v][2], 4),
                          'facemark_cpu_ms_per_frame_mean': round(fm, 3)}))
if sorted(takes) == sorted(deciding):
    rest = json.load(open('%s/rest-cand.json' % W))
    for cam in ('colour', 'rgbd'):
        per = {t: js(t, cam, 'cand')['avd_clear_cm'] - js(t, cam, 'base')['avd_clear_cm'] for t in takes}
        auc = {t: (js(t, cam, 'cand')['auc_covered'] or 0) - (js(t, cam, 'base')['auc_covered'] or 0) for t in takes}
        c1 = P[cam, 'cand'][0] < P[cam, 'base'][0]
        c2 = max(per.values()) <= 0.005
        c3 = min(auc.values()) >= -0.01
        c4 = P[cam, 'cand'][2] <= P[cam, 'base'][2] + 0.01
        c5 = cam != 'colour' or (rest['rest_frames'] > 0 and
                                 all(v <= 0.05 for _, v in rest['largest_mean_mouth_weights']))
        print(json.dumps({'name': 'fit-refine12-decision', 'camera': cam,
                          'pooled_clear_lower': c1,
                          'clear_change_per_take_cm': {t: round(d, 4) for t, d in per.items()},
                          'no_take_worse': c2,
                          'auc_window_change_per_take': {t: round(d, 3) for t, d in auc.items()},
                          'auc_kept': c3, 'occluded_window_not_worse': c4, 'rest_target': c5,
                          'adopt': c1 and c2 and c3 and c4 and c5}))
PY
