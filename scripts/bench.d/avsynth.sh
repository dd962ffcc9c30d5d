# avsynth throughput: minutes of synthetic actor per minute of wall time on one core, without
# video (speech, ground truth, markers) and with 640x480 RGB-D rendering at 30 fps.
set -euo pipefail
cd "$AVFACE_ROOT"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
for mode in markers render; do
    extra=""; [ $mode = render ] && extra="--render"
    start=$(date +%s.%N)
    taskset -c 0 bin/avsynth -q --out "$tmp/$mode" --count 4 $extra
    end=$(date +%s.%N)
    dur=$(sed -n 's/^duration_s //p' "$tmp/$mode/recording.txt")
    awk -v n="avsynth-$mode" -v d="$dur" -v s="$start" -v e="$end" 'BEGIN {
        w = e - s; printf "{\"name\":\"%s\",\"actor_s\":%.2f,\"wall_s\":%.2f,\"actor_min_per_min\":%.2f}\n", n, d, w, d / w }'
done
