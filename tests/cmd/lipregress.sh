# Program tests for lipregress: --help, usage errors, the missing-database and dimension
# mismatch one-line errors, and the frame plumbing on a synthetic database (--random-db with the
# committed face model): one MOUTH per FIT at its t_us, pass-through, 100 Hz output for a
# PSPP-only stream, END segments, the neutral fallback, --visual-only / --audio-only / --blend /
# --dp, --stats. The regression itself is tests/unit/test_lipreg.c's.
. "$(dirname "$0")/lib.sh"
P="$BIN/lipregress"
J() { "$BIN/framecat" --json "$@"; }

expect_ok help -- "$P" --help
check help_usage grep -q '^Usage: lipregress \[options\]' "$T/out"
check help_purpose bash -c "head -1 '$T/out' | grep -q '^lipregress: '"
check help_offline_dp grep -q -- '--dp .*offline' "$T/out"
check help_lookahead grep -q 'Lookahead' "$T/out"
check help_baseline grep -q 'comparison baseline' "$T/out"
check help_pause_mean grep -q -- '--pause-mean .*the neutral choice' "$T/out"
check help_v_trust grep -q -- "--v-trust MS .*Eq. 1's beta x min(1, S / O)" "$T/out"
check help_v_trust_mix grep -q -- "--v-trust-mix .*c^v + (1 - c^v) f" "$T/out"
check help_no_depth grep -q -- "--no-depth .*with --tuned: the FIT comes from a colour-only fit" "$T/out"
check help_v_z_weight grep -q -- "--v-z-weight W .*lambda_z, the weight of the lips' depth" "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$P" --bogus
expect_error needs_value 2 "option '--alpha' needs a value" -- "$P" --alpha
expect_error bad_K 2 "-K" -- "$P" -K 0
expect_error two_modes 2 "exclude each other" -- "$P" --audio-only --blend
expect_error dp_visual_only 2 "--dp" -- "$P" --dp --visual-only
expect_error bad_smooth 2 "--smooth" -- "$P" --smooth -5
expect_error paper_and_average 2 "--paper sets --average 1 --smooth 0" -- "$P" --paper --average 3
expect_error tuned_and_smooth 2 "--tuned sets --average 10 --smooth 20" -- "$P" --tuned --smooth 3
expect_error paper_and_relax 2 "--paper sets" -- "$P" --paper --silence-relax 50
expect_error paper_and_pause_mean 2 "--paper sets .* no --pause-mean" -- "$P" --paper --pause-mean
expect_error bad_relax 2 "--silence-relax" -- "$P" --silence-relax -1
expect_error damped_needs_relax 2 "--silence-relax-damped shapes --silence-relax MS" -- \
    "$P" --silence-relax-damped
expect_error adapt_dp 2 "--adapt adapts the audio half of the greedy search" -- "$P" --adapt --dp
expect_error v_trust_audio_only 2 "--v-trust weighs the lips of the fused KD-tree search" -- \
    "$P" --v-trust 5000 --audio-only
expect_error bad_v_trust_cv 2 "--v-trust-cv" -- "$P" --v-trust 5000 --v-trust-cv 2
expect_error no_depth_needs_tuned 2 "--no-depth selects --tuned's colour-only settings" -- \
    "$P" --no-depth
expect_error bad_v_z_weight 2 "--v-z-weight -1 is out of range" -- "$P" --v-z-weight -1
expect_error v_z_weight_audio_only 2 "--v-z-weight 0 weighs the lips the database search" -- \
    "$P" --v-z-weight 0 --audio-only
expect_error v_z_weight_blend 2 "not with --audio-only, --visual-only or --blend" -- \
    "$P" --v-z-weight 0.5 --blend
expect_error adapt_visual_only 2 "not with --dp, --visual-only" -- "$P" --adapt --visual-only
expect_error bad_adapt_prior 2 "--adapt-prior 0 is out of range" -- "$P" --adapt --adapt-prior 0
expect_error bad_adapt_cv 2 "--adapt-learn-cv 2 is out of range" -- "$P" --adapt-learn-cv 2
expect_error bad_beta_power 2 "--beta-power 0 is out of range" -- "$P" --beta-power 0
expect_error positional 2 "unexpected argument 'x.frames' \(lipregress reads frames on stdin\)" -- \
    "$P" x.frames
expect_error missing_db 1 "cannot read the database '/nonexistent.avdb': make avdb builds" -- \
    "$P" --db /nonexistent.avdb
mkdir -p "$T/empty"
expect_error missing_default_db 1 "build/avdb/default.avdb': make avdb builds" -- \
    env AVFACE_ROOT="$T/empty" "$P"
printf 'not a database' >"$T/bad.avdb"
expect_error corrupt_db 1 "bad.avdb" -- "$P" --db "$T/bad.avdb"

if [ ! -f "$AVFACE_ROOT/data/face.model" ]; then skip face_model "no data/face.model"; exit 0; fi
# exact k-NN (--checks 0): FLANN 1.9.2 shuffles its trees with std::random_device, so two
# runs of a freshly built random database would not pick the same approximate neighbours
DB=(--random-db 2000 --checks 0)

