# Sourced by the colour-only front decisions (colour-front13.sh, colour-front14.sh; not a
# benchmark itself: scripts/bench runs bench.d/*.sh only). The caller sets B, BD (programs,
# build dir), the arrays fm_cand and ml_cand (the candidate's facemark and mlfit options), and
# optionally fm_base and ml_base (the base's; unset = none: the plain mesh), and has sourced
# takes.bash (take_dir).

# colour_front_fit VARIANT SOURCE... > FIT stream (AUDIO kept): facemark | mlfit --no-depth,
# with the candidate's options for VARIANT cand, the base's (fm_base, ml_base; none if unset)
# for base.
colour_front_fit() {
    local v=$1; shift
    local fo=() mo=(--no-depth)
    if [ "$v" = cand ]; then
        fo=("${fm_cand[@]}"); mo+=("${ml_cand[@]}")
    else
        fo=(${fm_base[@]+"${fm_base[@]}"}); mo+=(${ml_base[@]+"${ml_base[@]}"})
    fi
    "$@" 2>/dev/null | "$B/facemark" ${fo[@]+"${fo[@]}"} | "$B/mlfit" "${mo[@]}" --drop-input
}

# colour_front_takes NAME W MEASURED TAKE...: per take and variant (base, cand), colour-only from
# the H.264 take.mp4: the FIT scored by test_fit --frames and fit_summary.py (with MEASURED=1
# also against test_fit --mouth-hidden's measured occlusion label, kept in W/TAKE.mh), the same
# stream through plp-extract | dnn-pspp | lipregress --tuned --no-depth (and --visual-only
# --tuned) | compose scored by aveval; one NAME-take JSON line each, also in W/TAKE-VARIANT.json
# (W/TAKE-VARIANT.pf keeps test_fit's per-frame rows).
colour_front_takes() {
    local name=$1 W=$2 measured=$3 t v m dir occ f mh
    shift 3
    for t in "$@"; do
        dir=$(take_dir "$t")
        occ=$(awk '$1 == "occlude" {printf "%s%s:%s", s, $2, $3; s = ","}' "$dir/recording.txt")
        mh=-
        if [ "$measured" = 1 ]; then
            mh=$W/$t.mh
            [ -s "$mh" ] || { "$BD/tests/test_fit" --mouth-hidden "$dir" >"$mh.tmp" && mv "$mh.tmp" "$mh"; }
        fi
        for v in base cand; do
            f=$W/$t-$v
            colour_front_fit $v "$B/kinect-grab" --replay "$dir/take.mp4" --fov "$(cat "$dir/fov.txt")" >"$f.fit"
            "$BD/tests/test_fit" --frames "$dir" "$f.fit" "$occ" >"$f.pf"
            "$B/plp-extract" <"$f.fit" | "$B/dnn-pspp" --model data/acoustic.model >"$f.front"
            for m in fused visual; do
                local mo=(--tuned --no-depth); [ $m = visual ] && mo=(--visual-only --tuned)
                "$B/lipregress" "${mo[@]}" <"$f.front" | "$B/compose" |
                    "$B/aveval" --truth "$dir/truth.frames" --recording "$dir" --json >"$f-$m.aveval"
            done
            python3 scripts/bench.d/fit_summary.py "$f.pf" "$name-take" 0 "$occ" - "$mh" |
                python3 -c '
import json, sys
sys.path.insert(0, "scripts/bench.d")
import aveval_pool
j = json.load(sys.stdin)
j.update(take=sys.argv[1], variant=sys.argv[2])
for m in ("fused", "visual"):
    a = aveval_pool.load(sys.argv[3] + "-" + m + ".aveval")
    for seg in ("all", "clear", "occluded"):
        s = a.get(seg, {})
        j["%s_%s_avd_cm" % (m, seg)] = s.get("avd_cm")
        j["%s_%s_frames" % (m, seg)] = s.get("frames", 0)
    j[m + "_all_cor"] = a.get("all", {}).get("cor")
print(json.dumps(j))' "$t" $v "$f" | tee "$f.json"
            rm -f "$f.fit" "$f.front"
        done
    done
}

# colour_front_rest NAME W: the neutral-at-rest take of fit-rest.sh (seed 5203), colour-only,
# both variants: one NAME-rest line each (rest_weights.py), also in W/rest-VARIANT.json.
colour_front_rest() {
    local name=$1 W=$2 v rec fov
    . scripts/bench.d/rest-take.bash
    rec=$W/rest
    fov=$(rest_take "$rec")
    for v in base cand; do
        colour_front_fit $v "$B/kinect-grab" --replay "$rec/take.mp4" --fov "$fov" >"$W/rest-$v.fit"
        "$BD/tests/test_fit" --frames "$rec" "$W/rest-$v.fit" >"$W/rest-$v.pf"
        "$B/framecat" --json --only FIT "$W/rest-$v.fit" >"$W/rest-$v.fitjson"
        python3 scripts/bench.d/rest_weights.py "$W/rest-$v.pf" "$W/rest-$v.fitjson" "$name-rest" "$v" | tee "$W/rest-$v.json"
        rm -f "$W/rest-$v.fit" "$W/rest-$v.fitjson"
    done
}
