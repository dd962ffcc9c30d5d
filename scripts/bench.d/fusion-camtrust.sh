#!/usr/bin/env bash
# Does the camera decide how the lips' agreement with the audio should weigh them? (issue 9,
# session 10; paper Sec. 5.3 Eq. 1: E(i) = ||a_t - a_i||^2 + beta ||v_t - v_i||^2,
# beta = 2.7 exp(-c^a / c^v)), decided on takes rendered before this rule was written and
# never used by any fusion decision.
#
# Why: session 9 scaled beta by f = min(1, S / O) (lipregress --v-trust 5000: S the running
# spread of the lips among a_t's K nearest database frames, O the tracked lips' running
# distance from their mean). Plain f, on the n9- takes: colour-only fused Avd 0.2550 -> 0.2400
# cm but RGB-D 0.1468 -> 0.1500, so it failed; mixed, beta x (c^v + (1 - c^v) f)
# (--v-trust-mix), passed on n9b- and is in lipregress --tuned, but on n9 colour it gave
# 0.2505, well above the plain factor's 0.2400. The colour-only FIT (mlfit --no-depth) is
# noisier and its c^v says less about it, so the plain factor may be the right one there.
#
# HYPOTHESIS: with a colour-only FIT the plain factor (-K 40 --average 40 --smooth 20
# --v-trust 5000, i.e. --tuned without --v-trust-mix) beats --tuned; RGB-D keeps --tuned.
# THE RULE (committed before any figure of these takes' lipregress variants below was read):
# the plain factor becomes --tuned's choice for colour-only FITs only if, on the seven
# session-10 takes n10-acathy n10-gcathy n10-nyc n10-awb n10b-acathy n10b-gcathy n10b-g2cathy,
#   1. pooled (frame-weighted) colour all-frames fused Avd is lower with plain than --tuned;
#   2. pooled colour clear-frame fused Avd with plain is no higher than visual-only's
#      (lipregress --visual-only --tuned);
#   3. no take's colour all-frames fused Avd is more than 0.01 cm higher with plain than with
#      --tuned.
# RGB-D keeps --tuned by construction (no condition), but both variants are reported for it.
#
# Fronts: `kinect-grab --replay | facemark | mlfit [--no-depth] --drop-input | plp-extract |
# dnn-pspp` (RGB-D as rendered; colour-only from the H.264 take.mp4 with the take's fov),
# mlfit's defaults; copied from FRONTS_FROM (a bench.d/fit-idclosed.sh work directory,
# TAKE-CAMERA-base.front) when given and present there, else made here. The decision was
# scored on fit-idclosed.sh's base fronts (mlfit's defaults before its identity refit,
# 9794ea3); on its cand fronts (the refit, mlfit's default since) the rule passes too: colour
# 0.2492 -> 0.2416 cm, every take lower, clear 0.2424 vs visual-only 0.2694, RGB-D plain
# 0.1681 against --tuned's 0.1652 (the mix kept there).
# Variants per camera (lipregress options; each | compose | aveval against the take's truth):
#   tuned   --tuned                     (fused: -K 40 --average 40 --smooth 20 --v-trust 5000
#                                        --v-trust-mix)
#   plain   -K 40 --average 40 --smooth 20 --v-trust 5000   (--tuned forces the mix on: spelled)
#   visual  --visual-only --tuned       blend  --blend --tuned       audio  --audio-only --tuned
#   nodepth --tuned --no-depth          (colour only; the option the rule's adoption made,
#                                        a7ca464: must score as plain)
# Lines (one JSON object each):
#   fusion-camtrust       per camera x variant, pooled over TAKES: all / clear / occluded /
#                         silent [Avd cm, Cor], the occluded ratio to visual-only (issue 9
#                         target <= 0.5), the --v-trust factor at the end of each take (tuned,
#                         plain)
#   fusion-camtrust-take  per take x camera: all-frames [Avd, Cor] of every variant
#   fusion-camtrust-decision  the rule's conditions and the verdict (only for the seven takes),
#                         and whether --tuned --no-depth scored as plain on every take
# Environment: TAKES (default the seven), FRONTS_FROM, CAMTRUST_WORK (build/bench/camtrust),
# KEEP_FRONTS=1 (reuse the work directory's fronts), BIN, AVFACE_ROOT (the repository, for a
# copy run from elsewhere). Needs build/avdb/default.avdb and, to make fronts, the MediaPipe
# models. About 1 minute a take here once the fronts exist.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
[ -s build/avdb/default.avdb ] ||
    { echo '{"name":"fusion-camtrust","skipped":"no database build/avdb/default.avdb (make avdb)"}'; exit 0; }
