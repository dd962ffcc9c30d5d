#!/usr/bin/env bash
# Should the lip term ignore the depth a colour camera did not see? (issue 9, session 11;
# paper Sec. 5.3 Eq. 1: d(t,k) = sum_j ||a_{t+j} - a_{k+j}||^2 + beta ||v_t - v_k||^2, and the
# K nearest database frames of v_t from the v-tree), decided on takes rendered after this
# rule was committed and never used by any fusion decision.
#
# Why: a colour-only FIT (mlfit --no-depth) sees its lips' x and y in the image (a
# near-frontal head: the model's x and y are image-plane, z is the head's forward axis, the
# depth) and infers their z from the face model; the MediaPipe mesh's z carries no lip depth
# motion (bench.d/fit-meshz.sh). Diagnosis on the spent session-10 takes (n10-/n10b-, their
# saved fronts; the lip vector v of the FIT against the truth's v, both the model's 49 mouth
# vertices on the neutral identity, clear frames, rms cm x / y / z): colour 0.136 / 0.192 /
# 0.237, RGB-D 0.104 / 0.095 / 0.145; z is the largest axis in both (50 % of the squared
# error), and of colour's excess squared error over RGB-D 50 % is z, 39 % y, 11 % x. The
# colour fit's z moves 40 % as much as the truth's (std 0.10 vs 0.24 cm) and correlates
# r 0.20-0.73 with it (RGB-D 0.82-0.94). So z is the largest single share, not the whole of
# it: the colour fit also loses y (the opening's scale, bench.d/fit-lmscale.sh).
#
# HYPOTHESIS: with a colour-only FIT, Eq. 1's visual term and the v-tree's K nearest should
# weigh each lip vertex's z by lambda_z < 1 (lipregress --v-z-weight, lib/lipreg's
# v_z_weight: beta sum_i (dx_i^2 + dy_i^2 + lambda_z dz_i^2); --v-trust's S and O the same),
# so that the database's real audio-visual frames supply the mouth's depth given what the
# camera saw and what was said (Sec. 5.3: the database resolves what each modality lacks).
# HOW lambda_z IS CHOSEN (fixed by the commit of this rule, before the choice was made and
# before any session-11 take was rendered): on the tuning takes only (VZ_TUNE=1 below with
# TAKES="tune gtune look-1 look-2 look-3 look-4 look-5 look-6 train-1 train-2":
# scripts/fit-takes, bench.d/fusion_takes, make-take's tune), per camera the value of
# VZ_LAMBDAS (0 0.1 0.25 0.5) or 1 (today) of lowest pooled all-frames fused Avd; that value
# becomes VZ_COLOUR / VZ_RGBD below (1 for RGB-D = no RGB-D change is tested), recorded in a
# later commit before any session-11 take is scored.
# CHOSEN (VZ_TUNE=1 on the ten tuning takes at 39a4433, fronts from HEAD's programs; pooled
# all-frames fused Avd cm, lambda_z 1 / 0.5 / 0.25 / 0.1 / 0): colour 0.2333 / 0.2294 /
# 0.2268 / 0.2253 / 0.2244 (lower on 9 of 10 takes at 0, look-6 +0.001; clear 0.2295 ->
# 0.2202, visual-only 0.2708; blending 0.2344) -> VZ_COLOUR = 0; RGB-D 0.1684 / 0.1697 /
# 0.1714 / 0.1743 / 0.1791 (worse at every lambda_z < 1: with depth the fit's z is seen) ->
# VZ_RGBD = 1, no RGB-D change tested. Recorded before any session-11 take was scored.
# RESULT (2026-12-17 08:05, c7e823f, fronts from the programs at a739dfd; 3098 frames, 2678
# clear, 420 occluded): FAILED, not adopted. Colour pooled all-frames fused Avd 0.2363 ->
# 0.2316 cm (lower: 1 holds), clear 0.2346 against visual-only 0.2609 (2 holds), but
# n11-gcathy 0.3128 -> 0.3230, +0.0102 cm (3 fails by 0.0002). Per take (today -> lambda_z 0):
# n11-acathy 0.2387 -> 0.2211, n11-gcathy 0.3128 -> 0.3230, n11b-gcathy 0.2857 -> 0.2780,
# n11b-acathy 0.1755 -> 0.1710, n11-awb 0.2190 -> 0.2131, n11-gb 0.2034 -> 0.1919, n11-g3cathy
# 0.2142 -> 0.2146; Cor 0.641 -> 0.647; occluded 0.2143 -> 0.2125 (visual-only 0.3085);
# silent 0.1671 -> 0.1724; naive blending 0.2321. On n11-gcathy (gestural, yaw to +-25 deg)
# visual-only 0.2969 beats both fused variants: there the database's frames, which lambda_z 0
# leans on more, fit the speaker worse than the colour fit itself. lipregress --v-z-weight
# stays an option (default 1), out of --tuned --no-depth. RGB-D (unchanged): fused 0.1561,
# visual-only 0.1740. lipregress CPU 0.30-0.54 ms a frame at lambda_z 0 (0.28-0.41 without;
# loaded machine), start-up +1.2-1.6 s CPU and +140 MB for the weighted index.
# Afterwards (information, not a second decision on the same takes): with mlfit's colour-only
# output map on (0b31d9d, the visual fit's session-11 default, decided on the n11v- takes),
# the same seven takes' colour fronts remade: --tuned --no-depth 0.2241 cm, lambda_z 0
# 0.2221 (clear 0.2267 -> 0.2242, visual-only 0.2384), n11-gcathy +0.0153, n11b-gcathy
# +0.0040, n11-g3cathy +0.0052, the other four lower: the better colour fit leaves less for
# the depth-blind term to gain.
# THE RULE (committed before any of the seven session-11 takes below was rendered):
# --v-z-weight VZ_COLOUR enters lipregress --tuned --no-depth only if, on the seven takes
# n11-acathy n11-gcathy n11b-gcathy n11b-acathy n11-awb n11-gb n11-g3cathy,
#   1. pooled (frame-weighted) colour all-frames fused Avd with it is lower than today's
#      --tuned --no-depth;
#   2. pooled colour clear-frame fused Avd with it is no higher than colour visual-only's
#      (lipregress --visual-only --tuned);
#   3. no take's colour all-frames fused Avd is more than 0.01 cm higher with it.
# An RGB-D change (only when VZ_RGBD != 1) under its own rule on the same takes: pooled RGB-D
# all-frames Avd lower than --tuned's, RGB-D clear no higher than RGB-D visual-only's, no take
# more than 0.01 cm higher.
#
# Fronts: `kinect-grab --replay | facemark | mlfit [--no-depth] --drop-input | plp-extract |
# dnn-pspp` (RGB-D as rendered; colour-only from the H.264 take.mp4 with the take's fov), the
# programs' defaults, made here once (KEEP_FRONTS=1 reuses them) or copied from FRONTS_FROM
# (a directory of TAKE-CAMERA.front files) when there.
# Variants per camera (lipregress options; each | compose | aveval against the take's truth):
#   tuned   --tuned (colour: --tuned --no-depth)            vz  the same + --v-z-weight L
#   visual  --visual-only --tuned   blend  --blend --tuned   audio  --audio-only --tuned
#   VZ_TUNE=1: vzL for every L of VZ_LAMBDAS (default "0 0.1 0.25 0.5") instead of vz
# Lines (one JSON object each):
#   fusion-vz          per camera x variant, pooled over TAKES: all / clear / occluded / silent
#                      [Avd cm, Cor], frames, occluded ratio to visual-only, lipregress ms per
#                      frame (the largest over TAKES, --stats: regression CPU)
#   fusion-vz-take     per take x camera: all / clear [Avd, Cor] of every variant
#   fusion-vz-decision the rule's conditions and verdict per camera (the seven takes only)
# Environment: TAKES (default the seven), VZ_COLOUR (0), VZ_RGBD (1), VZ_TUNE, VZ_LAMBDAS,
# VZ_WORK (build/bench/vz), KEEP_FRONTS, FRONTS_FROM, BIN, AVFACE_ROOT (the repository, for a
# copy run from elsewhere). Needs build/avdb/default.avdb and, to make fronts, the MediaPipe
# models. About 30 s a take and variant pair here once the fronts exist.
#
# SECOND ROUND (VZ_ROUND=2; lead, session 11, committed before any fusion figure on these takes
# was computed). Round 1 failed by 0.0002 cm over its per-take limit, on fronts from session
# 10's colour fit; since then mlfit's colour-only output map became the default (0b31d9d,
# bench.d/fit-colour11.sh), which changes the colour FIT's lip vector the rule is about.
# HYPOTHESIS unchanged, lambda_z unchanged (0, chosen on the tuning takes above; not re-tuned).
# TAKES: the eight session-11 takes no fusion figure has been computed on: n11v-acathy
# n11v-gcathy n11vb-gcathy n11vb-acathy n11v-g2cathy (they decided the colour output map, a
# visual-fit change, and are spent for visual decisions only) and n11w-acathy n11w-gcathy
# n11wb-gcathy (they decided nothing: the c^v retrain they scored failed and changed nothing),
# all on the current defaults (the colour output map on).
# THE RULE: the same three conditions as round 1, on these eight takes: --v-z-weight 0 enters
# lipregress --tuned --no-depth only if pooled colour all-frames fused Avd is lower than
# --tuned --no-depth's, pooled colour clear fused Avd is no higher than colour visual-only's,
# and no take's colour all-frames Avd is more than 0.01 cm higher. Printed as
# fusion-vz-decision with "round": 2.
# RESULT, round 2 (lead, 2026-12-17 09:00, `VZ_ROUND=2`, at 74aa0d5): PASSED. Colour pooled
# all-frames fused Avd 0.2044 -> 0.2014 cm (Cor 0.675 -> 0.660), clear 0.2014 vs visual-only
# 0.2247; per take -0.0194 n11v-acathy, +0.0057 n11v-gcathy, -0.0035 n11vb-gcathy, -0.0084
# n11vb-acathy, +0.0070 n11v-g2cathy, -0.0108 n11w-acathy, +0.0069 n11w-gcathy, -0.0011
# n11wb-gcathy. Occluded 0.2015 -> 0.2013 (ratio to visual-only 0.70). RGB-D unchanged: fused
# 0.1586 / 0.812, visual-only 0.1742, audio-only 0.2282 / 0.552. --v-z-weight 0 is in
# lipregress --tuned --no-depth since 90c3352.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
export OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
[ -s build/avdb/default.avdb ] ||
    { echo '{"name":"fusion-vz","skipped":"no database build/avdb/default.avdb (make avdb)"}'; exit 0; }
