#!/usr/bin/env bash
# Software renderer at 640x480 (Kinect v1 intrinsics): ms per frame for a 20480-triangle
# subdivided sphere filling ~40% of the frame, including clearing to the textured wall and the
# depth-mm conversion. One core, one thread.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
make -s build/tests/test_render >&2
build/tests/test_render --bench 200
# The face model through bin/render (model evaluation + raster + COLOR/DEPTH encoding), when
# the default model exists: (time for 101 frames - time for 1) / 100, so loading is excluded.
model=data/face.model
if [ -f "$model" ] && [ -x "${BIN:-bin}/render" ]; then
    tmp=$(mktemp -d)
    trap 'rm -rf "$tmp"' EXIT
    for n in 1 101; do
        PYTHONPATH=tests python3 -c "
import sys, struct, math
from frames import frame
ne, out = 53, b''
for k in range($n):
    a = 0.01 * k
    w = [0.0] * ne
    out += frame('FACE', k, k * 33333, struct.pack('<4f3fI', math.cos(a / 2), 0, math.sin(a / 2), 0, 0, -2, -55, ne) + struct.pack('<%df' % ne, *w))
sys.stdout.buffer.write(out)" >"$tmp/in$n"
    done
    t() { local s e; s=$(date +%s%N); "${BIN:-bin}/render" <"$1" >/dev/null; e=$(date +%s%N); echo $((e - s)); }
    t1=$(t "$tmp/in1"); t101=$(t "$tmp/in101")
    ntri=$("${BIN:-bin}/mlshape" --list -m "$model" | awk '$1 == "triangles" {print $2; exit}')
    awk -v a="$t1" -v b="$t101" -v n="$ntri" 'BEGIN { printf "{\"name\":\"render-face-640x480\",\"ms_per_frame\":%.3f,\"triangles\":%d,\"includes\":\"ml_eval, raster, COLOR+DEPTH frame encoding (bin/render)\"}\n", (b - a) / 100 / 1e6, n }'
fi