# Every stream in one Python run (its start-up is slow): lines "NAME SECONDS key=value ..."
# (video, audio, ne, nl, nc, sil, cv, lipseed, tracked, end, start, split)
cat >"$T/mk.py" <<'PYEOF'
import random, struct, sys
from frames import frame, end
def make(out, secs, kvs):
    o = dict(video=1, audio=1, ne=53, nl=49, nc=120, sil=-1.0, cv=-1.0, lipseed=1, tracked=1,
             end=1, start=0.0, split=0.0, fitshift=0.0, silfrom=-1.0)
    for kv in kvs:
        k, v = kv.split('=')
        o[k] = float(v)
    ne, nl, nc = int(o['ne']), int(o['nl']), int(o['nc'])
    ra, rl = random.Random(7), random.Random(int(o['lipseed']))
    fr = []
    def pspp(t):
        p = [ra.random() * 0.01 for _ in range(nc)]
        p[ra.randrange(nc)] += 1
        s = sum(p)
        sil = ra.random() * 0.6 if o['sil'] < 0 else o['sil']
        if 0 <= o['silfrom'] <= t / 1e6:
            sil = 0.9
        return frame('PSPP', 0, t, struct.pack('<fI', sil, nc) +
                     struct.pack('<%df' % nc, *[x / s for x in p]))
    def fit(t):
        w = [ra.random() * 0.3 for _ in range(ne)]
        lip = [rl.gauss(0, 1) for _ in range(3 * nl)]
        cv = ra.random() if o['cv'] < 0 else o['cv']
        pl = struct.pack('<I4f3fff', int(o['tracked']), 1, 0, 0, 0, 0, 0, -70, cv, 0.1)
        pl += struct.pack('<I', 0) + struct.pack('<I', ne) + struct.pack('<%df' % ne, *w)
        pl += struct.pack('<I', nl) + struct.pack('<%df' % (3 * nl), *lip)
        # fitshift: the same FIT frames at the same places in the stream, stamped later
        return frame('FIT', 0, t + int(o['fitshift'] * 1e6), pl)
    n = int(secs * 100)
    vt = int(o['start'] * 1e6)
    for i in range(n):
        t = i * 10000
        # video frames come before the audio of their time (as plp-extract's delay makes them)
        while o['video'] and vt <= t + 20000:
            fr.append(fit(vt))
            vt += 33333
        if o['audio']:
            fr.append(pspp(t))
        if o['split'] and i == int(o['split'] * 100):
            fr.append(frame('END', 0, t, end(0)))
    fr.append(frame(777, 0, 5, b'opaque'))
    if o['end']:
        fr.append(frame('END', 0, n * 10000, end(0)))
    open(out, 'wb').write(b''.join(fr))
for line in sys.stdin:
    w = line.split()
    if w:
        make(sys.argv[1] + '/' + w[0], float(w[1]), w[2:])
PYEOF
PYTHONPATH="$AVFACE_ROOT/tests" python3 "$T/mk.py" "$T" <<'LIST'
av 2
av_l2 2 lipseed=2
ao 1.5 video=0
ao2 1 video=0 end=0
late 1.5 start=0.5
seg 2 split=1
sil 0.5 sil=0.9 cv=0.3
sil2 0.5 sil=0.9 cv=0.7
blend 0.5 sil=0.9 cv=0.8
blend0 0.5 sil=0.9 tracked=0
bad_ne 0.3 ne=52
bad_nl 0.3 nl=40
bad_nc 0.3 nc=100 video=0
av_shift 2 fitshift=0.03
ao_pause 1 video=0 sil=0.1 silfrom=0.6
LIST
# t_us of the frames of one type, one per line
times() { J "$1" | grep "\"type\":\"$2\"" | sed 's/.*"t_us":\([0-9-]*\),.*/\1/'; }
count() { "$BIN/framecat" --count "$1" | awk -v t="$2" '$1 == t { print $2 }'; }
nomseq() { J "$1" | grep MOUTH | sed 's/"seq":[0-9]*,//'; }

"$P" "${DB[@]}" <"$T/av" >"$T/o" 2>"$T/err"
check av_exit_ok test $? -eq 0
check av_quiet test ! -s "$T/err"
check av_valid "$BIN/framecat" --validate "$T/o"
J "$T/o" >"$T/av.json"
nfit=$(count "$T/av" FIT)
check av_one_mouth_per_fit test "$(count "$T/o" MOUTH)" = "$nfit" -a "$nfit" -gt 50
times "$T/av" FIT >"$T/t_fit"; times "$T/o" MOUTH >"$T/t_mouth"
check av_mouth_at_fit_times cmp -s "$T/t_fit" "$T/t_mouth"
check av_pass_pspp test "$(count "$T/o" PSPP)" = 200
check av_pass_fit test "$(count "$T/o" FIT)" = "$nfit"
check av_pass_other test "$(count "$T/o" END)$(count "$T/o" unknown-777)" = 11
tail -1 "$T/av.json" >"$T/last"
check av_end_last grep -q '"type":"END"' "$T/last"
# the pass-through frames are the input's, unchanged but for seq
J "$T/av" | grep -v MOUTH | sed 's/"seq":[0-9]*,//' >"$T/j_in"
grep -v MOUTH "$T/av.json" | sed 's/"seq":[0-9]*,//' >"$T/j_out"
check av_frames_unchanged cmp -s "$T/j_in" "$T/j_out"

