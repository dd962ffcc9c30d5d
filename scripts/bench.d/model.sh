# Face model evaluation from weights on one core (OpenBLAS single-threaded): µs per frame for
# the full mesh (dense expression weights, the worst case), the mouth (lip performance) vertex
# subset and the 68 landmark vertices through ml_eval_subset, and the mouth subset with the
# identity baked in (ml_subset_eval, what trackers call every frame).
# Prints {"name":"ml-eval","full_us":..,"mouth_us":..,"landmarks_us":..,"mouth_baked_us":..,
# "vertices":..,...}.
set -euo pipefail
root=${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}
cd "$root"
make -s build/tests/test_model >&2
pin=()
command -v taskset >/dev/null && pin=(taskset -c 0)
OPENBLAS_NUM_THREADS=1 "${pin[@]}" build/tests/test_model --bench data/face.model
