#!/usr/bin/env bash
# Marker path of the AV database (paper Sec. 4.2, lib/mocap): w reconstructed from the markers
# of two avsynth sessions (seeds 17 and 29, identities 17 and 29, 3 prompts each, default 100
# markers with 0.3 mm noise; lib/mocap's defaults were chosen on seed 5 and on test_mocap's
# synthetic actor, never on these) against the ground truth (truth.frames): mouth Avd (mean
# distance in cm over the model's mouth vertices between v(w) and v(w_truth), both on the
# neutral identity), its per-session maximum, the correlation of jawOpen, head pose errors, and
# mocap_frame CPU time per frame on one core (OpenBLAS single-threaded), beside one per-frame
# cholmod_solve of the 3 right-hand sides (what the precomputed linear response replaces); and
# seed 17 again with 10 % of the markers hidden at random in every frame.
# c3d frame i is at (first_frame - 1 + i) / POINT:RATE s and truth.frames' FACE frame k at
# t_us = 10000 k; test_mocap --eval matches them by time (unmatched_frames counts misses).
# Target: Avd well under the fusion's 0.20 cm (aim < 0.05 cm).
# Prints {"name":"mocap-markers",...}: means over the sessions, then per-session figures.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
B=${BIN:-bin}
BUILD=${BUILD:-build}
make -s BUILD="$BUILD" "$BUILD/tests/test_mocap" >&2 || [ -x "$BUILD/tests/test_mocap" ]
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
pin=()
command -v taskset >/dev/null && pin=(taskset -c 0)
for seed in 17 29; do
    "$B/avsynth" -q --out "$tmp/s$seed" --count 3 --seed $seed --identity-seed $seed
    OPENBLAS_NUM_THREADS=1 AVFACE_ROOT=$PWD "${pin[@]}" "$BUILD/tests/test_mocap" --eval "$tmp/s$seed" \
        >>"$tmp/lines"
done
# occlusion: 10 % of the markers hidden at random in every frame (seed 17's take)
MOCAP_DROP=0.1 OPENBLAS_NUM_THREADS=1 AVFACE_ROOT=$PWD "${pin[@]}" "$BUILD/tests/test_mocap" \
    --eval "$tmp/s17" >"$tmp/drop"
python3 - "$tmp/lines" "$tmp/drop" <<'PY'
import json, sys
runs = [json.loads(l) for l in open(sys.argv[1])]
drop = json.loads(open(sys.argv[2]).read())
keys = ["avd_cm", "avd_max_cm", "jaw_open_corr", "rotation_err_deg", "translation_err_cm",
        "ms_per_frame", "cholmod_solve_ms"]
out = {"name": "mocap-markers", "sessions": len(runs), "frames": sum(r["frames"] for r in runs),
       "unmatched_frames": sum(r["unmatched_frames"] for r in runs)}
for k in keys:
    v = [r[k] for r in runs]
    out[k] = round(max(v) if k == "avd_max_cm" else sum(v) / len(v), 5)
out["avd_cm_10pct_hidden_seed17"] = drop["avd_cm"]
out["ms_per_frame_10pct_hidden_seed17"] = drop["ms_per_frame"]
out["per_session"] = [{"seed": s, **{k: r[k] for k in keys}} for s, r in zip((17, 29), runs)]
print(json.dumps(out, separators=(",", ":")))
PY
