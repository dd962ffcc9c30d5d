# Sourced (not run: scripts/bench runs only *.sh) by the visual-fit benchmarks that measure
# on avsynth takes with truth: fit-lmscale.sh, fit-lmoracle.sh.
# fit_take_dirs NAME "DEFAULT TAKES": set the array dirs to TAKE_DIRS="dir ..." when given (any
# avsynth recordings with take.mp4 and fov.txt, e.g. scripts/fit-takes' look-N), else to the
# takes TAKES="name ..." (default DEFAULT TAKES) under TAKE_ROOT (default $AVFACE_TAKES or
# build/bench/takes), each made by scripts/make-take when missing (a take it cannot make
# prints NAME-TAKE's one skip line and is left out).
fit_take_dirs() {
    local takes=${TAKE_ROOT:-${AVFACE_TAKES:-build/bench/takes}} k d
    dirs=()
    if [ -n "${TAKE_DIRS:-}" ]; then
        read -r -a dirs <<<"$TAKE_DIRS"
        return
    fi
    for k in ${TAKES:-$2}; do
        d=$takes/$k
        if ! { [ -s "$d/take.mp4" ] && [ -s "$d/truth.frames" ]; }; then
            scripts/make-take "$k" "$d" >&2 ||
                { echo "{\"name\":\"$1-$k\",\"skipped\":\"make-take failed\"}"; continue; }
        fi
        dirs+=("$d")
    done
}
