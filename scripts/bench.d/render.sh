#!/usr/bin/env bash
# Software renderer at 640x480 (Kinect v1 intrinsics): ms per frame for a 20480-triangle
# subdivided sphere filling ~40% of the frame, including clearing to the textured wall and the
# depth-mm conversion. One core, one thread.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
make -s build/tests/test_render >&2
build/tests/test_render --bench 200
