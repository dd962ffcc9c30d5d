# Sourced by the benchmarks that need built artefacts (not a benchmark itself: scripts/bench
# runs bench.d/*.sh only). Each check prints the benchmark's {"name":...,"skipped":...} line
# and fails when the artefact is missing; the caller then exits 0, as every benchmark does
# on a line it printed.
# needs_models NAME: the MediaPipe face models (scripts/fetch-face-models) in build/models.
needs_models() {
    ls build/models/*.tflite >/dev/null 2>&1 && return 0
    echo '{"name":"'"$1"'","skipped":"no MediaPipe models (scripts/fetch-face-models)"}'
    return 1
}
# needs_avdb NAME: the default audio-visual database (make avdb).
needs_avdb() {
    [ -s build/avdb/default.avdb ] && return 0
    echo '{"name":"'"$1"'","skipped":"no build/avdb/default.avdb (make avdb)"}'
    return 1
}
# needs_test_fit: build/tests/test_fit (the visual fit's scorer), built in $BD (default build).
needs_test_fit() {
    make -s BUILD="${BD:-build}" "${BD:-build}/tests/test_fit" >&2 || [ -x "${BD:-build}/tests/test_fit" ]
}