# audio only: one MOUTH per PSPP frame, at its time (100 Hz)
"$P" "${DB[@]}" <"$T/ao" >"$T/o" 2>"$T/err"
check audio_only_exit_ok test $? -eq 0
times "$T/ao" PSPP >"$T/t_pspp"; times "$T/o" MOUTH >"$T/t_mouth"
check audio_stream_100hz cmp -s "$T/t_pspp" "$T/t_mouth"
check audio_stream_150 test "$(wc -l <"$T/t_mouth")" = 150
# no END at all: the frame reader's error (upstream stopped), exit 1, one line
"$P" "${DB[@]}" <"$T/ao2" >"$T/o" 2>"$T/err"
check audio_no_end_exit_1 test $? -eq 1
check audio_no_end_message grep -q '^lipregress: .*input ended without END' "$T/err"
check audio_no_end_one_line test "$(wc -l <"$T/err")" -eq 1

# video starting 0.5 s into the speech; two segments; the neutral fallback; baselines
"$P" "${DB[@]}" <"$T/late" | J >"$T/late.json"
J "$T/late" >"$T/late_in.json"
"$P" "${DB[@]}" <"$T/seg" | J >"$T/seg.json"
"$P" "${DB[@]}" <"$T/sil" | J >"$T/sil.json"
"$P" "${DB[@]}" <"$T/sil2" | J >"$T/sil2.json"
"$P" --visual-only <"$T/av" | J >"$T/vo.json"
"$P" "${DB[@]}" --blend <"$T/blend" | J >"$T/blend.json"
"$P" "${DB[@]}" --blend <"$T/blend0" | J >"$T/blend0.json"

# --audio-only ignores the lips; the fused regression does not
"$P" "${DB[@]}" --audio-only <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m1"
"$P" "${DB[@]}" --audio-only <"$T/av_l2" >"$T/o"; nomseq "$T/o" >"$T/m2"
check audio_only_ignores_lips cmp -s "$T/m1" "$T/m2"
"$P" "${DB[@]}" <"$T/av_l2" >"$T/o"; nomseq "$T/o" >"$T/m2"
grep MOUTH "$T/av.json" | sed 's/"seq":[0-9]*,//' >"$T/m1"
check fused_uses_lips bash -c "! cmp -s '$T/m1' '$T/m2'"

# --smooth MS: same frames and times, the first output unchanged, the later ones follow
# y_t = k y_{t-1} + (1 - k) w_t with k = exp(-dt / MS) (dt = 10 ms at 100 Hz)
"$P" "${DB[@]}" --audio-only --smooth 0 <"$T/ao" | J >"$T/raw.json"
"$P" "${DB[@]}" --audio-only --smooth 40 <"$T/ao" | J >"$T/sm.json"
check smooth_is_exponential python3 - "$T/raw.json" "$T/sm.json" <<'PYEOF'
import json, math, sys
raw, sm = ([json.loads(l) for l in open(p) if '"MOUTH"' in l] for p in sys.argv[1:3])
assert len(raw) == len(sm) == 150, (len(raw), len(sm))
k, y, moved = math.exp(-10 / 40), None, 0
for r, s in zip(raw, sm):
    assert r["t_us"] == s["t_us"]
    w = r["w_mouth"]
    if y is None:
        y = list(w)
    else:
        dt = (r["t_us"] - t0) / 1e4
        k = math.exp(-10 * round(dt) / 40)
        y = [k * a + (1 - k) * b for a, b in zip(y, w)]
    t0 = r["t_us"]
    assert max(abs(a - b) for a, b in zip(y, s["w_mouth"])) < 1e-4
    moved += max(abs(a - b) for a, b in zip(w, s["w_mouth"])) > 1e-3
assert moved > 50, moved
PYEOF

