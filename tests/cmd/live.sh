# Tests for scripts/live (the real-time pipeline with its latency report) and
# scripts/stage-latency (the figures from the stage logs), and the stage log itself
# (AVFACE_STAGE_LOG, cmd/common/cli.c).
. "$(dirname "$0")/lib.sh"
live=$AVFACE_ROOT/scripts/live
lat=$AVFACE_ROOT/scripts/stage-latency

expect_ok help -- "$live" --help
check help_text grep -q 'latency capture->FACE' "$T/out"
expect_error bad_option 2 "unknown option '--bogus'" -- "$live" --bogus
expect_error replay_missing 1 "no such file" -- "$live" --replay /nonexistent/take
expect_error bad_warmup 2 "--warmup wants seconds" -- "$live" --warmup soon
expect_error out_without_view 2 "drop --no-view" -- "$live" --no-view --out "$T/x.mp4"
expect_error latency_no_logs 1 "no stage logs" -- python3 "$lat" "$T"

# stage-latency on hand-made logs: capture at 1.000/1.033/1.066/1.100 s; FACE read by
# vmc-send 20, 40, 30 ms after capture (in the order 0, 2, 1); the 4th frame has no FACE.
mkdir -p "$T/logs"
cat >"$T/logs/kinect-grab.1.log" <<'EOF'
# kinect-grab 1
f - -9223372036854775808 990000 1
f - -9223372036854775808 1000000 1
f - -9223372036854775808 1033333 1
f - -9223372036854775808 1066666 1
f - -9223372036854775808 1100000 1
EOF
cat >"$T/logs/facemark.2.log" <<'EOF'
# facemark 2
ready 900000
r AUDIO 0 990100
f AUDIO 0 990200 1
r COLOR 0 1001000
f COLOR 0 1008000 2
r COLOR 33333 1034333
f COLOR 33333 1041333 2
r COLOR 66666 1067666
f COLOR 66666 1074666 2
r COLOR 100000 1101000
f COLOR 100000 1108000 2
EOF
cat >"$T/logs/vmc-send.3.log" <<'EOF'
# vmc-send 3
ready 900000
r COLOR 0 1008500
r LANDMARKS 0 1008600
r FACE 0 1020000
r COLOR 33333 1042000
r FACE 66666 1096666
r FACE 33333 1073333
EOF
python3 "$lat" --order kinect-grab,facemark,vmc-send "$T/logs" >"$T/rep" 2>"$T/err"
check latency_exit_ok test $? -eq 0
check latency_line grep -qx 'latency capture->FACE: median 30 ms, p95 39 ms' "$T/rep"
check latency_counts grep -q '4 video frames captured, 3 FACE delivered, 1 lost, 1 out of order' "$T/rep"
# facemark's share: from its COLOR t read to vmc-send's most derived read of t (FACE):
# 19, 39, 29 ms; its hold: COLOR read -> flush, 7 ms; the pipe from the source: 1 ms
python3 "$lat" --order kinect-grab,facemark,vmc-send --json "$T/logs" >"$T/json"
check latency_json python3 -c "
import json
j = json.load(open('$T/json'))
s = {r['stage']: r for r in j['stages']}
assert j['latency_median_ms'] == 30.0 and j['lost'] == 1 and j['out_of_order'] == 1, j
assert abs(s['facemark']['share_median_ms'] - 29.0) < 1e-9, s['facemark']
assert abs(s['kinect-grab -> facemark']['share_median_ms'] - 1.0) < 1e-9, s
assert abs(s['facemark']['hold_median_ms'] - 7.0) < 1e-9, s['facemark']
"
# the first 30 ms left out: latencies 40 and 30 ms (default order: as first seen)
python3 "$lat" --warmup 0.03 "$T/logs" >"$T/rep2"
check latency_warmup grep -qx 'latency capture->FACE: median 35 ms, p95 40 ms' "$T/rep2"
expect_error latency_missing_stage 1 "no log from mlfit" -- python3 "$lat" --order kinect-grab,mlfit "$T/logs"

