# Program tests for mlbuild: options, errors, an ICT build with few modes, a tiny
# FaceWarehouse-layout build, and that the results load (through mlshape --list).
. "$(dirname "$0")/lib.sh"

ICT=${AVFACE_ROOT:-.}/../shared/ict-face-model
[ -d "$ICT" ] || ICT=/work/shared/ict-face-model

expect_ok help -- "$BIN/mlbuild" --help
check help_usage grep -q '^Usage: mlbuild' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$BIN/mlbuild" --bogus
expect_error no_input 2 "exactly one of --ict" -- "$BIN/mlbuild" -o "$T/m.model"
expect_error both_inputs 2 "exactly one of --ict" -- "$BIN/mlbuild" --ict a --facewarehouse b -o "$T/m"
expect_error no_output 2 "no output file" -- "$BIN/mlbuild" --ict "$ICT"
expect_error bad_modes 2 "--id-modes wants an integer, got 'x'" -- "$BIN/mlbuild" --ict "$ICT" --id-modes x -o "$T/m"
expect_error missing_dir 1 "'/nonexistent' is not a directory" -- "$BIN/mlbuild" -q --ict /nonexistent -o "$T/m"
expect_error missing_fw_dir 1 "cannot open directory '/nonexistent'" -- "$BIN/mlbuild" -q --facewarehouse /nonexistent -o "$T/m"
mkdir -p "$T/empty"
expect_error not_ict 1 "vertex_indices.json" -- "$BIN/mlbuild" -q --ict "$T/empty" -o "$T/m"
check no_model_left test ! -e "$T/m"
expect_error too_many_modes 2 "500 identity modes asked for" -- "$BIN/mlbuild" -q --ict "$ICT" --id-modes 500 -o "$T/m"

# A small ICT build: 4 identity modes.
expect_ok ict_build -- "$BIN/mlbuild" --ict "$ICT" --id-modes 4 -o "$T/ict4.model"
check ict_progress grep -q 'wrote .*24591 vertices' "$T/err"
expect_ok ict_list -- "$BIN/mlshape" -m "$T/ict4.model" --list
check ict_dims grep -qx 'id 4' "$T/out"
check ict_exp grep -qx 'exp 26 jawOpen' "$T/out"
check ict_regions grep -q '^region [0-9]* mouth ' "$T/out"

# A tiny FaceWarehouse layout: 3 identities x 3 shapes of a 4-vertex quad, one in Blendshape/.
for i in 1 2 3; do
    d="$T/fw/Tester_$i"; [ "$i" = 2 ] && d="$d/Blendshape"
    mkdir -p "$d"
    for e in 0 1 2; do
        printf 'v 0 0 %d\nv 1 0 %d\nv 1 1 %d.5\nv 0 1 0\nf 1 2 3 4\n' "$e" "$i" "$((i * e))" >"$d/shape_$e.obj"
    done
done
expect_ok fw_build -- "$BIN/mlbuild" -q --facewarehouse "$T/fw" --id-rank 2 --exp-rank 3 -o "$T/fw.model"
expect_ok fw_list -- "$BIN/mlshape" -m "$T/fw.model" --list
check fw_kind grep -qx 'kind tucker' "$T/out"
check fw_dims grep -qx 'exp 2' "$T/out"
expect_error fw_rank 2 "ranks 9 x 3 asked for" -- "$BIN/mlbuild" -q --facewarehouse "$T/fw" --id-rank 9 -o "$T/fw9.model"
echo 'v 0 0 0' >"$T/fw/Tester_3/shape_1.obj"
expect_error fw_mismatch 1 "shape_1.obj' has 1 vertices, want 4" -- "$BIN/mlbuild" -q --facewarehouse "$T/fw" -o "$T/fwbad.model"
