# Program tests for mlfit's residual weights with depth (--lip-wt, --depth-wt, --mouth-depth-wt,
# --pose-depth-wt;
# lib/fit/residuals.c, solve.c): out-of-range values are usage errors (exit 2, no output);
# their defaults given explicitly change nothing, in both modes; each changes the RGB-D fit
# and none the colour-only fit (they weigh depth-mode residuals only), while --lip-wt-2d
# changes the colour-only fit and not the RGB-D one; the mouth landmarks at weight 0 (the
# depth alone fits the lips) still track every frame. A tiny avsynth recording through
# facemark-sim (iBUG 68 points).
. "$(dirname "$0")/lib.sh"

model="$AVFACE_ROOT/data/face.model"
if [ ! -f "$model" ]; then echo "PASS skipped_no_model"; exit 0; fi
expect_error lip_wt_range 2 "--lip-wt -1 is out of range" -- "$BIN/mlfit" --lip-wt -1
expect_error depth_wt_range 2 "--depth-wt 101 is out of range" -- "$BIN/mlfit" --depth-wt 101
expect_error pose_depth_wt_range 2 "--pose-depth-wt -0.5 is out of range" -- "$BIN/mlfit" --pose-depth-wt -0.5
expect_error mouth_depth_wt_number 2 "--mouth-depth-wt wants a number, got .x." -- "$BIN/mlfit" --mouth-depth-wt x

"$BIN/avsynth" -q --out "$T/rec" --count 1 --first 2 --render --size 160x120 --pause 0.3:0.4 \
    --identity-seed 5 >/dev/null 2>&1
"$BIN/kinect-grab" --replay "$T/rec" | "$BIN/facemark-sim" "$T/rec" >"$T/lm"
fit() { # OUT MODE-OPTION OPTIONS...
    local out=$1 m=$2; shift 2
    "$BIN/mlfit" $m --drop-input "$@" <"$T/lm" >"$T/$out"
}
for mode in rgbd colour; do
    m=""; [ $mode = colour ] && m=--no-depth
    fit $mode.0 "$m"
    fit $mode.def "$m" --lip-wt 1 --depth-wt 0.5 --mouth-depth-wt 4 --pose-depth-wt 0.5
    check "${mode}_defaults_unchanged" cmp -s "$T/$mode.0" "$T/$mode.def"
    fit $mode.lip "$m" --lip-wt 0.25
    fit $mode.dep "$m" --depth-wt 2
    fit $mode.mdep "$m" --mouth-depth-wt 12
    fit $mode.pose "$m" --pose-depth-wt 0.1
    fit $mode.lip2d "$m" --lip-wt-2d 3
done
for o in lip dep mdep pose; do
    check "rgbd_${o}_changes_fit" bash -c "! cmp -s '$T/rgbd.0' '$T/rgbd.$o'"
    check "colour_${o}_unchanged" cmp -s "$T/colour.0" "$T/colour.$o"
done
check colour_lip_wt_2d_changes_fit bash -c "! cmp -s '$T/colour.0' '$T/colour.lip2d'"
check rgbd_lip_wt_2d_unchanged cmp -s "$T/rgbd.0" "$T/rgbd.lip2d"
fit rgbd.nolip "" --lip-wt 0
check rgbd_lip_wt_0_tracks bash -c "'$BIN/framecat' --json --only FIT '$T/rgbd.nolip' | python3 -c '
import json, sys
f = [json.loads(l) for l in sys.stdin]
sys.exit(not (len(f) > 10 and all(x[\"tracked\"] for x in f)))'"