# --paper is --average 1 --smooth 0 (Sec. 5.3 alone) and the defaults are the paper's;
# --tuned is -K 40 --average 40 --smooth 20 --v-trust 5000 --v-trust-mix (fused; --average 10
# --smooth 20 with --audio-only), the paper's beta, and
# differs from them; the beta rule (--beta-power 2 --beta-scale 3.3, not in --tuned since
# session 7) still changes the fused result when given
"$P" "${DB[@]}" --paper <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m1"
"$P" "${DB[@]}" --average 1 --smooth 0 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m2"
"$P" "${DB[@]}" <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m3"
"$P" "${DB[@]}" --tuned <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m4"
VT=(--v-trust 5000 --v-trust-mix)
"$P" "${DB[@]}" -K 40 --average 40 --smooth 20 "${VT[@]}" --beta-power 2 --beta-scale 3.3 <"$T/av" >"$T/o"
nomseq "$T/o" >"$T/m5"
"$P" "${DB[@]}" -K 40 --average 40 --smooth 20 "${VT[@]}" <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m8"
"$P" "${DB[@]}" --tuned --beta-power 2 --beta-scale 3.3 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m9"
"$P" "${DB[@]}" --tuned --audio-only <"$T/ao_pause" >"$T/o"; nomseq "$T/o" >"$T/m6"
"$P" "${DB[@]}" --audio-only --average 10 --smooth 20 <"$T/ao_pause" >"$T/o"
nomseq "$T/o" >"$T/m7"
check tuned_audio_only_is_average10_smooth20 cmp -s "$T/m6" "$T/m7"
check paper_is_plain_greedy cmp -s "$T/m1" "$T/m2"
check defaults_are_paper cmp -s "$T/m1" "$T/m3"
check tuned_is_K40_average40_smooth20_vtrust cmp -s "$T/m4" "$T/m8"
"$P" "${DB[@]}" --tuned --v-trust 300 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m12"
"$P" "${DB[@]}" -K 40 --average 40 --smooth 20 --v-trust 300 --v-trust-mix <"$T/av" >"$T/o"
nomseq "$T/o" >"$T/m13"
check tuned_keeps_a_given_v_trust cmp -s "$T/m12" "$T/m13"
# --tuned --no-depth (a colour-only FIT, sessions 11 and 14): the fused mode weighs the lips'
# depth 0 and keeps the rest of --tuned, the mix included (session 14; sessions 10-13 took the
# plain factor: it changes the result on this stream, else the check proves little); a given
# --v-z-weight wins; the other modes are --tuned's
"$P" "${DB[@]}" --tuned --no-depth <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m14"
"$P" "${DB[@]}" -K 40 --average 40 --smooth 20 --v-trust 5000 --v-trust-mix --v-z-weight 0 <"$T/av" >"$T/o"
nomseq "$T/o" >"$T/m15"
check tuned_no_depth_is_mixed_v_trust_depthless_lips cmp -s "$T/m14" "$T/m15"
"$P" "${DB[@]}" -K 40 --average 40 --smooth 20 --v-trust 5000 --v-z-weight 0 <"$T/av" >"$T/o"
nomseq "$T/o" >"$T/m15p"
check tuned_no_depth_not_the_plain_factor sh -c '! cmp -s "$1" "$2"' _ "$T/m14" "$T/m15p"
"$P" "${DB[@]}" --tuned --no-depth --v-z-weight 1 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m24"
check tuned_no_depth_keeps_a_given_v_z_weight cmp -s "$T/m24" "$T/m4"
check tuned_no_depth_v_z_weight_matters sh -c '! cmp -s "$1" "$2"' _ "$T/m14" "$T/m24"
check tuned_no_depth_differs_from_tuned sh -c '! cmp -s "$1" "$2"' _ "$T/m14" "$T/m4"
"$P" "${DB[@]}" --tuned --no-depth --audio-only <"$T/ao_pause" >"$T/o"; nomseq "$T/o" >"$T/m16"
check tuned_no_depth_audio_only_unchanged cmp -s "$T/m16" "$T/m6"
# --v-z-weight (lambda_z, session 11): 1 is the paper's (the defaults' output byte for byte);
# 0 and 0.25 weigh the lips' depth down and change the fused result on this stream, in Eq. 1
# and the v-tree alike (also with the full search, which has no tree); --visual-knn too
"$P" "${DB[@]}" --v-z-weight 1 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m17"
check v_z_weight_1_is_the_paper cmp -s "$T/m17" "$T/m3"
"$P" "${DB[@]}" --v-z-weight 0 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m18"
check v_z_weight_0_changes_fused sh -c '! cmp -s "$1" "$2"' _ "$T/m18" "$T/m3"
"$P" "${DB[@]}" --v-z-weight 0.25 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m19"
check v_z_weight_is_graded sh -c '! cmp -s "$1" "$2" && ! cmp -s "$1" "$3"' _ "$T/m19" "$T/m18" "$T/m3"
check v_z_weight_mouth_per_fit test "$(count "$T/o" MOUTH)" = "$(count "$T/av" FIT)"
"$P" "${DB[@]}" --full-search -K 3 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m20"
"$P" "${DB[@]}" --full-search -K 3 --v-z-weight 0 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m21"
check v_z_weight_full_search sh -c '! cmp -s "$1" "$2"' _ "$T/m20" "$T/m21"
"$P" "${DB[@]}" --visual-knn <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m22"
"$P" "${DB[@]}" --visual-knn --v-z-weight 0 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m23"
check v_z_weight_visual_knn sh -c '! cmp -s "$1" "$2"' _ "$T/m22" "$T/m23"
"$P" "${DB[@]}" --tuned --full-search -K 3 <"$T/ao" >"$T/o"
check tuned_full_search_without_v_trust test "$(count "$T/o" MOUTH)" = 150
"$P" "${DB[@]}" --tuned -K 20 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m10"
"$P" "${DB[@]}" -K 20 --average 40 --smooth 20 "${VT[@]}" <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/m11"
check tuned_keeps_a_given_K cmp -s "$T/m10" "$T/m11"
check tuned_K_matters sh -c '! cmp -s "$1" "$2"' _ "$T/m4" "$T/m10"
check tuned_takes_the_beta_rule_when_given cmp -s "$T/m9" "$T/m5"
# the beta rule changes the fused result on this stream (else the checks above prove little)
check beta_rule_matters sh -c '! cmp -s "$1" "$2"' _ "$T/m5" "$T/m8"

