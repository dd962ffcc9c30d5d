#!/usr/bin/env bash
# Fusion benchmarks (issue 9; paper Sec. 6.1, Tables 1-3): the whole online pipeline on
# held-out takes (scripts/make-take: actors, voices and sentences not in the database), RGB-D
# as rendered and colour-only as a webcam delivers it (H.264), scored by bin/aveval against
# the takes' ground truth per segment (all, clear, occluded, silent, extreme pose).
# Lines (one JSON object each):
#   fusion-mode      per camera x mode (fused greedy, fused DP, audio-only, visual-only,
#                    visual KNN, naive blending, full search), frame-weighted over the takes,
#                    per segment: Avd (cm), Cor
#   fusion-take      the same per take (fused greedy and visual-only)
#   fusion-acoustic  Table 2: fused greedy with the causal vs the two-sided acoustic model
#   fusion-speed     lipregress ms per frame at the database's N, KD-trees vs full search;
#                    the whole pipeline's frames/s on a 640x480 colour take
#   fusion-grid      the real GRID clips: audio-only vs visual-only lip opening, Pearson r
# Needs build/avdb/default.avdb (made here by `make avdb` when missing, a few minutes) and the
# MediaPipe models. About 10 minutes here on 2 cores after the takes exist (first run: +4 min).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
export OPENBLAS_NUM_THREADS=1
B=${BIN:-bin}
db=build/avdb/default.avdb
[ -s "$db" ] || make -s avdb >&2
[ -s build/models/face_landmark.tflite ] || ls build/models/*.tflite >/dev/null 2>&1 ||
    { echo '{"name":"fusion","error":"no MediaPipe models (scripts/fetch-face-models)"}'; exit 0; }
W=build/bench/fusion
mkdir -p "$W"
takes=(awb-hand cathy-box awb-far)
for t in "${takes[@]}"; do scripts/make-take "$t" "build/bench/takes/$t" >&2; done

# front TAKE CAMERA [DNN-MODEL]: the stream up to lipregress (PSPP + FIT), saved once per run.
front() {
    local t=$1 cam=$2 model=${3:-data/acoustic.model} dir=build/bench/takes/$1
    local src=("$B/kinect-grab" --replay "$dir") fit=()
    if [ "$cam" = colour ]; then
        src=("$B/kinect-grab" --replay "$dir/take.mp4" --fov "$(cat "$dir/fov.txt")")
        fit=(--no-depth)
    fi
    "${src[@]}" | "$B/facemark" | "$B/mlfit" "${fit[@]}" --drop-input | "$B/plp-extract" |
        "$B/dnn-pspp" --model "$model"
}
# greedy/dp/full-search: the paper's Sec. 5.3 exactly; greedy-avg10: the greedy path with the
# output averaged over the 10 best candidates of Eq. 3 (lipregress --average 10, chosen on the
# `tune` take, not on these).
modes=(greedy greedy-avg10 dp audio-only audio-only-avg10 visual-only visual-knn blend full-search)
mode_opts() {
    case $1 in
    greedy) ;; greedy-avg10) echo --average 10 ;; audio-only-avg10) echo --audio-only --average 10 ;;
    dp) echo --dp ;; full-search) echo --full-search ;; *) echo "--$1" ;;
    esac
}
for t in "${takes[@]}"; do
    for cam in rgbd colour; do
        front "$t" "$cam" >"$W/$t-$cam.front"
        for m in "${modes[@]}"; do
            # shellcheck disable=SC2046
            # --dp writes its MOUTH frames at END: compose then waits for them (offline)
            cw=(); [ "$m" = dp ] && cw=(--max-wait-ms 1000000)
            "$B/lipregress" $(mode_opts "$m") --stats <"$W/$t-$cam.front" 2>"$W/$t-$cam-$m.stats" |
                "$B/compose" "${cw[@]}" |
                "$B/aveval" --truth "build/bench/takes/$t/truth.frames" --recording "build/bench/takes/$t" \
                    --json >"$W/$t-$cam-$m.json"
        done
    done
    # Table 2: the same fused pipeline with the two-sided (+-5 frames lookahead) acoustic model.
    front "$t" rgbd data/acoustic-two-sided.model >"$W/$t-rgbd-2s.front"
    "$B/lipregress" <"$W/$t-rgbd-2s.front" | "$B/compose" |
        "$B/aveval" --truth "build/bench/takes/$t/truth.frames" --recording "build/bench/takes/$t" \
            --json >"$W/$t-rgbd-twosided.json"
done

# The whole pipeline's speed on one colour take (facemark included), start-up included: the
# README's order (video stages first, mlfit dropping the images) and the paper's Fig. 2 order.
t=awb-hand dir=build/bench/takes/awb-hand
fov=$(cat "$dir/fov.txt")
s0=$(date +%s.%N)
"$B/kinect-grab" --replay "$dir/take.mp4" --fov "$fov" | "$B/facemark" | "$B/mlfit" --no-depth --drop-input |
    "$B/plp-extract" | "$B/dnn-pspp" | "$B/lipregress" | "$B/compose" | "$B/framecat" --count >"$W/pipeline.count"
s1=$(date +%s.%N)
"$B/kinect-grab" --replay "$dir/take.mp4" --fov "$fov" | "$B/plp-extract" | "$B/dnn-pspp" | "$B/facemark" |
    "$B/mlfit" --no-depth | "$B/lipregress" | "$B/compose" | "$B/framecat" --count >/dev/null
s2=$(date +%s.%N)
# start-up alone: the same programs on a stream with no frames but END
"$B/kinect-grab" --replay "$dir/take.mp4" --fov "$fov" | "$B/framecat" --only END >"$W/end.frames"
s3=$(date +%s.%N)
"$B/facemark" <"$W/end.frames" | "$B/mlfit" --no-depth | "$B/plp-extract" | "$B/dnn-pspp" | "$B/lipregress" |
    "$B/compose" >/dev/null
s4=$(date +%s.%N)
echo "$s0 $s1 $s2 $s3 $s4" >"$W/pipeline.time"

# Real GRID clips (no 3D truth): audio-only vs visual-only lip opening.
shared=""
for d in "${AVFACE_SHARED:-}" "$root/../shared" /work/shared; do
    [ -n "$d" ] && [ -d "$d/av-real" ] && { shared=$d; break; }
done
: >"$W/grid.list"
if [ -n "$shared" ]; then
    for clip in "$shared"/av-real/*.mpg; do
        c=$(basename "$clip" .mpg)
        "$B/kinect-grab" --replay "$clip" | "$B/plp-extract" | "$B/dnn-pspp" | "$B/facemark" |
            "$B/mlfit" --no-depth --drop-input >"$W/grid-$c.front"
        "$B/lipregress" --visual-only <"$W/grid-$c.front" >"$W/grid-$c.visual"
        "$B/lipregress" --audio-only <"$W/grid-$c.front" |
            "$B/aveval" --type mouth --reference "$W/grid-$c.visual" --json >"$W/grid-$c.json"
        echo "$c" >>"$W/grid.list"
    done
fi

python3 - "$W" "${takes[@]}" <<'EOF'
import json, re, sys
W, takes = sys.argv[1], sys.argv[2:]
modes = ["greedy", "greedy-avg10", "dp", "audio-only", "audio-only-avg10", "visual-only", "visual-knn", "blend", "full-search"]
def load(path):
    out = {}
    try:
        for line in open(path):
            j = json.loads(line)
            out[j.get("segment", "all")] = j
    except (OSError, ValueError):
        pass
    return out
def pool(rows):
    """Frame-weighted Avd and Cor over takes, per segment."""
    acc = {}
    for r in rows:
        for seg, j in r.items():
            n = j.get("frames", 0)
            if not n:
                continue
            a = acc.setdefault(seg, [0, 0.0, 0.0, 0])
            a[0] += n; a[1] += n * j["avd_cm"]
            if j.get("cor") is not None:
                a[2] += n * j["cor"]; a[3] += n
    return {seg: {"frames": a[0], "avd_cm": round(a[1] / a[0], 4),
                  "cor": round(a[2] / a[3], 3) if a[3] else None} for seg, a in acc.items()}
def stats(path):
    s = open(path).read() if path else ""
    ms = re.search(r"([0-9.]+) ms", s)
    ave = re.search(r"AvE[ =:]+([0-9.eE+-]+)", s)
    return (float(ms.group(1)) if ms else None, float(ave.group(1)) if ave else None)
for cam in ("rgbd", "colour"):
    for m in modes:
        p = pool([load(f"{W}/{t}-{cam}-{m}.json") for t in takes])
        st = [stats(f"{W}/{t}-{cam}-{m}.stats") for t in takes]
        ms = [x[0] for x in st if x[0] is not None]
        ave = [x[1] for x in st if x[1] is not None]
        print(json.dumps({"name": "fusion-mode", "camera": cam, "mode": m, "takes": len(takes),
                          "segments": p, "lipregress_ms_per_frame": round(max(ms), 3) if ms else None,
                          "AvE": round(sum(ave) / len(ave), 4) if ave else None}))
    for t in takes:
        for m in ("greedy", "greedy-avg10", "visual-only", "audio-only"):
            print(json.dumps({"name": "fusion-take", "take": t, "camera": cam, "mode": m,
                              "segments": load(f"{W}/{t}-{cam}-{m}.json")}))
print(json.dumps({"name": "fusion-acoustic", "camera": "rgbd",
                  "causal": pool([load(f"{W}/{t}-rgbd-greedy.json") for t in takes]).get("all"),
                  "two_sided": pool([load(f"{W}/{t}-rgbd-twosided.json") for t in takes]).get("all")}))
s0, s1, s2, s3, s4 = map(float, open(f"{W}/pipeline.time").read().split())
counts = dict(l.split() for l in open(f"{W}/pipeline.count") if l.strip())
faces = int(counts.get("FACE", 0))
print(json.dumps({"name": "fusion-speed", "pipeline_frames": faces,
                  "pipeline_frames_per_s": round(faces / (s1 - s0), 1),
                  "pipeline_frames_per_s_fig2_order": round(faces / (s2 - s1), 1),
                  "startup_s": round(s4 - s3, 2),
                  "pipeline_frames_per_s_after_startup": round(faces / max(1e-3, (s1 - s0) - (s4 - s3)), 1),
                  "lipregress_ms_greedy": stats(f"{W}/awb-hand-colour-greedy.stats")[0],
                  "lipregress_ms_full_search": stats(f"{W}/awb-hand-colour-full-search.stats")[0]}))
for c in (l.strip() for l in open(f"{W}/grid.list")):
    print(json.dumps({"name": "fusion-grid", "clip": c, "audio_vs_visual": load(f"{W}/grid-{c}.json")}))
EOF
