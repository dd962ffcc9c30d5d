# Eye blinks from facemark --refine-eyes (point set 3) and mlfit's aperture mapping
# (lib/fit/blink.h, session 16): per take and mode (RGB-D; colour = the take's H.264 clip,
# mlfit --no-depth), the Pearson r and mean absolute error of the FIT's eyeBlink_L/_R against
# avsynth's truth (the FIT's times, the truth at or after each), the true blinks (truth > 0.5)
# and how many the estimate finds (> 0.5 within 100 ms), the false ones (estimate > 0.5 with no
# true blink within 100 ms), both eyes counted; and whether every FIT field but eyeBlink_L/_R
# is byte-identical to facemark --refine-lips's (mouth_identical; the fit's own eyeBlink's r
# beside, plain_r). split "tune": the renders the defaults were chosen on (scripts/fit-takes
# cathy-tune, look-1, train-2, in build/blink/); "heldout": the demo take and the n16- takes of
# build/fusion16/takes, n16b- too (skipped when absent). Then the real GRID clips (no truth): the blinks
# detected per eye. BLINK_TAKES="DIR..." for other takes (split "other").
set -euo pipefail
cd "$AVFACE_ROOT"
B=${BIN:-bin}
export OPENBLAS_NUM_THREADS=1
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
eval_py=$tmp/eval.py
cat >"$eval_py" <<'PY'
import bisect, csv, json, math, subprocess, sys
B, name, take, split, mode, eyes, lips, truth = sys.argv[1:9]
def fits(p):
    out = subprocess.run([B + '/framecat', '--json', '--only', 'FIT', p], capture_output=True,
                         text=True, check=True).stdout
    return [json.loads(l) for l in out.splitlines()]
names = subprocess.run([B + '/mlshape', '--list'], capture_output=True, text=True).stdout.split('\n')
idx = {l.split()[2]: int(l.split()[1]) for l in names if l.startswith('exp ') and len(l.split()) == 3}
iL, iR = idx['eyeBlink_L'], idx['eyeBlink_R']
E, P = fits(eyes), fits(lips)
same = len(E) == len(P) > 0
for a, b in zip(E, P):
    wa, wb = list(a['w_exp']), list(b['w_exp'])
    for i in (iL, iR):
        wa[i] = wb[i] = 0
    same = same and wa == wb and all(a[k] == b[k] for k in a if k not in ('w_exp', 'seq'))
rows = list(csv.DictReader(open(truth)))
tt = [float(r['t']) for r in rows]
def pearson(a, b):
    n = len(a); ma, mb = sum(a) / n, sum(b) / n
    sa = math.sqrt(sum((x - ma) ** 2 for x in a)); sb = math.sqrt(sum((y - mb) ** 2 for y in b))
    return sum((x - ma) * (y - mb) for x, y in zip(a, b)) / (sa * sb) if sa > 0 and sb > 0 else float('nan')
def segs(ts, v):
    s, start, prev = [], None, None
    for t, x in zip(ts, v):
        if x > 0.5 and start is None: start = t
        if x <= 0.5 and start is not None: s.append((start, prev)); start = None
        prev = t
    if start is not None: s.append((start, prev))
    return s
out = {'name': name, 'take': take, 'split': split, 'mode': mode, 'frames': len(E)}
nt = nd = nf = 0
for side, col, i in (('L', 'eyeBlinkLeft', iL), ('R', 'eyeBlinkRight', iR)):
    tv = [float(r[col]) for r in rows]
    ts, est, plain, tru = [], [], [], []
    for a, b in zip(E, P):
        t = a['t_us'] / 1e6; k = bisect.bisect_left(tt, t - 1e-6)
        if k >= len(tt): continue
        ts.append(t); est.append(a['w_exp'][i]); plain.append(b['w_exp'][i]); tru.append(tv[k])
    T, S = segs(tt, tv), segs(ts, est)
    nt += len(T)
    nd += sum(1 for a, b in T if any(s0 <= b + 0.1 and s1 >= a - 0.1 for s0, s1 in S))
    nf += sum(1 for a, b in S if not any(t0 <= b + 0.1 and t1 >= a - 0.1 for t0, t1 in T))
    r = pearson(est, tru)
    out['r_' + side] = round(r, 3) if r == r else None
    out['mae_' + side] = round(sum(abs(x - y) for x, y in zip(est, tru)) / len(est), 4)
    pr = pearson(plain, tru)
    out['plain_r_' + side] = round(pr, 3) if pr == pr else None
    out['plain_max_' + side] = round(max(plain), 3)