# --silence-relax MS: speech, then silence from 0.6 s (audio only: the neutral sequence);
# without it the silent frames are w = 0 at once, with it each one is the previous output
# times exp(-10 ms / MS), source 1 both ways
"$P" "${DB[@]}" --audio-only <"$T/ao_pause" | J >"$T/jump.json"
"$P" "${DB[@]}" --audio-only --silence-relax 50 <"$T/ao_pause" | J >"$T/relax.json"
check silence_relax_decays python3 - "$T/jump.json" "$T/relax.json" <<'PYEOF'
import json, math, sys
jump, relax = ([json.loads(l) for l in open(p) if '"MOUTH"' in l] for p in sys.argv[1:3])
assert len(jump) == len(relax) == 100
k = math.exp(-10 / 50)
prev, n_sil = None, 0
for a, b in zip(jump, relax):
    if a['t_us'] < 600000:
        assert a['w_mouth'] == b['w_mouth'] and a['source'] == 0
    else:
        n_sil += 1
        assert a['source'] == b['source'] == 1 and not any(a['w_mouth'])
        want = [k * x for x in prev]
        assert max(abs(x - y) for x, y in zip(want, b['w_mouth'])) < 1e-6, b['t_us']
    prev = b['w_mouth']
assert n_sil == 40 and max(prev) > 0 and max(prev) < max(relax[59]['w_mouth']) * 0.01
PYEOF
check tuned_is_not_paper bash -c "! cmp -s '$T/m1' '$T/m4'"
# --silence-relax-damped: the same stream's silent frames follow w_s (1 + L/tau) exp(-L/tau)
# from the last speech output w_s (L = 10 ms, 20 ms, ...): held above the first-order decay
"$P" "${DB[@]}" --audio-only --silence-relax 50 --silence-relax-damped <"$T/ao_pause" | J >"$T/damped.json"
check silence_relax_damped_shape python3 - "$T/jump.json" "$T/damped.json" <<'PYEOF'
import json, math, sys
jump, damp = ([json.loads(l) for l in open(p) if '"MOUTH"' in l] for p in sys.argv[1:3])
assert len(jump) == len(damp) == 100
ws, L, n_sil = None, 0, 0
for a, b in zip(jump, damp):
    if a['t_us'] < 600000:
        assert a['w_mouth'] == b['w_mouth'] and a['source'] == 0
        ws = a['w_mouth']
    else:
        n_sil += 1
        L += 10 / 50
        g = (1 + L) * math.exp(-L)
        assert b['source'] == 1
        assert max(abs(g * x - y) for x, y in zip(ws, b['w_mouth'])) < 1e-6, b['t_us']
        if n_sil == 1:
            assert g > math.exp(-L) + 0.01 and max(ws) > 0.05
assert n_sil == 40
PYEOF

# --dp: the same MOUTH times, written at END; its AvE <= greedy's; --stats
"$P" "${DB[@]}" --stats <"$T/av" >"$T/o" 2>"$T/err_g"
"$P" "${DB[@]}" --stats --dp <"$T/av" >"$T/o_dp" 2>"$T/err_dp"
times "$T/o_dp" MOUTH >"$T/t_mouth"
check dp_mouth_at_fit_times cmp -s "$T/t_fit" "$T/t_mouth"
check stats_line grep -Eq '^lipregress: [0-9]+ frames, [0-9.]+ ms per frame \(regression CPU\), AvE [0-9.]+ \(greedy' "$T/err_g"
check stats_frames grep -q "^lipregress: $nfit frames" "$T/err_g"
check stats_no_v_trust_line bash -c "! grep -q -- --v-trust '$T/err_g'"
# --v-trust: its --stats line (the running means and the factor on beta), the MOUTH frames
# still one per FIT
"$P" "${DB[@]}" --v-trust 5000 --stats <"$T/av" >"$T/o_vt" 2>"$T/err_vt"
check v_trust_stats grep -Eq '^lipregress: --v-trust S [0-9.e+-]+ O [0-9.e+-]+ over [0-9]+ frames, beta x [01]\.[0-9]{3}$' "$T/err_vt"
check v_trust_mouths test "$(count "$T/o_vt" MOUTH)" = "$nfit"
"$P" "${DB[@]}" --v-trust 5000 --v-trust-mix <"$T/av" >"$T/o_vm"
check v_trust_mix_mouths test "$(count "$T/o_vm" MOUTH)" = "$nfit"
"$P" "${DB[@]}" --full-search -K 5 <"$T/ao" >"$T/o"
check full_search_runs test "$(count "$T/o" MOUTH)" = 150