# The stage log through a real program: framecat passes 3 frames on, flushing each.
PYTHONPATH="$AVFACE_ROOT/tests" python3 -c "
import sys
from frames import frame, audio, end
sys.stdout.buffer.write(frame('AUDIO', 0, 0, audio([0.1])) + frame('AUDIO', 1, 10000, audio([0.2])) + frame('END', 2, 20000, end(2)))
" >"$T/three"
mkdir -p "$T/slog"
AVFACE_STAGE_LOG=$T/slog "$BIN/framecat" --drop LABEL "$T/three" >"$T/three.out"
check stage_log_lines python3 -c "
import glob
f = glob.glob('$T/slog/framecat.*.log')
assert len(f) == 1, f
l = [x.split() for x in open(f[0])]
assert l[0][:2] == ['#', 'framecat'] and l[1][0] == 'ready', l[:2]
r = [x for x in l if x[0] == 'r']; fl = [x for x in l if x[0] == 'f']
assert [(x[1], x[2]) for x in r] == [('AUDIO', '0'), ('AUDIO', '10000'), ('END', '20000')], r
assert [(x[1], x[2], x[4]) for x in fl] == [('AUDIO', '0', '1'), ('AUDIO', '10000', '1'), ('END', '20000', '1')], fl
walls = [int(x[3]) for x in l if x[0] in 'rf']
assert walls == sorted(walls), walls
"
check stage_log_passes cmp -s "$T/three" "$T/three.out"
expect_ok stage_log_bad_dir -- env AVFACE_STAGE_LOG=/nonexistent/dir "$BIN/framecat" --count "$T/three"
check stage_log_bad_dir_warns grep -q "^framecat: cannot write the stage log '/nonexistent/dir/framecat" "$T/err"

# The pipeline on 2 s of a real GRID clip at real-time pace, with the stages that exist in a
# BIN of a subset (the audio stages left out: no audio-visual database needed).
clip=$(shared_path av-real/bbaf2n.mpg) || { skip live_replay "no $clip"; exit 0; }
[ -f "$AVFACE_ROOT/data/face.model" ] || { skip live_replay "no face model (make face-model)"; exit 0; }
command -v ffmpeg >/dev/null || { skip live_replay "no ffmpeg"; exit 0; }
ffmpeg -v error -i "$clip" -t 2 -c:v mpeg2video -q:v 4 -c:a mp2 -f mpeg "$T/clip.mpg"
mkdir -p "$T/bin"
for p in kinect-grab facemark mlfit compose vmc-send framecat; do ln -s "$BIN/$p" "$T/bin/$p"; done
BIN=$T/bin DISPLAY= "$live" --replay "$T/clip.mpg" --port 9 --warmup 0 --log "$T/llog" \
    --save "$T/session" >"$T/lrep" 2>"$T/lerr"
check live_exit_ok test $? -eq 0
check live_latency_line grep -Eq '^latency capture->FACE: median [0-9]+ ms, p95 [0-9]+ ms$' "$T/lrep"
check live_fallback_note grep -q "^live: no $T/bin/plp-extract: running without plp-extract" "$T/lerr"
check live_no_loss grep -Eq '^  ([0-9]+) video frames captured, \1 FACE delivered, 0 lost, 0 out of order' "$T/lrep"
check live_stage_rows bash -c "grep -q '^  facemark ' '$T/lrep' && grep -q '^  mlfit ' '$T/lrep' && grep -q '^  compose ' '$T/lrep'"
"$BIN/framecat" --count "$T/session" >"$T/lcount"
check live_face_frames bash -c "n=\$(awk '\$1 == \"FACE\" {print \$2}' '$T/lcount'); [ \"\${n:-0}\" -ge 45 ]"
# real-time pace: the source's stamps span the clip (a replay at full speed takes a fraction)
check live_paced python3 -c "
import glob
l = [x.split() for x in open(glob.glob('$T/llog/kinect-grab.*.log')[0]) if x.startswith('f ')]
span = (int(l[-1][3]) - int(l[0][3])) / 1e6
assert span > 1.8, span
"
