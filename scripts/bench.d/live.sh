#!/usr/bin/env bash
# Capture -> FACE latency of the whole real-time pipeline (issue 11 targets: median <= 40 ms,
# p95 <= 60 ms at 30 fps with every stage; no frame lost or reordered over 10 minutes at
# real-time pace). The held-out take awb-hand (scripts/make-take), looped into a
# LIVE_MINUTES-long recording (the same images and sound again, timestamps continuing),
# replayed by scripts/live at capture pace through every stage into vmc-send and a local VMC
# receiver (127.0.0.1, counting datagrams); no view (the window or MP4 is not part of
# capture -> FACE). Latency leaves out the first 2 s (stages warming up).
#   scripts/bench live                  the latency figure: 1 minute (~1.5 min in all)
#   BENCH_LONG=1 scripts/bench live     the long mode: the 10-minute run (no frame lost or
#                                       reordered); LIVE_MINUTES=M sets any length
# One JSON line on stdout: the figures, each stage's share (where the time goes, whatever
# the load), the machine's load average before and after, how far the replay fell behind its
# schedule (a busy machine cannot decode the recording in real time: then the latency from
# the schedule is the honest one), and how late the source handed out AUDIO after each
# chunk's last sample. The stage table (scripts/stage-latency) goes to stderr.
set -euo pipefail
cd "${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}"
BIN=${BIN:-bin}
if [ -n "${BENCH_LONG:-}" ]; then minutes=${LIVE_MINUTES:-10}; else minutes=${LIVE_MINUTES:-1}; fi
take=build/bench/takes/awb-hand
if [ ! -s build/avdb/default.avdb ] || [ ! -f data/face.model ]; then
    echo '{"name":"live","error":"no build/avdb/default.avdb or data/face.model (make avdb)"}'
    exit 0
fi
scripts/make-take awb-hand "$take" >&2
tmp=$(mktemp -d)
rpid=
# Beside the take (hard links: a recording's paths must stay inside it, no symlinks out);
# one per run, so that a short run and the long one can go at the same time.
loop=build/bench/live-loop.$$
trap '[ -n "$rpid" ] && kill "$rpid" 2>/dev/null; rm -rf "$tmp" "$loop"' EXIT
rm -rf "$loop"
python3 - "$take" "$loop" "$minutes" <<'PY'
import os, shutil, sys, wave
src, dst, minutes = sys.argv[1], sys.argv[2], float(sys.argv[3])
os.makedirs(dst)
for d in ("color", "depth"):
    os.makedirs(os.path.join(dst, d))
    for f in os.listdir(os.path.join(src, d)):
        os.link(os.path.join(src, d, f), os.path.join(dst, d, f))