# The PSPP period rule (latency): a FIT's MOUTH comes as soon as the PSPP within 10 ms
# before its time has arrived, not after the next PSPP, with the same MOUTH frames as the
# wait-for-a-later-PSPP rule (--pspp-period-ms 0); --audio-lag L matches the PSPP at or before
# t - L: on the same stream with every FIT stamped 30 ms later, --audio-lag 30 gives the
# same mouths (30 ms later).
"$P" "${DB[@]}" <"$T/av" | J >"$T/period.json"
"$P" "${DB[@]}" --pspp-period-ms 0 <"$T/av" | J >"$T/wait.json"
"$P" "${DB[@]}" --tuned <"$T/seg" >"$T/o"; nomseq "$T/o" >"$T/m1"
"$P" "${DB[@]}" --tuned --pspp-period-ms 0 <"$T/seg" >"$T/o"; nomseq "$T/o" >"$T/m2"
check period_rule_same_mouths_segments cmp -s "$T/m1" "$T/m2"
"$P" "${DB[@]}" --audio-lag 30 <"$T/av_shift" | J >"$T/lag.json"
check period_and_lag python3 - "$T/period.json" "$T/wait.json" "$T/lag.json" "$T/av.json" <<'PYEOF'
import json, sys
P, W, L, A = ([json.loads(l) for l in open(p)] for p in sys.argv[1:5])
def newest_pspp_before_mouths(fs):
    newest, out = None, []
    for f in fs:
        if f['type'] == 'PSPP':
            newest = f['t_us']
        elif f['type'] == 'MOUTH':
            out.append((f['t_us'], newest))
    return out
mp = [f for f in P if f['type'] == 'MOUTH']
mw = [f for f in W if f['type'] == 'MOUTH']
assert len(mp) == len(mw) > 50
for a, b in zip(mp, mw):
    assert a['t_us'] == b['t_us'] and a['w_mouth'] == b['w_mouth'] and a['source'] == b['source']
# the stream places each FIT before the PSPP 20 ms before it: the period rule writes its
# MOUTH right after the PSPP at or within 10 ms before the FIT; the other rule after a later one
early = newest_pspp_before_mouths(P)
assert all(n is not None and t - 10000 < n <= t for t, n in early), early[:5]
late = newest_pspp_before_mouths(W)
assert all(n is not None and n > t for t, n in late[:-1]), late[:5]
ml = [f for f in L if f['type'] == 'MOUTH']
ma = [f for f in A if f['type'] == 'MOUTH']
assert len(ml) == len(ma)
for a, b in zip(ml, ma):
    assert a['t_us'] == b['t_us'] + 30000 and a['w_mouth'] == b['w_mouth'], (a['t_us'], b['t_us'])
PYEOF
# a PSPP closer than the period to the one before it, arriving after a match it would have
# changed, is an error (exit 1, one line); with --pspp-period-ms 0 the stream is fine
PYTHONPATH="$AVFACE_ROOT/tests" python3 - "$T/irregular" <<'PYEOF'
import random, struct, sys
from frames import frame, end
r = random.Random(3)
def pspp(t):
    p = [r.random() for _ in range(120)]
    s = sum(p)
    return frame('PSPP', 0, t, struct.pack('<fI', 0.1, 120) + struct.pack('<120f', *[x / s for x in p]))
def fit(t):
    pl = struct.pack('<I4f3fff', 1, 1, 0, 0, 0, 0, 0, -70, 0.9, 0.1)
    pl += struct.pack('<I', 0) + struct.pack('<I', 53) + struct.pack('<53f', *[0.1] * 53)
    pl += struct.pack('<I', 49) + struct.pack('<147f', *[r.gauss(0, 1) for _ in range(147)])
    return frame('FIT', 0, t, pl)
fr = [pspp(0), pspp(10000), fit(15000), pspp(14000), pspp(24000), frame('END', 0, 24000, end(0))]
open(sys.argv[1], 'wb').write(b''.join(fr))
PYEOF
"$P" "${DB[@]}" <"$T/irregular" >"$T/o" 2>"$T/err"
check irregular_pspp_exit_1 test $? -eq 1
check irregular_pspp_message grep -q "^lipregress: PSPP frame at t_us=14000 came after the match of a FIT at t_us=15000 was made with the PSPP at t_us=10000.*--pspp-period-ms 0" "$T/err"
check irregular_pspp_one_line test "$(wc -l <"$T/err")" -eq 1
"$P" "${DB[@]}" --pspp-period-ms 0 <"$T/irregular" >"$T/o" 2>"$T/err"
check irregular_pspp_period_0_ok test $? -eq 0 -a "$(count "$T/o" MOUTH)" = 1
expect_error bad_audio_lag 2 "--audio-lag" -- "$P" --audio-lag -1
expect_error bad_pspp_period 2 "--pspp-period-ms" -- "$P" --pspp-period-ms x
check help_audio_lag grep -q -- '--audio-lag MS' <("$P" --help)

# the JSON checks, in one Python run
python3 - "$T" <<'PYEOF'
import json, math, re, sys
T = sys.argv[1]
def load(name): return [json.loads(l) for l in open(T + '/' + name)]
def mouths(fs): return [f for f in fs if f['type'] == 'MOUTH']
def check(name, fn):
    try:
        fn()
        print('PASS ' + name)
    except Exception as e:
        print('FAIL %s: %r' % (name, e))
def av_mouth_fields():
    m = mouths(load('av.json'))
    assert m
    for f in m:
        assert f['n_exp'] == 53 and len(f['w_mouth']) == 53
        assert f['source'] in (0, 1) and f['c_audio'] in (0, 1)
        want = 0 if f['c_visual'] == 0 else 2.7 * math.exp(-f['c_audio'] / f['c_visual'])
        assert abs(f['beta'] - want) < 1e-4 * (1 + want), f
