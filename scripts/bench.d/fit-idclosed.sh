#!/usr/bin/env bash
# mlfit's identity refit after an open-mouth start (issues 14, 10 and 9; session 10), decided
# on takes rendered after this rule was committed.
#
# Why: session 9 found n9b-gcathy's RGB-D visual fit at 0.411 cm clear-frame mouth Avd (true
# identity: 0.161) because the take speaks from its first frame on an open vowel and the
# identity frames (mlfit's neutral-start assumption, Sec. 5.1: w_id fitted on the first frames
# with the expression near rest) took the open mouth into w_id. mlfit got --id-closed G
# (refit the identity once on the first later frames whose inner-lip gap is below G),
# --id-closed-run N and --id-open G2. The candidate below was chosen after seeing the n9b-
# takes and 11 older ones (0.411 -> 0.176 there, the others unchanged), so those figures are
# not a result: the n10- takes of scripts/make-take decide.
#
# Candidate C = IDC_CAND (default "--id-closed 0.06 --id-closed-run 3 --id-open 0.15") against
# mlfit's defaults (base), per take and camera (RGB-D as rendered; colour-only from the H.264
# take.mp4 with --no-depth):
#   visual: `kinect-grab --replay | facemark | mlfit [C]` scored by aveval --type fit (the FIT
#           stream's mouth, clear and all frames);
#   fused:  the same front through plp-extract | dnn-pspp | lipregress --tuned | compose.
# THE RULE (fixed before the n10- takes existed): C becomes mlfit's default only if, on the
# four n10- takes,
#   1. pooled (frame-weighted) clear-frame visual Avd with RGB-D is lower with C than base, and
#      with colour at most 0.002 cm higher;
#   2. no take, with either camera, has clear-frame visual Avd more than 0.005 cm higher with C;
#   3. pooled all-frames fused Avd is at most 0.002 cm higher with C, with each camera.
# Amended before any n10- figure was read: the n10- cathy takes open with 0.13-0.17 s of
# silence, so their identity frames may see a closed mouth and not test the premise. The
# three n10b- takes (cathy cut to begin inside the first vowel) join them, and the rule is
# applied to the seven n10-/n10b- takes together (pooled and per take as above).
# Lines: fit-idclosed-take (take, camera, variant: visual clear/all Avd, Cor; fused all Avd,
# Cor), fit-idclosed-pooled (camera, variant), fit-idclosed-decision (each condition, pass).
# Environment: TAKES (default the n10- and n10b- takes; other make-take names are reported too but the
# decision line is printed only for that set of seven), IDC_CAND, IDC_WORK (build/bench/idclosed),
# BIN. Needs build/avdb/default.avdb (`make avdb`) and the MediaPipe models. About 2 minutes a
# take here after the takes exist (each take's render: 1-2 min).
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
[ -s build/avdb/default.avdb ] ||
    { echo '{"name":"fit-idclosed","skipped":"no database build/avdb/default.avdb (make avdb)"}'; exit 0; }
. scripts/bench.d/needs.bash
needs_models fit-idclosed || exit 0
W=${IDC_WORK:-build/bench/idclosed}
mkdir -p "$W"
read -r -a takes <<<"${TAKES:-n10-acathy n10-gcathy n10-nyc n10-awb n10b-acathy n10b-gcathy n10b-g2cathy}"
read -r -a cand <<<"${IDC_CAND:---id-closed 0.06 --id-closed-run 3 --id-open 0.15}"
. scripts/bench.d/takes.bash
TAKE_BIN=$B heldout_takes_ready fit-idclosed "${takes[@]}" || exit 0
for t in "${takes[@]}"; do
    dir=$(take_dir "$t")
    for cam in rgbd colour; do
        src=("$B/kinect-grab" --replay "$dir") nd=()
        if [ $cam = colour ]; then
            src=("$B/kinect-grab" --replay "$dir/take.mp4" --fov "$(cat "$dir/fov.txt")")
            nd=(--no-depth)
        fi
        for v in base cand; do
            opts=("${nd[@]}"); [ $v = cand ] && opts+=("${cand[@]}")
            f=$W/$t-$cam-$v
            "${src[@]}" | "$B/facemark" | "$B/mlfit" "${opts[@]}" --drop-input | "$B/plp-extract" |
                "$B/dnn-pspp" >"$f.front"
            "$B/aveval" --type fit --truth "$dir/truth.frames" --recording "$dir" --json \
                <"$f.front" >"$f-visual.json"
            "$B/lipregress" --tuned <"$f.front" | "$B/compose" |
                "$B/aveval" --truth "$dir/truth.frames" --recording "$dir" --json >"$f-fused.json"
        done
    done
done
python3 - "$W" "${takes[@]}" <<'PY'
import json, os, sys
sys.path.insert(0, os.path.join("scripts", "bench.d"))
from aveval_pool import load, pool
W, takes = sys.argv[1], sys.argv[2:]
r = {}
for t in takes:
    for cam in ("rgbd", "colour"):
        for v in ("base", "cand"):
            vis = load("%s/%s-%s-%s-visual.json" % (W, t, cam, v))
            fus = load("%s/%s-%s-%s-fused.json" % (W, t, cam, v))
            r[t, cam, v] = (vis, fus)
            g = lambda d, s, k: d.get(s, {}).get(k)
            print(json.dumps({"name": "fit-idclosed-take", "take": t, "camera": cam, "variant": v,
                              "visual_clear_avd_cm": g(vis, "clear", "avd_cm"),
                              "visual_clear_cor": g(vis, "clear", "cor"),
                              "visual_all_avd_cm": g(vis, "all", "avd_cm"),
                              "fused_all_avd_cm": g(fus, "all", "avd_cm"),
                              "fused_all_cor": g(fus, "all", "cor"),
                              "clear_frames": g(vis, "clear", "frames")}))
P = {}
for cam in ("rgbd", "colour"):
    for v in ("base", "cand"):
        pv = pool([r[t, cam, v][0] for t in takes], ("clear", "all"))
        pf = pool([r[t, cam, v][1] for t in takes], ("all",))
        P[cam, v] = (pv["clear"]["avd_cm"], pf["all"]["avd_cm"])
        print(json.dumps({"name": "fit-idclosed-pooled", "camera": cam, "variant": v,
                          "takes": takes, "visual_clear_avd_cm": pv["clear"]["avd_cm"],
                          "visual_clear_cor": pv["clear"]["cor"],
                          "visual_all_avd_cm": pv["all"]["avd_cm"],
                          "fused_all_avd_cm": pf["all"]["avd_cm"], "fused_all_cor": pf["all"]["cor"]}))
if sorted(takes) == sorted(["n10-acathy", "n10-gcathy", "n10-nyc", "n10-awb", "n10b-acathy",
                                   "n10b-gcathy", "n10b-g2cathy"]):
    c1 = P["rgbd", "cand"][0] < P["rgbd", "base"][0] and P["colour", "cand"][0] <= P["colour", "base"][0] + 0.002
    worst = max(r[t, cam, "cand"][0]["clear"]["avd_cm"] - r[t, cam, "base"][0]["clear"]["avd_cm"]
                for t in takes for cam in ("rgbd", "colour"))
    c2 = worst <= 0.005
    c3 = all(P[cam, "cand"][1] <= P[cam, "base"][1] + 0.002 for cam in ("rgbd", "colour"))
    print(json.dumps({"name": "fit-idclosed-decision", "pooled_visual_clear": c1,
                      "worst_take_increase_cm": round(worst, 4), "no_take_worse": c2,
                      "fused_not_worse": c3, "adopt": c1 and c2 and c3}))
PY