shutil.copy(os.path.join(src, "camera.json"), os.path.join(dst, "camera.json"))
rows = [l.split() for l in open(os.path.join(src, "video.txt")) if l.strip() and l[0] != "#"]
w = wave.open(os.path.join(src, "audio.wav"))
rate, pcm = w.getframerate(), w.readframes(w.getnframes())
n_samples = len(pcm) // 2
period_us = n_samples * 1000000 // rate          # one loop: the sound's length
period_us -= period_us % 33333                   # keep the 30 fps grid across loops
n_samples = period_us * rate // 1000000
loops = max(1, int(minutes * 60e6 // period_us))
with open(os.path.join(dst, "video.txt"), "w") as out:
    out.write("# index t_us color depth (take %s looped %d times)\n" % (src, loops))
    k = 0
    for i in range(loops):
        for r in rows:
            t = int(r[1])
            if t >= period_us:
                continue
            out.write("%d %d %s %s\n" % (k, i * period_us + t, r[2], r[3]))
            k += 1
o = wave.open(os.path.join(dst, "audio.wav"), "wb")
o.setnchannels(1), o.setsampwidth(2), o.setframerate(rate)
for i in range(loops):
    o.writeframes(pcm[:2 * n_samples])
o.close()
PY
python3 - "$tmp/port" "$tmp/count" <<'PY' &
import os, socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
s.bind(('127.0.0.1', 0))
open(sys.argv[1] + '.tmp', 'w').write(str(s.getsockname()[1]))
os.rename(sys.argv[1] + '.tmp', sys.argv[1])
s.settimeout(1800)
n = 0
while True:
    d = s.recv(65536)
    if d == b'STOP':
        break
    n += d.startswith(b'#bundle') or d.startswith(b'/VMC/Ext/Blend/Apply')
open(sys.argv[2], 'w').write(str(n))
PY
rpid=$!
k=0
while [ ! -s "$tmp/port" ] && [ $k -lt 400 ]; do sleep 0.05; k=$((k + 1)); done
port=$(cat "$tmp/port")
load0=$(cut -d' ' -f1 /proc/loadavg)
BIN=$(cd "$BIN" && pwd) DISPLAY= scripts/live --replay "$loop" --no-view --port "$port" \
    --log "$tmp/log" --save "$tmp/session" >"$tmp/report" 2>"$tmp/err" || true
if ! grep -q '^latency' "$tmp/report"; then
    printf STOP >"/dev/udp/127.0.0.1/$port"
    msg=$(grep -v '^live: kinect-grab' "$tmp/err" | head -1 | tr '"\\' "''")
    echo "{\"name\":\"live\",\"error\":\"pipeline failed: $msg\"}"
    exit 0
fi
load1=$(cut -d' ' -f1 /proc/loadavg)
printf STOP >"/dev/udp/127.0.0.1/$port"
wait "$rpid" || true
rpid=
echo "live: $minutes min replay, load average $load0 before, $load1 after" >&2
cat "$tmp/report" >&2
order=$(sed -n 's/^live: //p' "$tmp/err" | head -1 | sed 's/ | /,/g')
python3 scripts/stage-latency --order "$order" --warmup 2 --json "$tmp/log" >"$tmp/json"
python3 - "$tmp/json" "$tmp/count" "$minutes" "$tmp/log" "$tmp/session" "$BIN" "$load0" "$load1" <<'PY'
import glob, json, subprocess, sys
j = json.load(open(sys.argv[1]))
got = int(open(sys.argv[2]).read() or 0)
# How late the source hands out AUDIO: each frame's hand-over minus its time, less the
# median of the same for COLOR (the two clocks' offset).
logs = {open(p).readline().split()[1]: p for p in glob.glob(sys.argv[4] + "/*.log")}
src = [l.split() for l in open(logs["kinect-grab"]) if l.startswith("f ")]
walls = [int(p[3]) for p in src for _ in range(int(p[4]))]
first = [l.split() for l in open(logs["facemark"]) if l.startswith("r ")]
def med(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2] if xs else None
def p95(xs):
    xs = sorted(xs)
    return xs[int(0.95 * (len(xs) - 1))] if xs else None
# the clock's origin: the least late frame (a paced replay never hands one over early)
col = [walls[k] - int(p[2]) for k, p in enumerate(first) if k < len(walls) and p[1] == "COLOR"]
base = min(col) if col else 0
# a chunk is due once its last sample is captured: 16 kHz, its length from the source log is
# not known here, so the chunk's time plus the typical spacing of the chunks' times
ta = [int(p[2]) for k, p in enumerate(first) if k < len(walls) and p[1] == "AUDIO"]
dur = med([b - a for a, b in zip(ta, ta[1:])]) or 0
aud = [(walls[k] - int(p[2]) - dur - base) / 1000 for k, p in enumerate(first)
       if k < len(walls) and p[1] == "AUDIO"]
cnt = subprocess.run([sys.argv[6] + "/framecat", "--count", sys.argv[5]], capture_output=True,
                     text=True).stdout.split()
counts = dict(zip(cnt[::2], map(int, cnt[1::2])))
print(json.dumps({
    "name": "live", "take": "awb-hand looped", "minutes": float(sys.argv[3]),
    "latency_median_ms": round(j["latency_median_ms"], 1),
    "latency_p95_ms": round(j["latency_p95_ms"], 1), "latency_max_ms": round(j["latency_max_ms"], 1),
    "schedule_latency_median_ms": round(j["schedule_latency_median_ms"], 1),
    "schedule_latency_p95_ms": round(j["schedule_latency_p95_ms"], 1),
    "source_behind_median_ms": round(j["source_behind_median_ms"], 1),
    "source_behind_p95_ms": round(j["source_behind_p95_ms"], 1),
    "load_before": float(sys.argv[7]), "load_after": float(sys.argv[8]),
    "target_median_ms": 40, "target_p95_ms": 60,
    "frames_captured": j["frames_captured"], "face_delivered": j["face_delivered"],
    "face_in_output": counts.get("FACE", 0), "lost": j["lost"], "out_of_order": j["out_of_order"],
    "vmc_frames_received": got,
    "source_audio_late_ms": {"median": med(aud), "p95": p95(aud)},
    "stage_share_of_median": {r["stage"]: round(r["share_median_ms"] / j["latency_median_ms"], 3)
                              for r in j["stages"] if r["share_median_ms"] == r["share_median_ms"]},
    "stage_share_median_ms": {r["stage"]: round(r["share_median_ms"], 1) for r in j["stages"]},
    "stage_share_p95_ms": {r["stage"]: round(r["share_p95_ms"], 1) for r in j["stages"]},
}))
PY
