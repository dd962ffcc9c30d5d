#!/usr/bin/env bash
# The AV database (paper Sec. 4.2, lib/avdb; 5.3's KD-tree candidates): for N = 200 000 frames
# of dim_a 120 / dim_v 147 shaped like PSPP posteriors and lip vectors (test_avdb --bench):
# file size, CPU seconds to load with the stored FLANN indices vs without them plus building
# the trees at load, exact-scan and KD-tree query CPU ms at checks 32 ... 1024 and recall@20
# against the exact scan, per key (a, v). Then avdb-build on one avsynth session (6 prompts,
# seed 5): frames per CPU second of everything after dnn-pspp (marker repairs, pairing, the
# lib/mocap fit, the builder; the final write and model loading excluded) and of the whole
# process (user + sys CPU time, from loading the model to the written shard with indices).
# Prints {"name":"avdb-knn",...} and {"name":"avdb-build",...}.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
B=${BIN:-bin}
BUILD=${BUILD:-build}
make -s BUILD="$BUILD" "$BUILD/tests/test_avdb" >&2 || [ -x "$BUILD/tests/test_avdb" ]
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
pin=()
command -v taskset >/dev/null && pin=(taskset -c 0)
"${pin[@]}" "$BUILD/tests/test_avdb" --bench 200000
"$B/avsynth" -q --out "$tmp/s" --count 6 --seed 5
"$B/wav2frames" "$tmp/s/audio.wav" | "$B/plp-extract" | OPENBLAS_NUM_THREADS=1 "$B/dnn-pspp" >"$tmp/pspp"
TIMEFORMAT='%U %S'
{ time OPENBLAS_NUM_THREADS=1 "${pin[@]}" "$B/avdb-build" --session "$tmp/s" -o "$tmp/s.avdb" \
    <"$tmp/pspp" 2>"$tmp/err"; } 2>"$tmp/time"
python3 - "$tmp/err" "$tmp/time" <<'PY'
import json, re, sys
err = open(sys.argv[1]).read()
m = re.search(r'wrote .*: (\d+) frames, (\d+) sentences; \d+ frames/s \((\d+) per CPU second; '
              r'([\d.]+) CPU ms per marker fit\)', err)
user, sys_ = map(float, open(sys.argv[2]).read().split())
frames = int(m.group(1))
print(json.dumps({"name": "avdb-build", "frames": frames, "sentences": int(m.group(2)),
                  "frames_per_cpu_s_loop": int(m.group(3)), "fit_cpu_ms": float(m.group(4)),
                  "frames_per_cpu_s_process": round(frames / (user + sys_), 1),
                  "process_cpu_s": round(user + sys_, 2)}))
PY
