#!/usr/bin/env bash
# Fusion benchmarks (issue 9; paper Sec. 6.1, Tables 1-3): the whole online pipeline on
# held-out takes (scripts/make-take: actors, voices and sentences not in the database), RGB-D
# as rendered and colour-only as a webcam delivers it (H.264), scored by bin/aveval against
# the takes' ground truth per segment (all, clear, occluded, silent, extreme pose).
# Lines (one JSON object each):
#   fusion-mode      per camera x mode (lipregress --tuned = greedy, K 40, the KNN mean of
#                    40, 20 ms smoothing, the paper's beta (session 7: the beta rule is out)
#                    weighed by the lips' agreement with the audio, --v-trust 5000
#                    --v-trust-mix (session 9; colour: --tuned --no-depth, the plain
#                    factor without the mix, session 10, bench.d/fusion-camtrust.sh); the
#                    paper's greedy (lipregress's defaults), DP and full search; audio-only with
#                    both; visual-only, visual KNN, naive blending), frame-weighted over the
#                    takes, per segment: Avd (cm), Cor
#   fusion-take      the same per take (fused greedy and visual-only)
#   fusion-acoustic  Table 2: fused greedy with the causal vs the two-sided acoustic model
#   fusion-table1    Table 1: the paper's greedy vs DP vs full search (RGB-D and colour):
#                    Avd, Cor, AvE, greedy's Avd over DP's (target <= 1.10)
#   fusion-lag       lipregress --tuned --audio-lag 0 vs 20 ms (the live low-latency mode):
#                    what matching the PSPP 20 ms before the FIT costs, RGB-D, per segment
#   fusion-relax     lipregress --tuned vs --tuned --silence-relax 100 (not in --tuned: it
#                    helps on the database's coarticulation model, hurts on the alt- takes'
#                    gestural one), RGB-D, fused and audio-only, per take
#   fusion-speed     lipregress ms per frame at the database's N, KD-trees vs full search;
#                    the whole pipeline's frames/s on a 640x480 colour take; the load average
#                    when measured (re-run alone: FUSION_PARTS=speed scripts/bench.d/fusion.sh)
#   fusion-adapt     per camera: --tuned with and without --adapt (all, clear, occluded, silent
#                    Avd/Cor; occluded ratio to visual-only, target <= 0.5), audio-only with and
#                    without, blending, and per take (adaptation must win on every take)
#   fusion-beta      (part beta) per camera: --tuned with the paper's beta (norule) and with
#                    the beta rule --beta-power 2 --beta-scale 3.3 (rule), and visual-only:
#                    all/clear/occluded/silent Avd, Cor, pooled and per take
#   fusion-beta-decision  which beta variant may be in --tuned: norule, rule (always), depth
#                    (the rule only without depth, RGB-D norule + colour rule); eligible =
#                    no worse than the paper's beta on all frames with each camera and clear
#                    frames no worse than visual-only with each camera (pooled over TAKES)
#   fusion-pause     (part pause) per camera: --tuned and --audio-only
#                    --tuned without a pause model (off), with --silence-relax 30 (relax30) and
#                    with the database's damped shape --silence-relax 90 --silence-relax-damped
#                    (damped90), --pause-mean (pmean: the database's mean mouth m(L) at the same
#                    time L into its pauses instead of w = 0) and --pause-mean with damped90
#                    (pmean-d90): pooled segments and per take (a pause model goes in --tuned
#                    only if it wins on every held-out take)
#   fusion-knn       (part knn; session 8) per camera: --tuned's K 20 / mean of the 10 best
#                    (k20av10) against K 40 / mean of the 40 best (k40av40, chosen on tune and
#                    gtune), fused and audio-only, pooled segments and per take, and visual-only
#                    for the clear-frame condition
#   fusion-trust     (part trust; session 9) per camera: session 8's --tuned (-K 40 --average
#                    40 --smooth 20: tuned) against it with --v-trust 5000 (vtrust)
#                    (beta x min(1, S / O): the lips' running agreement with the audio's
#                    database frames; chosen on tune, gtune, look-1, look-4), against
#                    --v-trust 5000 --v-trust-mix (vtmix: beta x (c^v + (1 - c^v) f), the
#                    second round after vtrust failed on n9; --tuned since it passed on
#                    n9b), and visual-only,
#                    naive blending and audio-only for comparison: pooled all / clear /
#                    occluded / silent Avd, Cor, per take, and the --v-trust factor per take
#   fusion-trust-decision  the rule fixed before the n9- (vtrust) and n9b- (vtmix) takes were
#                    scored: a candidate goes in --tuned only if, pooled over TAKES, colour
#                    all-frames Avd is lower than
#                    --tuned's, RGB-D all-frames Avd is at most 0.002 cm above --tuned's, and
#                    clear-frame Avd is no worse than visual-only's with each camera
#   fusion-grid      the real GRID clips: audio-only vs visual-only lip opening, Pearson r
#                    (open_r; open_r_adapt with --adapt)
#   fusion-audio     why audio-only is weak (RGB-D takes, MOUTH frames scored directly):
#                    the real PSPP against oracle PSPP made from the take's true phones (one-hot
#                    phone state, each phone split in thirds), the same with the silent frames'
#                    truth pasted in (what audio cannot see), and the lag of the best
#                    cross-correlation of the audio-only lip opening with the true one
# Needs build/avdb/default.avdb (made here by `make avdb` when missing, a few minutes) and the
# MediaPipe models. About 15 minutes here on 2 cores after the takes exist (first run: +4 min).
# Environment:
#   TAKES="awb-hand cathy-box awb-far"   held-out takes (scripts/make-take names; never `tune`);
#                    also held out: alt-hand alt-box (make-take) and the session-7 takes
#                    n7-hand n7-gbox n7-gfar n7-cbox (bench.d/fusion_takes, build/fusion7/takes)
#                    and session 8's n8-scot n8-gcathy n8-far (make-take, build/fusion8/takes)
#                    and session 9's n9-mid n9-gcathy n9-dim and its second round's n9b-lanc
#                    n9b-gcathy n9b-gdim (make-take, build/fusion9/takes) and session 10's
#                    n10-acathy n10-gcathy n10-nyc n10-awb n10b-acathy n10b-gcathy
#                    n10b-g2cathy (make-take, build/fusion10/takes; they decided mlfit's
#                    identity refit, bench.d/fit-idclosed.sh, and lipregress --no-depth) and
#                    session 11's n11-acathy n11-gcathy n11b-gcathy n11b-acathy n11-awb n11-gb
#                    n11-g3cathy (the fusion's deciding set) and n11v-acathy n11v-gcathy
#                    n11vb-gcathy n11vb-acathy n11v-g2cathy (the visual fit's) and n11w-acathy
#                    n11w-gcathy n11wb-gcathy (the second visual round's) (make-take,
#                    build/fusion11/takes); session 12's n12-rp n12-029 n12-acathy n12-gcathy
#                    n12b-gcathy n12-awb (facemark --refine-lips's deciding set, build/fusion12/takes)
#                    and session 13's n13-lanf n13-wmdf n13-acathy n13-gcathy n13b-acathy n13-nycf
#                    (the colour-front13 deciding set) and n13c- (the RGB-D c^v one), build/fusion13/takes
#   FUSION_PARTS="modes acoustic lag speed grid audio"   which parts to run (also: beta,
#                    pause, knn, trust; lines printed
#                    only for the parts run: FUSION_PARTS=speed is the speed line alone)
#   FUSION_WORK=build/bench/fusion   work directory; KEEP_FRONTS=1 reuses its saved streams
#                    up to lipregress (TAKE-CAMERA.front) when they exist (default: remade)
#   FUSION_MODES="tuned audio-only ..."   the modes part's lipregress modes (default all 12)
#   FUSION_ENSEMBLE=FILE[,FILE...]   (issue 16, session 18) the pipeline's PSPP from
#                    dnn-pspp --ensemble FILE... --ensemble-silence first (data/acoustic.model
#                    and these), the database built the same way (scripts/build-avdb
#                    ENSEMBLE=..., OUT=build/avdb-ensemble); give its own FUSION_WORK. Table 2's
#                    two-sided front stays a single model
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
export OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
ens=${FUSION_ENSEMBLE:-}
avdb_out=build/avdb
[ -z "$ens" ] || avdb_out=build/avdb-ensemble
db=$avdb_out/default.avdb
# the causal model's PSPP options (a single model, or the ensemble with its silence)
pspp_ens=()
[ -z "$ens" ] || pspp_ens=(--ensemble "$ens" --ensemble-silence first)
# (re)builds it when missing or made with another acoustic/face model; quick when up to date.
# FUSION_NO_AVDB=1: never build: the database must exist (a shared machine where a rebuild
# would race other work; the run stops with an error line instead)
if [ "${FUSION_NO_AVDB:-0}" = 1 ]; then
    [ -s "$db" ] || { echo '{"name":"fusion","error":"no database and FUSION_NO_AVDB=1"}'; exit 0; }