W=${VZ_WORK:-build/bench/vz}
mkdir -p "$W"
SEVEN="n11-acathy n11-gcathy n11b-gcathy n11b-acathy n11-awb n11-gb n11-g3cathy"
EIGHT="n11v-acathy n11v-gcathy n11vb-gcathy n11vb-acathy n11v-g2cathy n11w-acathy n11w-gcathy n11wb-gcathy"
ROUND=${VZ_ROUND:-1}
[ "$ROUND" = 2 ] && SEVEN=$EIGHT  # the deciding set of this round
read -r -a takes <<<"${TAKES:-$SEVEN}"
VZC=${VZ_COLOUR:-0} VZR=${VZ_RGBD:-1}
take_dir() {
    case $1 in n10-* | n10b-*) echo "build/fusion10/takes/$1" ;;
    n11-* | n11b-*) echo "build/fusion11/takes/$1" ;;
    n11v-* | n11vb-* | n11w-* | n11wb-*)
        [ "$ROUND" = 2 ] || { echo "error: $1 is a visual fit's deciding take (VZ_ROUND=2 only)" >&2; exit 2; }
        echo "build/fusion11/takes/$1" ;;
    gtune) echo build/fusion/takes/gtune ;; look-1 | look-4) echo "build/fit8/takes/$1" ;;
    look-* | train-* | cathy-tune) echo "build/bench/vz-takes/$1" ;;
    *) echo "build/bench/takes/$1" ;; esac
}
make_take() {  # TAKE DIR: render it when missing
    [ -s "$2/truth.frames" ] && return 0
    case $1 in
    gtune) TAKE_BIN=$B scripts/bench.d/fusion_takes gtune "$2" >&2 ;;
    look-* | train-* | cathy-tune) BIN=$B scripts/fit-takes "$1" "$2" >&2 ;;
    *) TAKE_BIN=$B scripts/make-take "$1" "$2" >&2 ;;
    esac
}
if [ "${VZ_TUNE:-0}" = 1 ]; then
    read -r -a lambdas <<<"${VZ_LAMBDAS:-0 0.1 0.25 0.5}"
    vzv=(); for l in "${lambdas[@]}"; do vzv+=("vz$l"); done
