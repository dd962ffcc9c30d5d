# Program tests for mlfit's learned c^v (--cv-model, --cue-trace; lib/fit/cv.c): bad model
# files give the one-line error naming the file and line, exit 1, no output; a hand-written
# model gives exactly the logistic of its cues (bias only: c^v = 1/(1+e^-b) on every tracked
# frame; one weight on eq2: c^v = 1/(1+e^-eq2) with eq2 from the trace); --cv-model none is
# Eq. 2 times the mouth seen and the recovery ramp, the trace's own columns; the trace has
# one line per FIT with every cue; the default model (data/fit-cv.txt) reads and gives c^v in
# [0, 1]. A tiny avsynth recording through facemark-sim, a hand over the mouth.
. "$(dirname "$0")/lib.sh"

model="$AVFACE_ROOT/data/face.model"
if [ ! -f "$model" ]; then echo "PASS skipped_no_model"; exit 0; fi
printf 'mode rgbd\nbias 1\n' >"$T/one_mode.txt"
printf 'mode rgbd\nbias 1\nmode colour\nbias 1\nsmile 2\n' >"$T/bad_cue.txt"
printf 'mode rgbd\nbias nan\nmode colour\nbias 1\n' >"$T/bad_value.txt"
printf 'bias 1\nmode rgbd\nmode colour\n' >"$T/no_mode.txt"
printf 'mode rgbd\nbias 1 2\nmode colour\n' >"$T/bad_line.txt"
expect_error cv_missing 1 "cannot open the c\\^v model '/nonexistent/cv.txt'.*train-cv" -- \
    "$BIN/mlfit" --cv-model /nonexistent/cv.txt
expect_error cv_one_mode 1 "one_mode.txt' line 2: both 'mode rgbd' and 'mode colour'" -- \
    "$BIN/mlfit" --cv-model "$T/one_mode.txt"
expect_error cv_bad_cue 1 "bad_cue.txt' line 5: unknown cue name" -- \
    "$BIN/mlfit" --cv-model "$T/bad_cue.txt"
expect_error cv_bad_value 1 "bad_value.txt' line 2: the value is not a finite number" -- \
    "$BIN/mlfit" --cv-model "$T/bad_value.txt"
expect_error cv_weight_before_mode 1 "no_mode.txt' line 1: a weight before any 'mode' line" -- \
    "$BIN/mlfit" --cv-model "$T/no_mode.txt"
expect_error cv_bad_line 1 "bad_line.txt' line 2: want 'NAME VALUE'" -- \
    "$BIN/mlfit" --cv-model "$T/bad_line.txt"
expect_error cue_trace_unwritable 1 "cannot write the cue trace '/nonexistent/dir/c.txt'" -- \
    "$BIN/mlfit" --cue-trace /nonexistent/dir/c.txt

"$BIN/avsynth" -q --out "$T/rec" --count 1 --first 2 --render --size 160x120 --pause 0.3:0.4 \
    --identity-seed 3 --occlude 0.8:1.4 >/dev/null 2>&1
"$BIN/kinect-grab" --replay "$T/rec" | "$BIN/facemark-sim" "$T/rec" >"$T/lm"

# compare FIT_FRAMES TRACE PYTHON_EXPR(cv, cues): every tracked FIT's c^v against the trace
compare() {
    python3 - "$1" "$2" "$3" <<'PY'
import json, math, sys
fits = [json.loads(l) for l in open(sys.argv[1])]
tr = [l.split() for l in open(sys.argv[2])]
assert len(fits) == len(tr) > 10, (len(fits), len(tr))
names = ["eq2", "excess", "seen", "lm_conf", "lm_min", "yaw", "recover", "step", "fit_err",
         "front", "prev_conf", "held", "activity"]
held = 0
for f, r in zip(fits, tr):
    assert int(r[0]) == f['t_us'] and len(r) == 3 + len(names), r
    assert abs(float(r[2]) - f['c_visual']) < 1e-4
    c = dict(zip(names, map(float, r[3:])))
    held += c['held'] == 1
    if f['tracked']:
        want = eval(sys.argv[3], {'math': math, 'c': c})
        assert abs(f['c_visual'] - want) < 2e-3, (f['t_us'], f['c_visual'], want, c)
assert held > 0, 'the hand never held the mouth'
PY
}
for mode in rgbd colour; do
    opt=""; [ $mode = colour ] && opt=--no-depth
    printf 'mode rgbd\nbias 2\nmode colour\nbias 2\n' >"$T/bias.txt"
    "$BIN/mlfit" $opt --drop-input --cv-model "$T/bias.txt" --cue-trace "$T/tr" <"$T/lm" |
        "$BIN/framecat" --json --only FIT >"$T/fit.json"
    check "${mode}_bias_only" compare "$T/fit.json" "$T/tr" "1 / (1 + math.exp(-2))"
    printf 'mode rgbd\neq2 1\nmode colour\neq2 1\n' >"$T/eq2.txt"
    "$BIN/mlfit" $opt --drop-input --cv-model "$T/eq2.txt" --cue-trace "$T/tr" <"$T/lm" |
        "$BIN/framecat" --json --only FIT >"$T/fit.json"
    check "${mode}_one_cue" compare "$T/fit.json" "$T/tr" "1 / (1 + math.exp(-c['eq2']))"
    "$BIN/mlfit" $opt --drop-input --cv-model none --cue-trace "$T/tr" <"$T/lm" |
        "$BIN/framecat" --json --only FIT >"$T/fit.json"
    check "${mode}_none_is_eq2" compare "$T/fit.json" "$T/tr" "c['eq2'] * c['seen'] * c['recover']"
    "$BIN/mlfit" $opt --drop-input --cue-trace "$T/tr" <"$T/lm" |
        "$BIN/framecat" --json --only FIT >"$T/fit.json"
    check "${mode}_default_model" python3 -c "
import json, sys
cv = [json.loads(l)['c_visual'] for l in open(sys.argv[1])]
tr = [list(map(float, l.split())) for l in open(sys.argv[2])]
assert cv and all(0 <= v <= 1 for v in cv), cv[:5]
# the learned model, not Eq. 2 alone: some tracked frame differs from eq2 * seen * recover
assert any(abs(v - r[3] * r[5] * r[9]) > 0.01 for v, r in zip(cv, tr) if r[1] == 1)
" "$T/fit.json" "$T/tr"
done
