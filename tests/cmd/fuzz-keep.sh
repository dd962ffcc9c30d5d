# Program tests for a chunked long fuzz run's plumbing (issue 12): scripts/fuzz's FUZZ_KEEP /
# FUZZ_CHUNK checks (made before anything is built) and scripts/fuzz-keep's pack/unpack round
# trip, which must give back the same inputs on the next machine.
. "$(dirname "$0")/lib.sh"
S="$AVFACE_ROOT/scripts"

expect_ok help -- "$S/fuzz-keep" --help
check help_usage grep -q '^usage: scripts/fuzz-keep pack|unpack' "$T/out"
expect_error bad_verb 2 "expected pack\|unpack" -- "$S/fuzz-keep" send plp /tmp
expect_error no_target 2 "no fuzz target 'nope'" -- "$S/fuzz-keep" pack nope /tmp
expect_error chunk_without_keep 2 "FUZZ_KEEP=DIR and FUZZ_CHUNK=K" -- env FUZZ_LONG=1 FUZZ_CHUNK=2 "$S/fuzz"
expect_error keep_without_long 2 "with FUZZ_LONG=1" -- env FUZZ_KEEP="$T/k" FUZZ_CHUNK=1 "$S/fuzz"
expect_error chunk_zero 2 "FUZZ_CHUNK='0'" -- env FUZZ_LONG=1 FUZZ_KEEP="$T/k" FUZZ_CHUNK=0 "$S/fuzz"

export FUZZ_KEEP_PACKS="$T/packs"
expect_error pack_missing 1 "no corpus directory $T/k/plp" -- "$S/fuzz-keep" pack plp "$T/k"
expect_error unpack_missing 1 "no packed corpus" -- "$S/fuzz-keep" unpack plp "$T/k"
mkdir -p "$T/k/plp"
head -c 3000 /dev/urandom >"$T/k/plp/a1"
printf '\0\1\2' >"$T/k/plp/b2"
: >"$T/k/plp/empty"
"$S/fuzz-keep" pack plp "$T/k" 2>"$T/err"
check pack_ok test $? -eq 0 -a -s "$T/packs/plp.tar.xz"
check pack_says_count grep -q '3 inputs' "$T/err"
expect_error unpack_onto_existing 1 "exists; remove it first" -- "$S/fuzz-keep" unpack plp "$T/k"
"$S/fuzz-keep" unpack plp "$T/back" 2>/dev/null
check round_trip diff -r "$T/k/plp" "$T/back/plp"
# the pack is reproducible: the same corpus packs to the same bytes, whenever and whatever the
# files' times
cp "$T/packs/plp.tar.xz" "$T/first.tar.xz"
sleep 1.1 # a pack stamped with the time it was made would now differ
touch "$T/k/plp/a1"
"$S/fuzz-keep" pack plp "$T/k" 2>/dev/null
check pack_reproducible cmp -s "$T/first.tar.xz" "$T/packs/plp.tar.xz"

# FUZZ_WORKERS=N: a chunk on N processes sharing the working corpus; refused outside a chunk
# and beyond 1..8. A real two-worker chunk of the frame target: the results line counts both
# workers' runs (1001 + 1000), one log each, and says workers=2.
expect_error workers_zero 2 "FUZZ_WORKERS wants 1..8 processes, got '0'" -- env FUZZ_WORKERS=0 "$S/fuzz"
expect_error workers_without_chunk 2 "FUZZ_WORKERS=2 goes with a chunked long run" -- \
    env FUZZ_WORKERS=2 FUZZ_RUNS=10 "$S/fuzz"
if command -v clang >/dev/null; then
    (cd "$AVFACE_ROOT" && FUZZ_LONG=1 FUZZ_RUNS=2001 FUZZ_KEEP="$T/kw" FUZZ_CHUNK=1 FUZZ_WORKERS=2 \
        FUZZ_TARGETS=frame FUZZ_RESULTS="$T/res" FUZZ_OUT="$T/fo" FUZZ_COMMIT=test scripts/fuzz) \
        >/dev/null 2>"$T/werr"
    check workers_run_ok test $? -eq 0
    check workers_runs_summed grep -Eq ' test frame runs=2001 crashes=0 seconds=[0-9]+ chunk=1 corpus=0 workers=2$' "$T/res"
    check workers_logs bash -c "grep -q 'Done 1001 runs' '$T/fo/fuzz_frame.log' && grep -q 'Done 1000 runs' '$T/fo/fuzz_frame.w1.log'"
    check workers_seeds bash -c "grep -q 'Seed: 1\$' '$T/fo/fuzz_frame.log' && grep -q 'Seed: 1001\$' '$T/fo/fuzz_frame.w1.log'"
else
    skip workers_run "no clang"
fi