else
    OUT=$avdb_out ENSEMBLE=$ens scripts/build-avdb >&2
fi
[ -s build/models/face_landmark.tflite ] || ls build/models/*.tflite >/dev/null 2>&1 ||
    { echo '{"name":"fusion","error":"no MediaPipe models (scripts/fetch-face-models)"}'; exit 0; }
W=${FUSION_WORK:-build/bench/fusion}
mkdir -p "$W"
read -r -a takes <<<"${TAKES:-awb-hand cathy-box awb-far}"
read -r -a parts <<<"${FUSION_PARTS:-modes acoustic lag speed grid audio}"
part() { local p; for p in "${parts[@]}"; do [ "$p" = "$1" ] && return 0; done; return 1; }
# take_dir TAKE (bench.d/takes.bash): where a take lives, one directory per session's held-out set
. scripts/bench.d/takes.bash
heldout_takes_ready fusion "${takes[@]}" || exit 0

# front TAKE CAMERA [DNN-MODEL]: the stream up to lipregress (PSPP + FIT), saved once per run.
front() {
    local t=$1 cam=$2 model=${3:-data/acoustic.model} dir
    dir=$(take_dir "$1")
    local src=("$B/kinect-grab" --replay "$dir") fit=() mark=(--refine-lips) po=()
    if [ "$model" = data/acoustic.model ]; then po=("${pspp_ens[@]}"); fi
    if [ "$cam" = colour ]; then
        src=("$B/kinect-grab" --replay "$dir/take.mp4" --fov "$(cat "$dir/fov.txt")")
        fit=(--no-depth)
    fi
    # the attention mesh's refined lips: RGB-D since session 12 (bench.d/fit-refine12.sh),
    # colour-only since session 14 (bench.d/colour-front14.sh)
    "${src[@]}" | "$B/facemark" "${mark[@]}" | "$B/mlfit" "${fit[@]}" --drop-input | "$B/plp-extract" |
        "$B/dnn-pspp" --model "$model" "${po[@]}"
}
# front_to FILE TAKE CAMERA [MODEL]: front into FILE unless KEEP_FRONTS=1 and it exists, or
# this run made it already (several parts share one front)
declare -A made_front=()
front_to() {
    local out=$1; shift
    [ -n "${made_front[$out]:-}" ] && return 0
    made_front[$out]=1
    [ "${KEEP_FRONTS:-0}" = 1 ] && [ -s "$out" ] && return 0
    front "$@" >"$out"
}
# tuned: lipregress --tuned, what scripts/demo and scripts/live run (greedy, output = mean of
# the 10 best candidates of Eq. 3, 20 ms causal smoothing: chosen on the `tune` take, not on
# these); paper/dp/full-search: Sec. 5.3 exactly (lipregress's defaults, = --paper); audio-only
# and the single-mode comparisons with --tuned, audio-only-paper as the paper.
# tuned-adapt, audio-only-adapt, blend-adapt: the same with --adapt (the per-user map of the
# audio half; off by default and not in --tuned).
# The colour camera's FIT comes from mlfit --no-depth, and lipregress is told so with
# --no-depth: --tuned's fused mode then takes the plain --v-trust factor (session 10).
nd() { if [ "${1:-}" = colour ]; then echo --no-depth; fi; }
# FUSION_MODES="tuned audio-only visual-only": only those (the lines of the others then score
# no frames); default all
all_modes="tuned paper dp audio-only audio-only-paper visual-only visual-knn blend full-search"
all_modes+=" tuned-adapt audio-only-adapt blend-adapt"
read -r -a modes <<<"${FUSION_MODES:-$all_modes}"
mode_opts() {  # MODE [CAMERA]
    case $1 in
    tuned) echo --tuned $(nd "${2:-}") ;; paper) echo --paper ;; audio-only-paper) echo --audio-only --paper ;;
    dp) echo --dp ;; full-search) echo --full-search --paper ;;
    tuned-adapt) echo --tuned --adapt $(nd "${2:-}") ;; *-adapt) echo "--${1%-adapt} --tuned --adapt" ;;
    *) echo "--$1 --tuned" ;;
    esac
}
# aveval_json TAKE OUT: a FACE stream on stdin scored against the take's truth
aveval_json() {
    local dir; dir=$(take_dir "$1")
    "$B/aveval" --truth "$dir/truth.frames" --recording "$dir" --json >"$2"
}
for t in "${takes[@]}"; do
    if part modes || part lag || part speed; then
        for cam in rgbd colour; do front_to "$W/$t-$cam.front" "$t" "$cam"; done
    fi
    part modes || continue
    for cam in rgbd colour; do
        for m in "${modes[@]}"; do
            # shellcheck disable=SC2046
            # --dp writes its MOUTH frames at END: compose then waits for them (offline)
            cw=(); [ "$m" = dp ] && cw=(--max-wait-ms 1000000)
            "$B/lipregress" --db "$db" $(mode_opts "$m" "$cam") --stats <"$W/$t-$cam.front" 2>"$W/$t-$cam-$m.stats" |
                "$B/compose" "${cw[@]}" | aveval_json "$t" "$W/$t-$cam-$m.json"
        done
    done
done
# Table 2: the same fused pipeline (the paper's greedy) with the two-sided (+-5 frames
# lookahead) acoustic model; the causal side is the modes part's `paper` (run here if not).
if part acoustic; then
    for t in "${takes[@]}"; do
        front_to "$W/$t-rgbd-2s.front" "$t" rgbd data/acoustic-two-sided.model
        "$B/lipregress" --db "$db" --paper <"$W/$t-rgbd-2s.front" | "$B/compose" | aveval_json "$t" "$W/$t-rgbd-twosided.json"
        if ! part modes; then
            front_to "$W/$t-rgbd.front" "$t" rgbd
            "$B/lipregress" --db "$db" --paper <"$W/$t-rgbd.front" | "$B/compose" | aveval_json "$t" "$W/$t-rgbd-paper.json"
        fi
    done
fi
# The live low-latency mode: the FIT at t matched with the PSPP at or before t - 20 ms.
if part lag; then
    for t in "${takes[@]}"; do
        for lag in 0 20; do
            "$B/lipregress" --db "$db" --tuned --audio-lag "$lag" <"$W/$t-rgbd.front" | "$B/compose" |
                aveval_json "$t" "$W/$t-rgbd-lag$lag.json"
        done
        for m in "" --audio-only; do
            "$B/lipregress" --db "$db" --tuned $m --silence-relax 100 <"$W/$t-rgbd.front" | "$B/compose" |
                aveval_json "$t" "$W/$t-rgbd-relax$m.json"
            "$B/lipregress" --db "$db" --tuned $m <"$W/$t-rgbd.front" | "$B/compose" |
                aveval_json "$t" "$W/$t-rgbd-norelax$m.json"
        done
    done
fi

# The beta rule (session 7's question): --tuned with the paper's beta (--beta-power 1
# --beta-scale 2.7) and with the rule (--beta-power 2 --beta-scale 3.3), both cameras, and
# visual-only for the clear-frame condition; whatever --tuned itself does at the time.
if part beta; then
    for t in "${takes[@]}"; do
        for cam in rgbd colour; do
            front_to "$W/$t-$cam.front" "$t" "$cam"
            for v in norule rule; do
                o=(--tuned $(nd "$cam") --beta-power 1 --beta-scale 2.7)
                [ $v = rule ] && o=(--tuned $(nd "$cam") --beta-power 2 --beta-scale 3.3)
                "$B/lipregress" --db "$db" "${o[@]}" <"$W/$t-$cam.front" | "$B/compose" |
                    aveval_json "$t" "$W/$t-$cam-beta-$v.json"
            done
            "$B/lipregress" --db "$db" --visual-only --tuned <"$W/$t-$cam.front" | "$B/compose" |
                aveval_json "$t" "$W/$t-$cam-beta-visual.json"
        done
    done
fi
# The pause model of the audio half (session 7): --tuned and --audio-only --tuned, off and
# with each pause variant: relax30 = --silence-relax 30 (first order, 30 ms: chosen on tune and
# gtune's audio-only at 100 Hz, where 20-40 ms won on both and 100 ms or the damped shape lost
# on gtune's gestural speech), damped90 = --silence-relax 90
# --silence-relax-damped (the second-order shape and time constant measured on the
# database's own pauses, bench.d/fusion-pause.sh); session 8: pmean = --pause-mean (the
# database's mean mouth at the same time into its pauses instead of w = 0) and pmean-d90 =
# --pause-mean with damped90's relaxation onto it.
pause_variants=(off relax30 damped90 pmean pmean-d90)
pause_opts() {
    case $1 in off) ;; relax30) echo --silence-relax 30 ;;
    damped90) echo --silence-relax 90 --silence-relax-damped ;;
    pmean) echo --pause-mean ;;
    pmean-d90) echo --pause-mean --silence-relax 90 --silence-relax-damped ;; esac
}
if part pause; then
    for t in "${takes[@]}"; do
        for cam in rgbd colour; do
            front_to "$W/$t-$cam.front" "$t" "$cam"
            for m in tuned audio-only; do
                mo=(--tuned $(nd "$cam")); [ $m = audio-only ] && mo=(--audio-only --tuned)
                for pv in "${pause_variants[@]}"; do
                    # shellcheck disable=SC2046
                    "$B/lipregress" --db "$db" "${mo[@]}" $(pause_opts "$pv") <"$W/$t-$cam.front" | "$B/compose" |
                        aveval_json "$t" "$W/$t-$cam-pause-$m-$pv.json"
                done
            done
        done
    done
fi

# Session 8's KNN mean: --tuned's K 20 and mean of the 10 best against K 40 and the mean of
# the 40 best (both with --tuned's 20 ms smoothing; chosen on tune and gtune), with --stats for
# the cost of 2K = 80 candidates.
knn_variants=(k20av10 k40av40)
knn_opts() { case $1 in k20av10) echo --average 10 --smooth 20 ;; k40av40) echo -K 40 --average 40 --smooth 20 ;; esac; }
if part knn; then
    for t in "${takes[@]}"; do
        for cam in rgbd colour; do
            front_to "$W/$t-$cam.front" "$t" "$cam"
            for m in fused audio-only; do
                mo=(); [ $m = audio-only ] && mo=(--audio-only)
                for kv in "${knn_variants[@]}"; do
                    # shellcheck disable=SC2046
                    "$B/lipregress" --db "$db" "${mo[@]}" $(knn_opts "$kv") --stats <"$W/$t-$cam.front" \
                        2>"$W/$t-$cam-knn-$m-$kv.stats" | "$B/compose" | aveval_json "$t" "$W/$t-$cam-knn-$m-$kv.json"
                done
            done
            "$B/lipregress" --db "$db" --visual-only --tuned <"$W/$t-$cam.front" | "$B/compose" |
                aveval_json "$t" "$W/$t-$cam-knn-visual.json"
        done
    done
fi

# Session 9's lip trust (part trust): --tuned with and without --v-trust 5000, and the single-
# mode baselines, each camera; --stats gives the factor on beta at the end of each take.
trust_variants=(tuned vtrust vtmix visual blend audio)
# (spelt out: since a0d7636 --tuned itself is vtmix; tuned = session 8's --tuned)
trust_opts() {
    case $1 in tuned) echo -K 40 --average 40 --smooth 20 ;;
    vtrust) echo -K 40 --average 40 --smooth 20 --v-trust 5000 ;;
    vtmix) echo -K 40 --average 40 --smooth 20 --v-trust 5000 --v-trust-mix ;;
    visual) echo --visual-only ;; blend) echo --blend --tuned ;; audio) echo --audio-only --tuned ;; esac
}
if part trust; then
    for t in "${takes[@]}"; do
        for cam in rgbd colour; do
            front_to "$W/$t-$cam.front" "$t" "$cam"
            for v in "${trust_variants[@]}"; do
                st=(); [ "$v" = visual ] || st=(--stats)
                # shellcheck disable=SC2046
                "$B/lipregress" --db "$db" $(trust_opts "$v") "${st[@]}" <"$W/$t-$cam.front" 2>"$W/$t-$cam-trust-$v.stats" |
                    "$B/compose" | aveval_json "$t" "$W/$t-$cam-trust-$v.json"
            done
        done
    done
fi

# The whole pipeline's speed on one colour take (facemark included), start-up included: the
# README's order (video stages first, mlfit dropping the images) and the paper's Fig. 2 order;
# lipregress's regression CPU ms per frame (--stats) on that take's stream at the database's N.
if part speed; then
t=${takes[0]} dir=$(take_dir "${takes[0]}")
fov=$(cat "$dir/fov.txt")
cut -d' ' -f1-3 /proc/loadavg >"$W/load.before"
for m in tuned paper dp full-search; do
    # shellcheck disable=SC2046
    "$B/lipregress" --db "$db" $(mode_opts "$m" colour) --stats <"$W/$t-colour.front" 2>"$W/speed-$m.stats" >/dev/null
done
s0=$(date +%s.%N)
"$B/kinect-grab" --replay "$dir/take.mp4" --fov "$fov" | "$B/facemark" --refine-lips | "$B/mlfit" --no-depth --drop-input |
    "$B/plp-extract" | "$B/dnn-pspp" "${pspp_ens[@]}" | "$B/lipregress" --db "$db" --tuned --no-depth | "$B/compose" | "$B/framecat" --count >"$W/pipeline.count"
s1=$(date +%s.%N)
"$B/kinect-grab" --replay "$dir/take.mp4" --fov "$fov" | "$B/plp-extract" | "$B/dnn-pspp" "${pspp_ens[@]}" | "$B/facemark" --refine-lips |
    "$B/mlfit" --no-depth | "$B/lipregress" --db "$db" --tuned --no-depth | "$B/compose" | "$B/framecat" --count >/dev/null
s2=$(date +%s.%N)
# start-up alone: the same programs on a stream with no frames but END
"$B/kinect-grab" --replay "$dir/take.mp4" --fov "$fov" | "$B/framecat" --only END >"$W/end.frames"
s3=$(date +%s.%N)
"$B/facemark" --refine-lips <"$W/end.frames" | "$B/mlfit" --no-depth | "$B/plp-extract" | "$B/dnn-pspp" "${pspp_ens[@]}" | "$B/lipregress" --db "$db" --tuned --no-depth |
    "$B/compose" >/dev/null
s4=$(date +%s.%N)
echo "$s0 $s1 $s2 $s3 $s4" >"$W/pipeline.time"
cut -d' ' -f1-3 /proc/loadavg >"$W/load.after"
nproc >"$W/nproc"
fi

# Real GRID clips (no 3D truth): audio-only vs visual-only lip opening.
shared=""
for d in "${AVFACE_SHARED:-}" "$root/../shared" /work/shared; do
    [ -n "$d" ] && [ -d "$d/av-real" ] && { shared=$d; break; }
done
: >"$W/grid.list"
if [ -n "$shared" ] && part grid; then
    for clip in "$shared"/av-real/*.mpg; do
        c=$(basename "$clip" .mpg)
        "$B/kinect-grab" --replay "$clip" | "$B/plp-extract" | "$B/dnn-pspp" "${pspp_ens[@]}" | "$B/facemark" --refine-lips |
            "$B/mlfit" --no-depth --drop-input >"$W/grid-$c.front"
        "$B/lipregress" --db "$db" --visual-only --tuned <"$W/grid-$c.front" >"$W/grid-$c.visual"
        "$B/lipregress" --db "$db" --audio-only --tuned <"$W/grid-$c.front" |
            "$B/aveval" --type mouth --reference "$W/grid-$c.visual" --json >"$W/grid-$c.json"
        "$B/lipregress" --db "$db" --audio-only --tuned --adapt <"$W/grid-$c.front" |
            "$B/aveval" --type mouth --reference "$W/grid-$c.visual" --json >"$W/grid-$c-adapt.json"
        echo "$c" >>"$W/grid.list"
    done
fi

# Why audio-only is weak: oracle PSPP from the true phones, the silent frames' truth pasted
# in, and the audio/mouth lag (MOUTH frames at 100 Hz from PSPP-only streams, scored directly).
cat >"$W/audio-diag.py" <<'PYEOF'
import bisect, json, struct, subprocess, sys
sys.path.insert(0, "tests")
from frames import frame, end
def frames_json(path, only=None):
    cmd = [sys.argv[2] + "/framecat", "--json"] + (["--only", only] if only else [])
    out = subprocess.run(cmd, stdin=open(path, "rb"), capture_output=True, text=True).stdout
    return [json.loads(l) for l in out.splitlines()]
mode, bindir, truth = sys.argv[1:4]
T = frames_json(truth)
labels = [(j["t_us"], j["t_us"] + j["duration_us"], j["name"]) for j in T if j["type"] == "LABEL"]
faces = [j for j in T if j["type"] == "FACE"]
ft = [j["t_us"] for j in faces]
def label_at(t):
    for s, e, n in labels:
        if s <= t < e:
            return s, e, n
    return None
out = sys.stdout.buffer
if mode == "oracle":  # oracle PSPP at the real PSPP frames' times
    pspp, classes = sys.argv[4], [l.strip() for l in open(sys.argv[5]) if l.strip()]
    idx = {c: i for i, c in enumerate(classes)}
    ts = [j["t_us"] for j in frames_json(pspp, "PSPP")]
    for seq, t in enumerate(ts):
        lab = label_at(t)
        name = "sil_2"
        if lab:
            s, e, n = lab
            name = "%s_%d" % (n, 1 + min(2, int(3 * (t - s) / max(1, e - s))))
        p = [0.0] * len(classes)
        p[idx.get(name, idx["sil_2"])] = 1.0
        sil = float(name.startswith("sil_"))
        out.write(frame("PSPP", seq, t, struct.pack("<fI", sil, len(p)) + struct.pack("<%df" % len(p), *p)))
    out.write(frame("END", len(ts), ts[-1], end(len(ts))))
elif mode == "paste-silent":  # MOUTH frames with the truth's w on frames inside a sil label
    M = frames_json(sys.argv[4], "MOUTH")
    for seq, j in enumerate(M):
        w = j["w_mouth"]
        lab = label_at(j["t_us"])
        if lab and lab[2] == "sil":
            w = faces[max(0, bisect.bisect_right(ft, j["t_us"]) - 1)]["w_exp"]
        out.write(frame("MOUTH", seq, j["t_us"], struct.pack("<fffII", j["c_audio"], j["c_visual"],
                        j["beta"], j["source"], len(w)) + struct.pack("<%df" % len(w), *w)))
    out.write(frame("END", len(M), M[-1]["t_us"], end(len(M))))
elif mode == "lag":  # lag (10 ms frames) of the best correlation of estimated vs true opening
    import csv, math
    rows = list(csv.DictReader(open(sys.argv[4])))
    a = [float(r["open_true_cm"]) for r in rows]; b = [float(r["open_est_cm"]) for r in rows]
    def r_at(l):
        x, y = (a[:len(a) - l], b[l:]) if l >= 0 else (a[-l:], b[:len(b) + l])
        mx, my = sum(x) / len(x), sum(y) / len(y)
        sxy = sum((u - mx) * (v - my) for u, v in zip(x, y))
        sxx = sum((u - mx) ** 2 for u in x); syy = sum((v - my) ** 2 for v in y)
        return sxy / math.sqrt(sxx * syy) if sxx > 0 and syy > 0 else 0.0
    best = max(range(-20, 21), key=r_at)
    print(json.dumps({"lag_frames": best, "r_at_lag": round(r_at(best), 3), "r_at_0": round(r_at(0), 3)}))
PYEOF
"$B/dnn-pspp" --classes >"$W/classes.txt"
part audio && for t in "${takes[@]}"; do
    [ -s "$W/$t-rgbd.front" ] || front_to "$W/$t-rgbd.front" "$t" rgbd
    truth=$(take_dir "$t")/truth.frames
    "$B/framecat" --only PSPP,END <"$W/$t-rgbd.front" >"$W/$t.pspp"
    python3 "$W/audio-diag.py" oracle "$B" "$truth" "$W/$t.pspp" "$W/classes.txt" >"$W/$t.oracle"
    for src in pspp oracle; do
        for cfg in paper tuned; do
            o=(--paper); [ $cfg = tuned ] && o=(--tuned)
            "$B/lipregress" --db "$db" --audio-only "${o[@]}" <"$W/$t.$src" >"$W/$t-$src-$cfg.mouth"
            "$B/aveval" --type mouth --truth "$truth" --json --csv "$W/$t-$src-$cfg.csv" \
                <"$W/$t-$src-$cfg.mouth" >"$W/$t-diag-$src-$cfg.json"
        done
    done
    python3 "$W/audio-diag.py" paste-silent "$B" "$truth" "$W/$t-pspp-tuned.mouth" |
        "$B/aveval" --type mouth --truth "$truth" --json >"$W/$t-diag-pspp-tuned-silent-truth.json"
    python3 "$W/audio-diag.py" lag "$B" "$truth" "$W/$t-pspp-tuned.csv" >"$W/$t-diag-lag.json"
done

python3 - "$W" "${parts[*]}" "${takes[@]}" <<'EOF'
import json, re, sys
W, parts, takes = sys.argv[1], sys.argv[2].split(), sys.argv[3:]
modes = ["tuned", "paper", "dp", "audio-only", "audio-only-paper", "visual-only", "visual-knn", "blend", "full-search",
         "tuned-adapt", "audio-only-adapt", "blend-adapt"]
sys.path.insert(0, "scripts/bench.d")
from aveval_pool import load, pool  # noqa: E402
def stats(path):
    try:  # a mode not run (FUSION_MODES) has no stats
        s = open(path).read()
    except OSError:
        s = ""
    ms = re.search(r"([0-9.]+) ms", s)
    ave = re.search(r"AvE[ =:]+([0-9.eE+-]+)", s)
    return (float(ms.group(1)) if ms else None, float(ave.group(1)) if ave else None)
def ratio(a, b):
    return round(a / b, 3) if a is not None and b else None
for cam in ("rgbd", "colour") if "modes" in parts else ():
    for m in modes:
        p = pool([load(f"{W}/{t}-{cam}-{m}.json") for t in takes])
        st = [stats(f"{W}/{t}-{cam}-{m}.stats") for t in takes]
        ms = [x[0] for x in st if x[0] is not None]
        ave = [x[1] for x in st if x[1] is not None]
        print(json.dumps({"name": "fusion-mode", "camera": cam, "mode": m, "takes": len(takes),
                          "segments": p, "lipregress_ms_per_frame": round(max(ms), 3) if ms else None,
                          "AvE": round(sum(ave) / len(ave), 4) if ave else None}))
    for t in takes:
        for m in ("tuned", "paper", "visual-only", "audio-only"):
            print(json.dumps({"name": "fusion-take", "take": t, "camera": cam, "mode": m,
                              "segments": load(f"{W}/{t}-{cam}-{m}.json")}))
    t1 = {m: pool([load(f"{W}/{t}-{cam}-{m}.json") for t in takes]).get("all") or {}
          for m in ("paper", "dp", "full-search")}
    ave = {}
    for m in ("paper", "dp", "full-search"):
        v = [stats(f"{W}/{t}-{cam}-{m}.stats")[1] for t in takes]
        ave[m] = round(sum(v) / len(v), 4) if v and None not in v else None
    print(json.dumps({"name": "fusion-table1", "camera": cam, "takes": takes,
                      "greedy": dict(t1["paper"], AvE=ave["paper"]),
                      "dp": dict(t1["dp"], AvE=ave["dp"]),
                      "full_search": dict(t1["full-search"], AvE=ave["full-search"]),
                      "greedy_over_dp_avd": ratio(t1["paper"].get("avd_cm"), t1["dp"].get("avd_cm")),
                      "target_greedy_over_dp_max": 1.10}))
def seg(p, s, k="avd_cm"):
    return (p.get(s) or {}).get(k)
# The issue's targets with and without --adapt, per camera: the fused (--tuned) result over
# all, clear and occluded frames, the occluded ratio to visual-only (target <= 0.5), and the
# naive blending it must match in colour; per take so that "wins on every take" can be read.
for cam in ("rgbd", "colour") if "modes" in parts else ():
    vis = pool([load(f"{W}/{t}-{cam}-visual-only.json") for t in takes])
    blend = pool([load(f"{W}/{t}-{cam}-blend.json") for t in takes])
    line = {"name": "fusion-adapt", "camera": cam, "takes": takes,
            "visual_only_occluded": seg(vis, "occluded"), "blend_all": seg(blend, "all"),
            "target_occluded_ratio_max": 0.5}
    for m, key in (("tuned", "without"), ("tuned-adapt", "with"),
                   ("audio-only", "audio_only_without"), ("audio-only-adapt", "audio_only_with")):
        p = pool([load(f"{W}/{t}-{cam}-{m}.json") for t in takes])
        line[key] = {s: [seg(p, s), seg(p, s, "cor")] for s in ("all", "clear", "occluded", "silent")}
        line[key]["occluded_ratio"] = ratio(seg(p, "occluded"), seg(vis, "occluded"))
    line["per_take_all"] = {t: {m: (load(f"{W}/{t}-{cam}-{m}.json").get("all") or {}).get("avd_cm")
                                for m in ("tuned", "tuned-adapt", "blend", "visual-only")} for t in takes}
    print(json.dumps(line))
# The beta rule's decision (session 7, fixed before the n7- takes existed): a variant goes
# in --tuned only if, pooled over TAKES, it is no worse than the paper's beta on all frames
# with each camera and its clear frames are no worse than visual-only's with each camera.
# Variants: norule (the paper's beta), rule (always), depth (the rule only without depth:
# RGB-D = norule, colour = rule).
if "beta" in parts:
    P = {(cam, v): pool([load(f"{W}/{t}-{cam}-beta-{v}.json") for t in takes])
         for cam in ("rgbd", "colour") for v in ("norule", "rule", "visual")}
    pick = {"norule": {"rgbd": "norule", "colour": "norule"}, "rule": {"rgbd": "rule", "colour": "rule"},
            "depth": {"rgbd": "norule", "colour": "rule"}}
    for cam in ("rgbd", "colour"):
        print(json.dumps({"name": "fusion-beta", "camera": cam, "takes": takes,
                          **{v: {s: [seg(P[cam, v], s), seg(P[cam, v], s, "cor")]
                                 for s in ("all", "clear", "occluded", "silent")}
                             for v in ("norule", "rule", "visual")},
                          "per_take": {t: {v: {s: (load(f"{W}/{t}-{cam}-beta-{v}.json").get(s) or {}).get("avd_cm")
                                               for s in ("all", "clear")}
                                           for v in ("norule", "rule", "visual")} for t in takes}}))
    dec = {}
    for var, by in pick.items():
        ok_all = all(seg(P[cam, by[cam]], "all") <= seg(P[cam, "norule"], "all") for cam in by)
        ok_clear = all(seg(P[cam, by[cam]], "clear") <= seg(P[cam, "visual"], "clear") for cam in by)
        dec[var] = {"no_worse_than_paper_beta": ok_all, "clear_no_worse_than_visual": ok_clear,
                    "eligible": ok_all and ok_clear}
    print(json.dumps({"name": "fusion-beta-decision", "takes": takes, "variants": dec}))
PAUSE = ("off", "relax30", "damped90", "pmean", "pmean-d90")
if "pause" in parts:
    for cam in ("rgbd", "colour"):
        line = {"name": "fusion-pause", "camera": cam, "takes": takes}
        for m in ("tuned", "audio-only"):
            for st in PAUSE:
                p = pool([load(f"{W}/{t}-{cam}-pause-{m}-{st}.json") for t in takes])
                line[f"{m}_{st}"] = {s: [seg(p, s), seg(p, s, "cor")] for s in ("all", "clear", "occluded", "silent")}
        line["per_take_all"] = {t: {f"{m}_{st}": [(load(f"{W}/{t}-{cam}-pause-{m}-{st}.json").get("all") or {}).get(k)
                                                  for k in ("avd_cm", "cor")]
                                    for m in ("tuned", "audio-only") for st in PAUSE}
                                for t in takes}
        print(json.dumps(line))
if "knn" in parts:
    for cam in ("rgbd", "colour"):
        line = {"name": "fusion-knn", "camera": cam, "takes": takes}
        for m in ("fused", "audio-only"):
            for kv in ("k20av10", "k40av40"):
                p = pool([load(f"{W}/{t}-{cam}-knn-{m}-{kv}.json") for t in takes])
                ms = [stats(f"{W}/{t}-{cam}-knn-{m}-{kv}.stats")[0] for t in takes]
                line[f"{m}_{kv}"] = {s: [seg(p, s), seg(p, s, "cor")] for s in ("all", "clear", "occluded", "silent")}
                line[f"{m}_{kv}"]["ms_per_frame_max"] = max((x for x in ms if x is not None), default=None)
        vis = pool([load(f"{W}/{t}-{cam}-knn-visual.json") for t in takes])
        line["visual_only"] = {s: [seg(vis, s), seg(vis, s, "cor")] for s in ("all", "clear", "occluded")}
        line["per_take_all"] = {t: {f"{m}_{kv}": [(load(f"{W}/{t}-{cam}-knn-{m}-{kv}.json").get("all") or {}).get(k)
                                                 for k in ("avd_cm", "cor")]
                                    for m in ("fused", "audio-only") for kv in ("k20av10", "k40av40")}
                                for t in takes}
        print(json.dumps(line))
TRUST = ("tuned", "vtrust", "vtmix", "visual", "blend", "audio")
if "trust" in parts:
    P = {}
    for cam in ("rgbd", "colour"):
        line = {"name": "fusion-trust", "camera": cam, "takes": takes}
        for v in TRUST:
            P[cam, v] = pool([load(f"{W}/{t}-{cam}-trust-{v}.json") for t in takes])
            line[v] = {s: [seg(P[cam, v], s), seg(P[cam, v], s, "cor")] for s in ("all", "clear", "occluded", "silent")}
        for v in ("tuned", "vtrust", "vtmix"):
            ms = [stats(f"{W}/{t}-{cam}-trust-{v}.stats")[0] for t in takes]
            line[f"{v}_ms_per_frame_max"] = max((x for x in ms if x is not None), default=None)
        line["per_take_all"] = {t: {v: [(load(f"{W}/{t}-{cam}-trust-{v}.json").get("all") or {}).get(k)
                                        for k in ("avd_cm", "cor")] for v in TRUST} for t in takes}
        fac = {}
        for t in takes:
            m = re.search(r"beta x ([0-9.]+)", open(f"{W}/{t}-{cam}-trust-vtrust.stats").read())
            fac[t] = float(m.group(1)) if m else None
        line["vtrust_factor_at_end"] = fac
        print(json.dumps(line))
    cands = {}
    for v, o in (("vtrust", "session 8's --tuned + --v-trust 5000"),
                 ("vtmix", "session 8's --tuned + --v-trust 5000 --v-trust-mix (= --tuned since a0d7636)")):
        d = {"options": o,
             "colour_all_lower": seg(P["colour", v], "all") < seg(P["colour", "tuned"], "all"),
             "rgbd_all_within_0.002": seg(P["rgbd", v], "all") <= seg(P["rgbd", "tuned"], "all") + 0.002,
             "clear_no_worse_than_visual": all(seg(P[c, v], "clear") <= seg(P[c, "visual"], "clear")
                                               for c in ("rgbd", "colour"))}
        d["passes"] = all(x for k, x in d.items() if k != "options")
        cands[v] = d
    print(json.dumps({"name": "fusion-trust-decision", "takes": takes,
                      "rule": "colour all-frames Avd lower than --tuned; RGB-D all-frames Avd <= --tuned + 0.002 cm; "
                              "clear-frame Avd <= visual-only with each camera (pooled over takes)",
                      "note": "vtrust decided on n9-mid n9-gcathy n9-dim (failed), vtmix on n9b-lanc n9b-gcathy n9b-gdim",
                      "candidates": cands}))
if "acoustic" in parts:
    print(json.dumps({"name": "fusion-acoustic", "camera": "rgbd", "takes": takes,
                      "causal": pool([load(f"{W}/{t}-rgbd-paper.json") for t in takes]),
                      "two_sided": pool([load(f"{W}/{t}-rgbd-twosided.json") for t in takes])}))
if "lag" in parts:
    print(json.dumps({"name": "fusion-lag", "camera": "rgbd", "mode": "tuned", "takes": takes,
                      "lag_0_ms": pool([load(f"{W}/{t}-rgbd-lag0.json") for t in takes]),
                      "lag_20_ms": pool([load(f"{W}/{t}-rgbd-lag20.json") for t in takes])}))
    for m in ("", "--audio-only"):
        print(json.dumps({"name": "fusion-relax", "camera": "rgbd", "mode": "tuned " + m,
                          "takes": {t: {"tuned": load(f"{W}/{t}-rgbd-norelax{m}.json").get("all"),
                                        "silence_relax_100": load(f"{W}/{t}-rgbd-relax{m}.json").get("all")}
                                    for t in takes}}))
if "speed" in parts:
  s0, s1, s2, s3, s4 = map(float, open(f"{W}/pipeline.time").read().split())
  counts = dict(l.split() for l in open(f"{W}/pipeline.count") if l.strip())
  faces = int(counts.get("FACE", 0))
  nm = re.search(r"N = (\d+)", open(f"{W}/speed-paper.stats").read())
  print(json.dumps({"name": "fusion-speed", "take": takes[0], "camera": "colour 640x480",
                  "pipeline_frames": faces,
                  "pipeline_frames_per_s": round(faces / (s1 - s0), 1),
                  "pipeline_frames_per_s_fig2_order": round(faces / (s2 - s1), 1),
                  "startup_s": round(s4 - s3, 2),
                  "pipeline_frames_per_s_after_startup": round(faces / max(1e-3, (s1 - s0) - (s4 - s3)), 1),
                  "db_frames": int(nm.group(1)) if nm else None,
                  "lipregress_ms_tuned": stats(f"{W}/speed-tuned.stats")[0],
                  "lipregress_ms_paper": stats(f"{W}/speed-paper.stats")[0],
                  "lipregress_ms_dp": stats(f"{W}/speed-dp.stats")[0],
                  "lipregress_ms_full_search": stats(f"{W}/speed-full-search.stats")[0],
                  "load_before": open(f"{W}/load.before").read().split(),
                  "load_after": open(f"{W}/load.after").read().split(),
                  "cores": int(open(f"{W}/nproc").read())}))
if "audio" in parts:
  diag = {"name": "fusion-audio", "camera": "rgbd", "note": "audio-only MOUTH at 100 Hz scored directly"}
  for src in ("pspp", "oracle"):
    for cfg in ("paper", "tuned"):
        diag[f"{src}_{cfg}"] = pool([load(f"{W}/{t}-diag-{src}-{cfg}.json") for t in takes]).get("all")
  diag["pspp_tuned_silent_truth"] = pool([load(f"{W}/{t}-diag-pspp-tuned-silent-truth.json") for t in takes]).get("all")
  diag["lag"] = {t: json.loads(open(f"{W}/{t}-diag-lag.json").read()) for t in takes}
  print(json.dumps(diag))
for c in (l.strip() for l in open(f"{W}/grid.list")):
    g, ga = load(f"{W}/grid-{c}.json"), load(f"{W}/grid-{c}-adapt.json")
    print(json.dumps({"name": "fusion-grid", "clip": c, "open_r": seg(g, "all", "open_cor"),
                      "open_r_adapt": seg(ga, "all", "open_cor"), "audio_vs_visual": g}))
EOF