def late_video():
    fit = [f['t_us'] for f in load('late_in.json') if f['type'] == 'FIT']
    m = [f['t_us'] for f in mouths(load('late.json'))]
    assert set(fit) <= set(m), 'a FIT without MOUTH'
    early = [t for t in m if t not in fit]
    assert early == list(range(0, early[-1] + 1, 10000)), early
    assert 300000 <= early[-1] < 500000, early[-1]
    assert sorted(m) == m
def segments():
    seg, fits, ms = 0, [set(), set()], [set(), set()]
    for f in load('seg.json'):
        if f['type'] == 'FIT': fits[min(seg, 1)].add(f['t_us'])
        if f['type'] == 'MOUTH': ms[min(seg, 1)].add(f['t_us'])
        if f['type'] == 'END': seg += 1
    assert seg == 2 and fits[0] and fits[1] and fits == ms, (len(fits[0]), len(ms[0]))
def neutral_fallback():
    m = mouths(load('sil.json'))
    assert m and all(f['source'] == 1 and f['c_audio'] == 0 and not any(f['w_mouth']) for f in m)
def silence_good_video_regresses():
    m = mouths(load('sil2.json'))
    assert m and all(f['source'] == 0 and abs(f['beta'] - 2.7) < 1e-5 for f in m)
def w_is_w_exp(name, tol):
    fit, n = {}, 0
    for f in load(name):
        if f['type'] == 'FIT': fit[f['t_us']] = f['w_exp']
        if f['type'] == 'MOUTH':
            assert max(abs(a - b) for a, b in zip(f['w_mouth'], fit[f['t_us']])) <= tol
            n += 1
    assert n == len(fit) > 10, (n, len(fit))
def blend_neutral_both_low():
    m = mouths(load('blend0.json'))
    assert m and all(f['source'] == 1 and not any(f['w_mouth']) for f in m)
def dp_ave_le_greedy():
    g = float(re.search(r'AvE ([0-9.]+) \(greedy', open(T + '/err_g').read()).group(1))
    d = float(re.search(r'AvE ([0-9.]+) \(dp', open(T + '/err_dp').read()).group(1))
    assert 0 < d <= g * (1 + 1e-6), (d, g)
check('av_mouth_fields', av_mouth_fields)
check('late_video', late_video)
check('segments', segments)
check('neutral_fallback', neutral_fallback)
check('silence_good_video_regresses', silence_good_video_regresses)
check('visual_only_is_w_exp', lambda: w_is_w_exp('vo.json', 0))
check('blend_visual_when_silent', lambda: w_is_w_exp('blend.json', 1e-6))
check('blend_neutral_both_low', blend_neutral_both_low)
check('dp_ave_le_greedy', dp_ave_le_greedy)
PYEOF

# dimension mismatches: one line naming both numbers, exit 1, no output
expect_error fit_n_exp_mismatch 1 "n_exp = 52.*n_exp = 53.*make avdb" -- "$P" "${DB[@]}" <"$T/bad_ne"
expect_error fit_n_lip_mismatch 1 "n_lip = 40 \(dim_v 120\).*dim_v = 147" -- "$P" "${DB[@]}" <"$T/bad_nl"
expect_error pspp_classes_mismatch 1 "n_classes = 100.*dim_a = 120.*acoustic model" -- "$P" "${DB[@]}" <"$T/bad_nc"

# --adapt: the audio-only search beside the fused one leaves the fused path alone (the map never
# applied: --adapt-apply-cv 0 gives the plain output); audio-only with the map learned from
# every FIT: the test FITs' w_exp are uniform in [0, 0.3] whatever the audio, so the least-
# squares map from the audio half to them tends to their mean 0.15 (gain 0): the adapted
# output ends nearer 0.15 than the plain one, and --stats counts the frames learned
"$P" "${DB[@]}" <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/a0"
"$P" "${DB[@]}" --adapt --adapt-apply-cv 0 <"$T/av" >"$T/o"; nomseq "$T/o" >"$T/a1"
check adapt_unapplied_is_plain cmp -s "$T/a0" "$T/a1"
"$P" "${DB[@]}" --audio-only <"$T/av" | J >"$T/ao_plain.json"
"$P" "${DB[@]}" --audio-only --adapt --adapt-learn-cv 0 --adapt-prior 1 --stats <"$T/av" 2>"$T/ad.err" |
    J >"$T/ao_adapt.json"
check adapt_stats grep -Eq '^lipregress: --adapt learned on [1-9][0-9]* frames, applied on [1-9]' "$T/ad.err"
check adapt_learns_the_speaker python3 - "$T/ao_plain.json" "$T/ao_adapt.json" <<'PYEOF'
import json, sys
plain, adapt = ([json.loads(l) for l in open(p) if '"MOUTH"' in l] for p in sys.argv[1:3])
assert len(plain) == len(adapt) and len(plain) > 40, len(plain)
def dev(rows):
    rows = [r for r in rows[-20:] if r["c_audio"] > 0]
    assert rows
    return sum(abs(w - 0.15) for r in rows for w in r["w_mouth"]) / sum(len(r["w_mouth"]) for r in rows)
assert dev(adapt) < 0.5 * dev(plain), (dev(adapt), dev(plain))
PYEOF