out.update(blinks=nt, detected=nd, false=nf, mouth_identical=same)
print(json.dumps(out))
PY

# run TAKE-DIR MODE FACEMARK-OPTS...: the FIT frames on stdout
run() {
    local dir=$1 mode=$2; shift 2
    if [ "$mode" = colour ]; then
        "$B/kinect-grab" --replay "$dir/take.mp4" --fov "$(cat "$dir/fov.txt")" 2>/dev/null |
            "$B/framecat" --drop AUDIO | "$B/facemark" "$@" | "$B/mlfit" --no-depth --drop-input
    else
        "$B/kinect-grab" --replay "$dir" 2>/dev/null | "$B/framecat" --drop AUDIO |
            "$B/facemark" "$@" | "$B/mlfit" --drop-input
    fi
}

takes=()
if [ -n "${BLINK_TAKES:-}" ]; then
    for d in $BLINK_TAKES; do takes+=("other:$d"); done
else
    for n in cathy-tune look-1 train-2; do
        scripts/fit-takes "$n" "build/blink/$n" >&2
        takes+=("tune:build/blink/$n")
    done
    [ -s build/demo/take/truth.frames ] && takes+=("heldout:build/demo/take")
    for d in build/fusion16/takes/n16*; do
        [ -s "$d/truth.frames" ] && takes+=("heldout:$d")
    done
fi
for st in "${takes[@]}"; do
    split=${st%%:*} dir=${st#*:}
    "$B/face2csv" <"$dir/truth.frames" >"$tmp/truth.csv"
    for mode in rgbd colour; do
        [ "$mode" = colour ] && [ ! -s "$dir/take.mp4" ] && continue
        run "$dir" $mode --refine-lips --refine-eyes >"$tmp/eyes.fit"
        run "$dir" $mode --refine-lips >"$tmp/lips.fit"
        python3 "$eval_py" "$B" blink "$(basename "$dir")" "$split" $mode "$tmp/eyes.fit" \
            "$tmp/lips.fit" "$tmp/truth.csv"
    done
done

# The real GRID clips: no truth, the blinks the estimate finds (> 0.5, per eye).
[ -n "${BLINK_TAKES:-}" ] && exit 0
shared=${AVFACE_SHARED:-}
[ -n "$shared" ] || for shared in "$AVFACE_ROOT/../shared" /work/shared; do [ -d "$shared" ] && break; done
for clip in "$shared"/av-real/*.mpg; do
    [ -f "$clip" ] || continue
    "$B/kinect-grab" --replay "$clip" 2>/dev/null | "$B/framecat" --drop AUDIO |
        "$B/facemark" --refine-lips --refine-eyes | "$B/mlfit" --no-depth --drop-input |
        "$B/framecat" --json --only FIT | python3 -c "
import json, subprocess, sys
names = subprocess.run(['$B/mlshape', '--list'], capture_output=True, text=True).stdout.split('\n')
idx = {l.split()[2]: int(l.split()[1]) for l in names if l.startswith('exp ') and len(l.split()) == 3}
F = [json.loads(l) for l in sys.stdin]
out = {'name': 'blink-real', 'clip': '$(basename "$clip")', 'frames': len(F)}
for side in 'LR':
    v = [f['w_exp'][idx['eyeBlink_' + side]] for f in F]
    on = [i for i in range(len(v)) if v[i] > 0.5 and (i == 0 or v[i - 1] <= 0.5)]
    out['detected_' + side] = len(on)
    out['at_frames_' + side] = on
print(json.dumps(out))"
done
