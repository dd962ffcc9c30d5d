# Known-answer tests for dnn-train's training rule (paper Sec. 4.1): a small separable problem
# (two phones told apart by c0), trained from a known start (--init a model written by the
# independent reference tests/ref/dnn_sgd.py), compared weight by weight with that reference
# after a few sweeps: the update v = momentum v - lr (g + l2 W), the learning-rate halving and
# --lr-decay, --patience, --batch. Each knob is also shown to have an effect of its own.
. "$(dirname "$0")/lib.sh"
P="$BIN/dnn-train"
REF="$AVFACE_ROOT/tests/ref/dnn_sgd.py"
ref() { PYTHONPATH="$AVFACE_ROOT/tests" python3 "$REF" "$@"; }

# mk.py SEP ALIKE SEED: 40 PLP frames 10 ms apart in one utterance; blocks of 10 frames
# labelled aa_1 / iy_1 / aa_1 / iy_1, c0 = +1 for aa and -1 for iy plus noise (ALIKE=1: all 40
# frames the same aa frame: the ALIKE file). END at the end.
cat >"$T/mk.py" <<'PY'
import random, struct, sys
from frames import frame, end
def write(out, seed, alike):
    rnd = random.Random(seed)
    b, seq = b'', 0
    same = [1.0] + [rnd.gauss(0, 0.5) for _ in range(12)]
    for blk in range(4):
        name = b'aa' if alike or blk % 2 == 0 else b'iy'
        b += frame('LABEL', seq, 100000 * blk, struct.pack('<III', 100000, 1, len(name)) + name)
        seq += 1
    for i in range(40):
        aa = alike or (i // 10) % 2 == 0
        c = same if alike else [(1.0 if aa else -1.0) + rnd.gauss(0, 0.3)] + [rnd.gauss(0, 0.5) for _ in range(12)]
        b += frame('PLP', seq, 10000 * i + 5000, struct.pack('<II13f', 1, 13, *c))
        seq += 1
    b += frame('END', seq, 400000, end(seq))
    open(out, 'wb').write(b)
write(sys.argv[1], int(sys.argv[3]), False)
write(sys.argv[2], int(sys.argv[3]), True)
PY
PYTHONPATH="$AVFACE_ROOT/tests" python3 "$T/mk.py" "$T/sep.frames" "$T/alike.frames" 3
ref init "$T/init.model" 7 3

# run NAME OPTS...: dnn-train from init.model, the training accuracy as the "validation" one
# (--val-frac 0), a checkpoint (current weights and state) after every sweep.
run() {
    local name=$1; shift
    "$P" --init "$T/init.model" --hidden 3 --val-frac 0 --checkpoint "$T/$name.ck" \
        -o "$T/$name.model" "$@" 2>"$T/$name.err"
    echo "$?" >"$T/$name.rc"
}
# One full batch per sweep (--batch 64 > 40 frames): no shuffling effect.
base='--lr 1 --momentum 0.9 --l2 0.05 --lr-decay 0.8 --epochs 6 --patience 3 --batch 64'
run base $base "$T/sep.frames"
run no_l2 $base --l2 0 "$T/sep.frames"
run no_momentum $base --momentum 0 "$T/sep.frames"
run no_decay $base --lr-decay 1 "$T/sep.frames"
run mom --lr 0.2 --momentum 0.5 --l2 0 --lr-decay 1 --epochs 3 --patience 3 --batch 64 "$T/sep.frames"
run pat1 $base --patience 1 --epochs 10 "$T/sep.frames"
run pat2 $base --patience 2 --epochs 10 "$T/sep.frames"
# --batch 7 on 40 frames that are all alike: 6 steps a sweep (the last of 5 frames), whatever
# the shuffle.
run b7 --lr 0.05 --momentum 0.5 --l2 0.01 --epochs 2 --batch 7 "$T/alike.frames"

# The reference, and every comparison, in one Python run (each check prints PASS/FAIL).
PYTHONPATH="$AVFACE_ROOT/tests/ref" python3 - "$T" <<'PY'
import struct, sys
import dnn_sgd as R
T = sys.argv[1]
def ok(name, cond, why=''):
    print('PASS %s' % name if cond else 'FAIL %s: %s' % (name, why))
def rc(name):
    return open('%s/%s.rc' % (T, name)).read().strip()
def model(name):
    return R.read_model('%s/%s' % (T, name))
def state(name): # magic[8], u32 epochs_done, u32 bad, f64 lr, f64 best_acc, u64 n_state
    return struct.unpack_from('<IIdd', open('%s/%s.ck.state' % (T, name), 'rb').read(), 8)
def sweeps(name):
    return sum(l.startswith('dnn-train: sweep ') for l in open('%s/%s.err' % (T, name)))
base = {'lr': 1, 'momentum': 0.9, 'l2': 0.05, 'lr_decay': 0.8, 'epochs': 6, 'patience': 3}
TOL = 2e-4
ok('runs_ok', all(rc(n) == '0' for n in
   ('base', 'no_l2', 'no_momentum', 'no_decay', 'mom', 'pat1', 'pat2', 'b7')), 'a dnn-train run failed')

cur, best, S = R.train(T + '/init.model', T + '/sep.frames', base)
print('  reference: %s' % S)
d = R.max_diff(model('base.ck'), cur)
print('  max |C - reference| after 6 sweeps: %.3g' % d)
ok('weights_match_reference', d < TOL, 'max difference %g' % d)
ok('best_sweep_written', R.max_diff(model('base.model'), best) < TOL, 'the written model is not the best sweep')
ok('learns_separable', S['best_acc'] >= 0.8 and S['accs'][0] < 0.5 and
   ('validation state accuracy %.1f%%' % (100 * S['best_acc'])) in open(T + '/base.err').read(),
   'accuracy %s' % S['accs'])
e, bad, lr, acc = state('base')
ok('halving_happens', S['bad'] >= 1, 'the problem never plateaus: the halving is not tested')
ok('state_sweeps_bad', e == 6 and bad == S['bad'], 'state %d sweeps %d bad, want 6 and %d' % (e, bad, S['bad']))
ok('state_lr_halved_and_decayed', abs(lr - S['lr']) < 1e-6 * S['lr'], 'lr %g, want %g' % (lr, S['lr']))

# Each knob changes the result by far more than the tolerance; L2 shrinks the weights.
for n in ('no_l2', 'no_momentum', 'no_decay'):
    ok('effect_of_' + n[3:], R.max_diff(model('base.ck'), model(n + '.ck')) > 1e-2, 'no effect')
norm = lambda m: sum(v * v for W in m['W'] for r in W for v in r)
ok('l2_shrinks', norm(model('base.ck')) < norm(model('no_l2.ck')), 'L2 does not shrink the weights')
for n, o in (('no_l2', dict(base, l2=0)), ('no_momentum', dict(base, momentum=0))):
    c, _, _ = R.train(T + '/init.model', T + '/sep.frames', o)
    ok(n + '_matches_reference', R.max_diff(model(n + '.ck'), c) < TOL, 'differs')
c, _, _ = R.train(T + '/init.model', T + '/sep.frames',
                  {'lr': 0.2, 'momentum': 0.5, 'l2': 0, 'lr_decay': 1, 'epochs': 3, 'patience': 3})
ok('momentum_matches_reference', R.max_diff(model('mom.ck'), c) < TOL, 'differs')

# --patience: the sweeps run (stderr lines and the checkpoint's count) as the reference's.
_, _, S1 = R.train(T + '/init.model', T + '/sep.frames', dict(base, epochs=10, patience=1))
_, _, S2 = R.train(T + '/init.model', T + '/sep.frames', dict(base, epochs=10, patience=2))
ok('patience_1_stops', S1['sweeps'] < 10 and sweeps('pat1') == S1['sweeps'] == state('pat1')[0],
   '%d sweeps, want %d' % (sweeps('pat1'), S1['sweeps']))
ok('patience_2_longer', S2['sweeps'] > S1['sweeps'] and sweeps('pat2') == S2['sweeps'],
   '%d sweeps, want %d' % (sweeps('pat2'), S2['sweeps']))

# --batch: 6 steps of 7 (5) alike frames a sweep, unlike one batch of 40.
o = {'lr': 0.05, 'momentum': 0.5, 'l2': 0.01, 'lr_decay': 1, 'epochs': 2, 'patience': 3}
c7, _, _ = R.train(T + '/init.model', T + '/alike.frames', dict(o, batch=7))
c40, _, _ = R.train(T + '/init.model', T + '/alike.frames', dict(o, batch=40))
ok('batch_matches_reference', R.max_diff(model('b7.ck'), c7) < TOL, 'differs')
ok('batch_has_effect', R.max_diff(c7, c40) > 1e-2, 'no effect')
PY

# --context causal-N (issue 16: a longer past, still no lookahead): the model stacks N + 1
# frames (header ctx_back = N, ctx_fwd = 0, dims[0] = 13 (N + 1)), dnn-pspp runs it with one
# PSPP per PLP frame at the PLP frame's time; out-of-range N and an --init of another context
# are refused.
expect_error context_n_range 2 "causal-N \\(N previous frames, 1..50\\).*'causal-51'" -- \
    "$P" --context causal-51 -o "$T/x.model" "$T/sep.frames"
expect_error context_n_junk 2 "got 'causal-3x'" -- "$P" --context causal-3x -o "$T/x.model" "$T/sep.frames"
"$P" --context causal-3 --hidden 4 --epochs 2 --val-frac 0 -o "$T/c3.model" "$T/sep.frames" 2>"$T/c3.err"
check context_n_trains test $? -eq 0
check context_n_says grep -q 'causal context (3 previous frames)' "$T/c3.err"
check context_n_header python3 -c "
import struct, sys
b = open(sys.argv[1], 'rb').read()
back, fwd = struct.unpack_from('<II', b, 16)
dim0 = struct.unpack_from('<I', b, 32)[0]
assert (back, fwd, dim0) == (3, 0, 52), (back, fwd, dim0)" "$T/c3.model"
"$BIN/dnn-pspp" --model "$T/c3.model" <"$T/sep.frames" >"$T/c3.pspp" 2>"$T/c3p.err"
check context_n_runs test $? -eq 0
"$BIN/framecat" --json "$T/sep.frames" >"$T/sep.json"
"$BIN/framecat" --json "$T/c3.pspp" >"$T/c3.json"
check context_n_no_lookahead python3 -c "
import json, sys
times = lambda f, k: [o['t_us'] for o in map(json.loads, open(f)) if o['type'] == k]
plp, pspp = times(sys.argv[1], 'PLP'), times(sys.argv[2], 'PSPP')
assert len(pspp) == len(plp) == 40 and pspp == plp, (len(plp), len(pspp))" "$T/sep.json" "$T/c3.json"
expect_error context_n_init_mismatch 1 "context" -- "$P" --init "$T/c3.model" --hidden 4 --epochs 1 \
    -o "$T/x.model" "$T/sep.frames"

# --teacher (issue 16: distillation). Teachers of other contexts than the student's: t2
# two-sided (+-5, lookahead) and c3 (causal-3, above); the student init.model is causal-10
# with t2's input size, so a teacher fed the student's stacked input would go unnoticed by
# sizes alone.
D="$AVFACE_ROOT/tests/ref/dnn_distil.py"
dref() { PYTHONPATH="$AVFACE_ROOT/tests/ref" python3 "$D" "$@"; }
"$P" --context two-sided --hidden 5 --epochs 8 --patience 8 --lr 0.3 --val-frac 0 --seed 3 \
    -o "$T/t2.model" "$T/sep.frames" 2>"$T/t2.err"
check teacher_made test $? -eq 0
# Known answer: two teachers at weight 0.7, one full batch a sweep, against the reference
# (each teacher's own context, their mean, the mix with the label; accuracy on the labels).
dopts='--lr 0.5 --momentum 0.9 --l2 0.01 --epochs 4 --patience 4 --batch 64'
run distil $dopts --teacher "$T/t2.model,$T/c3.model" --teacher-weight 0.7 "$T/sep.frames"
check distil_runs test "$(cat "$T/distil.rc")" = 0
check distil_says grep -q 'distilled from 2 teachers (weight 0.7)' "$T/distil.err"
dref train "$T/init.model" "$T/sep.frames" "$T/t2.model,$T/c3.model" 0.7 \
    '{"lr": 0.5, "momentum": 0.9, "l2": 0.01, "lr_decay": 1, "epochs": 4, "patience": 4}' \
    "$T/distil.ref" "$T/distil.refbest" >"$T/distil.json"
d=$(ref diff "$T/distil.ck" "$T/distil.ref")
echo "  max |C - reference| after 4 distilled sweeps: $d"
check distil_matches_reference python3 -c "import sys; sys.exit(not float(sys.argv[1]) < 2e-4)" "$d"
d=$(ref diff "$T/distil.model" "$T/distil.refbest")
check distil_best_sweep_written python3 -c "import sys; sys.exit(not float(sys.argv[1]) < 2e-4)" "$d"
# The teachers change the result (the reference's plain training would not match).
d=$(ref diff "$T/distil.ck" "$T/base.ck")
check distil_has_effect python3 -c "import sys; sys.exit(not float(sys.argv[1]) > 1e-2)" "$d"

# Transfer: with the two-sided teacher alone (--teacher-weight 1, the default) the causal
# student's posteriors move to the teacher's: the mean KL(teacher || student) falls to under a
# tenth of the untrained student's, and well below that of the same training on the labels.
kopts='--lr 0.2 --epochs 30 --patience 30 --batch 8'
run kd $kopts --teacher "$T/t2.model" "$T/sep.frames"
run kd_hard $kopts "$T/sep.frames"
k0=$(dref kl "$T/t2.model" "$T/init.model" "$T/sep.frames")
k1=$(dref kl "$T/t2.model" "$T/kd.ck" "$T/sep.frames")
kh=$(dref kl "$T/t2.model" "$T/kd_hard.ck" "$T/sep.frames")
echo "  KL(teacher || student): untrained $k0, distilled $k1, trained on the labels $kh"
check distil_transfers python3 -c "
import sys
k0, k1, kh = map(float, sys.argv[1:])
assert k1 < 0.1 * k0 and k1 < 0.7 * kh, (k0, k1, kh)" "$k0" "$k1" "$kh"

# --teacher-weight 0 is plain training bit for bit (random start, shuffled batches of 7);
# 0.01 is not.
w0() { "$P" --hidden 6 --val-frac 0 --seed 5 --epochs 3 --batch 7 --checkpoint "$T/$1.ck" \
    -o "$T/$1.model" "${@:2}" "$T/sep.frames" 2>/dev/null; }
w0 plain
w0 weight0 --teacher "$T/t2.model,$T/c3.model" --teacher-weight 0
w0 weight001 --teacher "$T/t2.model" --teacher-weight 0.01
check weight0_is_plain cmp -s "$T/plain.model" "$T/weight0.model"
check weight0_is_plain_state cmp -s "$T/plain.ck.state" "$T/weight0.ck.state"
check weight001_differs test -s "$T/weight001.model" -a -n "$(cmp "$T/plain.model" "$T/weight001.model")"

# Refusals, before any data is read (the data file given does not exist, so reading it first
# would be another error), with no model written. teachers.py writes models dnn-train could
# not use: 119 classes, two class names swapped, 12 coefficients a frame.
PYTHONPATH="$AVFACE_ROOT/tests/ref" python3 - "$T" <<'PY'
import sys
import dnn_sgd as R
T = sys.argv[1]
m = R.read_model(T + '/init.model')
def write(name, **kw):
    net = dict(m, **kw)
    R.write_model('%s/%s.model' % (T, name), net)
# 119 classes: the last output row dropped
write('k119', dims=m['dims'][:-1] + [119], names=m['names'][:119],
      W=[m['W'][0], m['W'][1][:119]], b=[m['b'][0], m['b'][1][:119]])
write('swapped', names=[m['names'][1], m['names'][0]] + m['names'][2:])
R.NFEAT = 12 # header n_feat 12, 12 x 11 inputs
write('feat12', dims=[132] + m['dims'][1:], mean=m['mean'][:132], istd=m['istd'][:132],
      W=[[r[:132] for r in m['W'][0]], m['W'][1]])
PY
printf 'not a model' >"$T/junk.model"
refuse() { # NAME CODE REGEX ARGS...: expect_error, and no -o file
    local name=$1 code=$2 re=$3; shift 3
    rm -f "$T/x.model"
    expect_error "$name" "$code" "$re" -- "$P" --hidden 3 -o "$T/x.model" "$@" "$T/none.frames"
    check "${name}_no_model" test ! -e "$T/x.model"
}
refuse teacher_classes 2 "--teacher $T/k119.model: other classes \\(119, the student has 120\\); give" \
    --teacher "$T/t2.model,$T/k119.model"
refuse teacher_names 2 "--teacher $T/swapped.model: other class names \\(class 0 is 'sil_2', the student's 'sil_1'\\); give" \
    --teacher "$T/swapped.model"
refuse teacher_feat 2 "--teacher $T/feat12.model: other coefficients per frame \\(12, the student reads 13\\); give" \
    --teacher "$T/feat12.model"
refuse teacher_weight_high 2 "--teacher-weight 1.5 is out of range \\[0, 1\\]" \
    --teacher "$T/t2.model" --teacher-weight 1.5
refuse teacher_weight_neg 2 "--teacher-weight -0.1 is out of range" --teacher "$T/t2.model" --teacher-weight -0.1
refuse teacher_weight_nan 2 "--teacher-weight wants a number, got 'nan'" --teacher "$T/t2.model" --teacher-weight nan
refuse teacher_weight_alone 2 "--teacher-weight goes with --teacher" --teacher-weight 0.5
t=$T/t2.model
refuse teacher_too_many 2 "--teacher: at most 8 models" --teacher "$t,$t,$t,$t,$t,$t,$t,$t,$t"
refuse teacher_empty 2 "--teacher wants model files, comma separated, got '$t,'" --teacher "$t,"
refuse teacher_missing 1 "--teacher: cannot open acoustic model '$T/none.model'" --teacher "$t,$T/none.model"
refuse teacher_not_model 1 "--teacher: $T/junk.model: not an avface acoustic model" --teacher "$T/junk.model"
# Memory (issue 12's cap, with the teachers' weights and per-batch buffers): three
# 13 MB teachers of 663 inputs and 4096 units at --batch 8192 need about 960 MB.
"$P" --context causal-50 --hidden 4096 --epochs 1 --val-frac 0 -o "$T/big.model" "$T/sep.frames" 2>/dev/null
refuse teacher_memory 2 "--teacher $T/big.model: training with the teachers up to it would allocate 9[0-9][0-9] MB, at most 900 MB" \
    --batch 8192 --teacher "$T/big.model,$T/big.model,$T/big.model"
"$P" --hidden 3 --epochs 1 --val-frac 0 --batch 8192 --teacher "$T/big.model,$T/big.model" \
    -o "$T/big2.model" "$T/sep.frames" 2>"$T/big2.err"
check teacher_memory_two_fit test $? -eq 0