# A real database: one avsynth session through wav2frames | plp-extract | dnn-pspp and
# avdb-build. The same speech, regressed audio-only, gives back the session's mouth: against
# avsynth's ground truth (truth.frames, FACE w_exp at 100 Hz) the jaw and mouth weights of the
# speech frames are within 0.03 on average (the database's own reconstruction is ~0.02; the
# truth 200 ms off is ~0.04).
acoustic="$AVFACE_ROOT/data/acoustic.model"
if [ ! -f "$acoustic" ] || [ ! -x "$BIN/avdb-build" ]; then skip real_db "no $acoustic or avdb-build"; exit 0; fi
S="$T/sess"
if ! "$BIN/avsynth" --out "$S" --count 1 --seed 3 -q >"$T/avsynth.log" 2>&1; then
    fail avsynth "$(head -c 300 "$T/avsynth.log")"; exit 0
fi
"$BIN/wav2frames" "$S/audio.wav" | "$BIN/plp-extract" | "$BIN/dnn-pspp" >"$T/pspp.frames"
"$BIN/avdb-build" --session "$S" -o "$T/s.avdb" -q <"$T/pspp.frames" 2>"$T/err"
check real_db_built test -s "$T/s.avdb"
"$P" --db "$T/s.avdb" --checks 0 --audio-only <"$T/pspp.frames" | J | grep MOUTH >"$T/real.json"
J "$S/truth.frames" | grep '"FACE"' >"$T/truth.json"
check real_db_reproduces python3 - "$T/real.json" "$T/truth.json" <<'PYEOF'
import bisect, json, sys
m = [json.loads(l) for l in open(sys.argv[1])]
tr = [json.loads(l) for l in open(sys.argv[2])]
tt = [f['t_us'] for f in tr]
# the jaw and mouth expressions: jawForward .. mouthUpperUp_R in the ICT order
errs = []
for f in m:
    if f['source'] != 0:
        continue
    w = tr[min(bisect.bisect_left(tt, f['t_us']), len(tt) - 1)]['w_exp']
    errs.append(sum(abs(a - b) for a, b in zip(f['w_mouth'][24:51], w[24:51])) / 27)
assert len(errs) > 100 and len(errs) < len(m), (len(errs), len(m))
mae = sum(errs) / len(errs)
print("real_db MAE %.4f over %d speech frames" % (mae, len(errs)), file=sys.stderr)
assert mae < 0.03, mae
PYEOF

# issue 9: the session's database stores the weighted lip-vector index of --v-z-weight 0
# (avdb-build's default, schemas/avdb.md section 11), which --tuned --no-depth loads instead
# of building it at start-up. The same file without it — section 11 dropped by an independent
# writer of the layout: version 1, 10 sections, every other byte as it was, so the same
# randomized a- and v-trees — builds the tree at start-up; the MOUTH frames are the same byte
# for byte (the tree is deterministic), and --stats says which it was.
python3 - "$T/s.avdb" "$T/s1.avdb" <<'PYEOF'
import struct, sys, zlib
b = bytearray(open(sys.argv[1], 'rb').read())
assert struct.unpack_from('<II', b, 8)[0] == 2 and struct.unpack_from('<I', b, 16)[0] == 11
o10, s10 = struct.unpack_from('<QQ', b, 256 + 9 * 32 + 8)
b = b[:o10 + s10]                      # up to the end of section 10 (index_v)
b[576:640] = bytes(64)                 # the 11th table entry: padding before section 1 now
struct.pack_into('<I', b, 8, 1)
struct.pack_into('<I', b, 16, 10)
struct.pack_into('<Q', b, 24, len(b))
struct.pack_into('<I', b, 20, 0)
struct.pack_into('<I', b, 20, zlib.crc32(bytes(b[:576])) & 0xffffffff)
open(sys.argv[2], 'wb').write(b)
PYEOF
"$P" --db "$T/s.avdb" --tuned --no-depth --stats <"$T/av" >"$T/vw_loaded" 2>"$T/vw_loaded.err"
"$P" --db "$T/s1.avdb" --tuned --no-depth --stats <"$T/av" >"$T/vw_built" 2>"$T/vw_built.err"
check vindex_loaded_stats grep -Eq '^lipregress: start-up [0-9.]+ s \([0-9.]+ s CPU\); v-tree \(z weight 0\): loaded from the database, [0-9]+ ms CPU$' "$T/vw_loaded.err"
check vindex_old_file_built_stats grep -Eq '^lipregress: start-up .*; v-tree \(z weight 0\): built at start-up, [0-9]+ ms CPU$' "$T/vw_built.err"
check vindex_loaded_has_mouth grep -q MOUTH <(J "$T/vw_loaded")
check vindex_loaded_same_as_built cmp -s "$T/vw_loaded" "$T/vw_built"
"$P" --db "$T/s.avdb" --tuned --no-depth --v-z-weight 0.5 --stats <"$T/av" >/dev/null 2>"$T/vw_half.err"
check vindex_other_weight_built grep -q 'v-tree (z weight 0.5): built at start-up' "$T/vw_half.err"
"$P" --db "$T/s.avdb" --tuned --stats <"$T/av" >/dev/null 2>"$T/vw_rgbd.err"
check vindex_rgbd_no_v_tree_line grep -Eq '^lipregress: start-up [0-9.]+ s \([0-9.]+ s CPU\)$' "$T/vw_rgbd.err"