W=${CAMTRUST_WORK:-build/bench/camtrust}
mkdir -p "$W"
read -r -a takes <<<"${TAKES:-n10-acathy n10-gcathy n10-nyc n10-awb n10b-acathy n10b-gcathy n10b-g2cathy}"
. scripts/bench.d/takes.bash
variants=(tuned plain visual blend audio)
# lipregress --no-depth exists since the rule passed (a7ca464): check it is the plain factor
case $("$B/lipregress" --help) in *--no-depth*) nodepth=1 ;; *) nodepth=0 ;; esac
variant_opts() {
    case $1 in
    tuned) echo --tuned ;; plain) echo -K 40 --average 40 --smooth 20 --v-trust 5000 ;;
    visual) echo --visual-only --tuned ;; blend) echo --blend --tuned ;;
    audio) echo --audio-only --tuned ;; nodepth) echo --tuned --no-depth ;;
    esac
}
for t in "${takes[@]}"; do
    [ "$t" = tune ] && { echo '{"name":"fusion-camtrust","error":"tune is a tuning take"}'; exit 0; }
    dir=$(take_dir "$t")
    for cam in rgbd colour; do
        f=$W/$t-$cam.front
        if [ "${KEEP_FRONTS:-0}" = 1 ] && [ -s "$f" ]; then
            :
        elif [ -n "${FRONTS_FROM:-}" ] && [ -s "$FRONTS_FROM/$t-$cam-base.front" ]; then
            cp "$FRONTS_FROM/$t-$cam-base.front" "$f"
        else
            ls build/models/*.tflite >/dev/null 2>&1 ||
                { echo '{"name":"fusion-camtrust","skipped":"no MediaPipe models (scripts/fetch-face-models)"}'; exit 0; }
            TAKE_BIN=$B scripts/make-take "$t" "$dir" >&2
            src=("$B/kinect-grab" --replay "$dir") nd=()
            if [ $cam = colour ]; then
                src=("$B/kinect-grab" --replay "$dir/take.mp4" --fov "$(cat "$dir/fov.txt")")
                nd=(--no-depth)
            fi
            "${src[@]}" | "$B/facemark" | "$B/mlfit" "${nd[@]}" --drop-input | "$B/plp-extract" |
                "$B/dnn-pspp" >"$f"
        fi
        vs=("${variants[@]}"); [ $cam = colour ] && [ $nodepth = 1 ] && vs+=(nodepth)
        for v in "${vs[@]}"; do
            # shellcheck disable=SC2046
            "$B/lipregress" $(variant_opts $v) --stats <"$f" 2>"$W/$t-$cam-$v.stats" | "$B/compose" |
                "$B/aveval" --truth "$dir/truth.frames" --recording "$dir" --json >"$W/$t-$cam-$v.json"
        done
    done
done
python3 - "$W" "${takes[@]}" <<'PY'
import json, os, re, sys
sys.path.insert(0, os.path.join("scripts", "bench.d"))
from aveval_pool import load, pool
W, takes = sys.argv[1], sys.argv[2:]
ND = [load(f"{W}/{t}-colour-nodepth.json") for t in takes]
V = ("tuned", "plain", "visual", "blend", "audio")
SEG = ("all", "clear", "occluded", "silent")
R = {(t, c, v): load(f"{W}/{t}-{c}-{v}.json") for t in takes for c in ("rgbd", "colour") for v in V}
def seg(d, s, k="avd_cm"):
    return (d.get(s) or {}).get(k)
def factor(t, c, v):
    try:
        m = re.search(r"beta x ([0-9.]+)", open(f"{W}/{t}-{c}-{v}.stats").read())
    except OSError:
        return None
    return float(m.group(1)) if m else None
P = {}
for c in ("rgbd", "colour"):
    for v in V:
        P[c, v] = pool([R[t, c, v] for t in takes])
    for v in V:
        vo, so = seg(P[c, v], "occluded"), seg(P[c, "visual"], "occluded")
        line = {"name": "fusion-camtrust", "camera": c, "variant": v, "takes": takes,
                "segments": {s: [seg(P[c, v], s), seg(P[c, v], s, "cor")] for s in SEG},
                "frames": {s: seg(P[c, v], s, "frames") for s in SEG},
                "occluded_ratio_to_visual": round(vo / so, 3) if vo is not None and so else None}
        if v in ("tuned", "plain"):
            line["v_trust_factor_at_end"] = {t: factor(t, c, v) for t in takes}
        print(json.dumps(line))
    for t in takes:
        print(json.dumps({"name": "fusion-camtrust-take", "take": t, "camera": c,
                          **{v: {s: [seg(R[t, c, v], s), seg(R[t, c, v], s, "cor")] for s in SEG}
                             for v in V}}))
SEVEN = ["n10-acathy", "n10-gcathy", "n10-nyc", "n10-awb", "n10b-acathy", "n10b-gcathy", "n10b-g2cathy"]
if sorted(takes) == sorted(SEVEN):
    pc, tc, vc = P["colour", "plain"], P["colour", "tuned"], P["colour", "visual"]
    c1 = seg(pc, "all") < seg(tc, "all")
    c2 = seg(pc, "clear") <= seg(vc, "clear")
    worst = max(seg(R[t, "colour", "plain"], "all") - seg(R[t, "colour", "tuned"], "all") for t in takes)
    c3 = worst <= 0.01
    print(json.dumps({"name": "fusion-camtrust-decision", "takes": takes,
                      "rule": "colour-only FIT: plain --v-trust 5000 replaces --tuned's mix only if, pooled over the "
                              "seven takes, colour all-frames Avd < --tuned's, colour clear-frame Avd <= visual-only's, "
                              "and no take's colour all-frames Avd is more than 0.01 cm above --tuned's",
                      "colour_all": {"plain": seg(pc, "all"), "tuned": seg(tc, "all")},
                      "colour_clear": {"plain": seg(pc, "clear"), "visual": seg(vc, "clear")},
                      "rgbd_all": {"plain": seg(P["rgbd", "plain"], "all"), "tuned": seg(P["rgbd", "tuned"], "all")},
                      "colour_all_lower": c1, "clear_no_worse_than_visual": c2,
                      "worst_take_increase_cm": round(worst, 4), "no_take_worse_than_0.01": c3,
                      "adopt_for_colour_only": c1 and c2 and c3,
                      "tuned_no_depth_scores_as_plain": all(nd and nd == R[t, "colour", "plain"]
                                                            for t, nd in zip(takes, ND)) if any(ND) else None}))
PY
