# Forced alignment accuracy (dnn-align, paper Sec. 4.1) where the truth is known: flite speech
# from bin/tts-label, whose LABEL frames are flite's exact phone timings, aligned with its own
# text on the default acoustic model's posteriors. Prompts: the held-out ARCTIC prompts
# b0440-b0539 (N_PROMPTS of them, default all 100); voices awb (never trained on) and slt (a
# training voice). A boundary is every start and end of a non-silence phone (the phone
# sequences match one to one, both coming from flite's front end); utterances whose
# sequences differ are counted, not scored. Pauses: flite's silences between words, found
# when an aligned silence overlaps one; spurious aligned silences overlap none. Prints one line:
# {"name":"dnn-align", mean absolute boundary error in ms, % within 20 ms, per voice, ...}
# or {"name":"dnn-align","skipped":"no acoustic model"} without data/acoustic.model.
set -euo pipefail
root=${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}
bin=${BIN:-$root/bin}
cd "$root"
MODEL=${MODEL:-data/acoustic.model}
N_PROMPTS=${N_PROMPTS:-100}
if [ ! -f "$MODEL" ] || [ ! -x "$bin/dnn-pspp" ]; then
    echo '{"name":"dnn-align","skipped":"no acoustic model"}'
    exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export OPENBLAS_NUM_THREADS=1
prompts=../shared/speech/cmuarctic.data
[ -f "$prompts" ] || prompts=/work/shared/speech/cmuarctic.data
# (no `| head`: under pipefail its early exit would fail sed with SIGPIPE)
sed -n 's/^( arctic_b0\(4[4-9][0-9]\|5[0-3][0-9]\) "\(.*\)" )$/\2/p' "$prompts" >"$tmp/all"
head -n "$N_PROMPTS" "$tmp/all" >"$tmp/text"

"$bin/dnn-pspp" --model "$MODEL" --classes >"$tmp/classes"
t0=$(date +%s.%N)
for v in awb slt; do
    while IFS= read -r line; do
        printf '%s\n' "$line" >"$tmp/one"
        "$bin/tts-label" --voice "$v" --text-lines "$tmp/one"
    done <"$tmp/text" | "$bin/plp-extract" | "$bin/dnn-pspp" --model "$MODEL" |
        "$bin/dnn-align" --classes "$tmp/classes" --text-file "$tmp/text" ${ALIGN_OPTS:-} | "$bin/framecat" --json |
        grep -E '"(LABEL|END)"' >"$tmp/$v.json"
done
t1=$(date +%s.%N)

python3 - "$tmp" "$t0" "$t1" "$MODEL" <<'EOF'
import json, sys
tmp, t0, t1 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
out = {'name': 'dnn-align', 'prompts': 'arctic_b0440+ (held out)', 'model': sys.argv[4]}
all_err, all_signed, n_utt, n_mismatch = [], [], 0, 0
pauses = {'truth': 0, 'found': 0, 'spurious': 0}


def inner_sils(seq):
    """Spans of the silences between two speech phones."""
    return [p for i, p in enumerate(seq) if p[0] == 'sil' and 0 < i < len(seq) - 1]
for v in ('awb', 'slt'):
    utts, truth, ali = [], [], []
    for line in open('%s/%s.json' % (tmp, v)):
        d = json.loads(line)
        if d['type'] == 'END':
            utts.append((truth, ali))
            truth, ali = [], []
        elif d['state'] == 0:
            truth.append((d['name'], d['t_us'], d['t_us'] + d['duration_us']))
        elif d['state'] == 1:
            ali.append([d['name'], d['t_us'], d['t_us'] + d['duration_us']])
        elif ali:
            ali[-1][2] = d['t_us'] + d['duration_us']
    err = []
    for truth, ali in utts:
        n_utt += 1
        t = [p for p in truth if p[0] != 'sil']
        a = [p for p in ali if p[0] != 'sil']
        if [p[0] for p in t] != [p[0] for p in a]:
            n_mismatch += 1
            continue
        # Pauses inside the utterance: a truth pause is found when an aligned one overlaps it.
        ts, as_ = inner_sils(truth), inner_sils(ali)
        hit = [any(a[1] < t[2] and t[1] < a[2] for a in as_) for t in ts]
        pauses['truth'] += len(ts)
        pauses['found'] += sum(hit)
        pauses['spurious'] += sum(not any(a[1] < t[2] and t[1] < a[2] for t in ts) for a in as_)
        seen = set()
        for (_, ts, te), (_, as_, ae) in zip(t, a):
            for tb, ab in ((ts, as_), (te, ae)):
                if tb not in seen:
                    seen.add(tb)
                    err.append(abs(tb - ab) / 1000.0)
                    all_signed.append((ab - tb) / 1000.0)
    all_err += err
    out[v + '_mean_abs_error_ms'] = round(sum(err) / max(len(err), 1), 1)
    out[v + '_within_20ms_pct'] = round(100.0 * sum(e <= 20 for e in err) / max(len(err), 1), 1)
    out[v + '_boundaries'] = len(err)
out['mean_abs_error_ms'] = round(sum(all_err) / max(len(all_err), 1), 1)
out['within_20ms_pct'] = round(100.0 * sum(e <= 20 for e in all_err) / max(len(all_err), 1), 1)
srt = sorted(all_err)
out['median_error_ms'] = round(srt[len(srt) // 2], 1) if srt else None
out['mean_signed_error_ms'] = round(sum(all_signed) / max(len(all_signed), 1), 1)
out['boundaries'] = len(all_err)
out['pauses_truth'] = pauses['truth']
out['pauses_found'] = pauses['found']
out['pauses_spurious'] = pauses['spurious']
out['utterances'] = n_utt
out['phone_sequence_mismatches'] = n_mismatch
out['seconds'] = round(t1 - t0, 1)
print(json.dumps(out, separators=(',', ':')))
EOF