else
    vzv=(vz)
fi
variants=(tuned "${vzv[@]}" visual blend audio)
variant_opts() {  # VARIANT CAMERA
    local nd=() l
    [ "$2" = colour ] && nd=(--no-depth)
    case $1 in
    tuned) echo --tuned "${nd[@]}" ;;
    vz) l=$VZR; [ "$2" = colour ] && l=$VZC; echo --tuned "${nd[@]}" --v-z-weight "$l" ;;
    vz*) echo --tuned "${nd[@]}" --v-z-weight "${1#vz}" ;;
    visual) echo --visual-only --tuned ;; blend) echo --blend --tuned ;;
    audio) echo --audio-only --tuned ;;
    esac
}
for t in "${takes[@]}"; do
    dir=$(take_dir "$t")
    for cam in rgbd colour; do
        f=$W/$t-$cam.front
        if [ "${KEEP_FRONTS:-0}" = 1 ] && [ -s "$f" ]; then
            :
        elif [ -n "${FRONTS_FROM:-}" ] && [ -s "$FRONTS_FROM/$t-$cam.front" ]; then
            cp "$FRONTS_FROM/$t-$cam.front" "$f"
        else
            ls build/models/*.tflite >/dev/null 2>&1 ||
                { echo '{"name":"fusion-vz","skipped":"no MediaPipe models (scripts/fetch-face-models)"}'; exit 0; }
            make_take "$t" "$dir"
            src=("$B/kinect-grab" --replay "$dir") nd=()
            if [ $cam = colour ]; then
                src=("$B/kinect-grab" --replay "$dir/take.mp4" --fov "$(cat "$dir/fov.txt")")
                nd=(--no-depth)
            fi
            "${src[@]}" | "$B/facemark" | "$B/mlfit" "${nd[@]}" --drop-input | "$B/plp-extract" |
                "$B/dnn-pspp" >"$f.tmp"
            mv "$f.tmp" "$f"
        fi
        for v in "${variants[@]}"; do
            # vz on RGB-D is --tuned itself unless VZ_RGBD says otherwise
            [ "$v" = vz ] && [ $cam = rgbd ] && [ "$VZR" = 1 ] && { cp "$W/$t-$cam-tuned.json" "$W/$t-$cam-vz.json";
                cp "$W/$t-$cam-tuned.stats" "$W/$t-$cam-vz.stats"; continue; }
            # shellcheck disable=SC2046
            "$B/lipregress" $(variant_opts "$v" $cam) --stats <"$f" 2>"$W/$t-$cam-$v.stats" | "$B/compose" |
                "$B/aveval" --truth "$dir/truth.frames" --recording "$dir" --json >"$W/$t-$cam-$v.json"
        done
    done
done
python3 - "$W" "$VZC" "$VZR" "$SEVEN" "${variants[*]}" "$ROUND" "${takes[@]}" <<'PY'
import json, os, re, sys
sys.path.insert(0, os.path.join("scripts", "bench.d"))
from aveval_pool import load, pool
W, vzc, vzr, seven, V, rnd, takes = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4].split(), sys.argv[5].split(), int(sys.argv[6]), sys.argv[7:]
SEG = ("all", "clear", "occluded", "silent")
R = {(t, c, v): load(f"{W}/{t}-{c}-{v}.json") for t in takes for c in ("rgbd", "colour") for v in V}
def seg(d, s, k="avd_cm"):
    return (d.get(s) or {}).get(k)
def ms(t, c, v):
    try:
        m = re.search(r"([0-9.]+) ms per frame", open(f"{W}/{t}-{c}-{v}.stats").read())
    except OSError:
        return None
    return float(m.group(1)) if m else None
P = {}
for c in ("rgbd", "colour"):
    for v in V:
        P[c, v] = pool([R[t, c, v] for t in takes])
    for v in V:
        vo, so = seg(P[c, v], "occluded"), seg(P[c, "visual"], "occluded")
        mm = [x for x in (ms(t, c, v) for t in takes) if x is not None]
        print(json.dumps({"name": "fusion-vz", "camera": c, "variant": v,
                          "v_z_weight": (vzc if c == "colour" else vzr) if v == "vz" else v[2:] if v.startswith("vz") else None,
                          "takes": takes,
                          "segments": {s: [seg(P[c, v], s), seg(P[c, v], s, "cor")] for s in SEG},
                          "frames": {s: seg(P[c, v], s, "frames") for s in SEG},
                          "occluded_ratio_to_visual": round(vo / so, 3) if vo is not None and so else None,
                          "lipregress_ms_per_frame_max": max(mm) if mm else None}))
    for t in takes:
        print(json.dumps({"name": "fusion-vz-take", "take": t, "camera": c,
                          **{v: {s: [seg(R[t, c, v], s), seg(R[t, c, v], s, "cor")] for s in ("all", "clear")}
                             for v in V}}))
if sorted(takes) == sorted(seven) and "vz" in V:
    for c, lam in (("colour", vzc), ("rgbd", vzr)):
        if c == "rgbd" and float(lam) == 1:
            continue
        z, tu, vi = P[c, "vz"], P[c, "tuned"], P[c, "visual"]
        c1 = seg(z, "all") < seg(tu, "all")
        c2 = seg(z, "clear") <= seg(vi, "clear")
        inc = {t: round(seg(R[t, c, "vz"], "all") - seg(R[t, c, "tuned"], "all"), 4) for t in takes}
        c3 = max(inc.values()) <= 0.01
        print(json.dumps({"name": "fusion-vz-decision", "round": rnd, "camera": c, "v_z_weight": lam, "takes": takes,
                          "rule": f"--v-z-weight {lam} enters --tuned{' --no-depth' if c == 'colour' else ''} only if, pooled "
                                  f"over the {len(takes)} takes, all-frames Avd < today's, clear-frame Avd <= visual-only's, and no "
                                  "take's all-frames Avd is more than 0.01 cm above today's",
                          "all": {"vz": seg(z, "all"), "tuned": seg(tu, "all")},
                          "clear": {"vz": seg(z, "clear"), "visual": seg(vi, "clear")},
                          "all_lower": c1, "clear_no_worse_than_visual": c2,
                          "per_take_increase_cm": inc, "no_take_worse_than_0.01": c3,
                          "adopt": c1 and c2 and c3}))
PY
