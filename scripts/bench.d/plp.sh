# plp-extract on one core: real-time factor over 10 minutes of speech (the bundled utterance
# repeated) in 10 ms AUDIO frames, as wav2frames and a microphone give them, and peak memory
# for 1 minute vs 10 minutes of input (flat = no growth with input length).
# Prints {"name":"plp-extract","audio_s":..,"wall_s":..,"realtime_factor":..,"peak_rss_kb":..,
# "peak_rss_kb_1min":..,...}. wall_s is the best of 3 runs (the least disturbed by other load).
set -euo pipefail
root=${AVFACE_ROOT:-$(cd "$(dirname "$0")/../.." && pwd)}
bin=${BIN:-$root/bin}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

speech="$root/data/speech/arctic_a0001.flac"
if [ -f "$speech" ]; then
    sox "$speech" -r 16000 -c 1 "$tmp/u.wav"
    sox "$tmp/u.wav" "$tmp/long.wav" repeat 200 trim 0 600
else # no bundled speech: a synthetic voiced/noise mix does the same work per sample
    sox -n -r 16000 -c 1 "$tmp/long.wav" synth 600 sawtooth 120 pinknoise vol 0.3
fi
sox "$tmp/long.wav" "$tmp/short.wav" trim 0 60
"$bin/wav2frames" --chunk 160 "$tmp/long.wav" >"$tmp/long.frames"
"$bin/wav2frames" --chunk 160 "$tmp/short.wav" >"$tmp/short.frames"

pin=()
command -v taskset >/dev/null && pin=(taskset -c 0)

# Debian's python3 (install-deps has it) times the runs. Peak RSS: GNU time's %M when it is
# installed (exact); otherwise the child's VmHWM polled from /proc every millisecond (the
# high-water mark only grows, so the last poll before exit is all but exact). getrusage from a
# Python parent would not do: a fork child's peak includes the interpreter's own pages from
# before the exec.
/usr/bin/python3 - "$bin/plp-extract" "$tmp/long.frames" "$(soxi -s "$tmp/long.wav")" \
    "$tmp/short.frames" "$(soxi -s "$tmp/short.wav")" "${pin[@]}" <<'EOF'
import json, os, subprocess, sys, tempfile, time

prog, long_in, long_n, short_in, short_n = sys.argv[1:6]
pin = sys.argv[6:]
gnu_time = "/usr/bin/time" if os.access("/usr/bin/time", os.X_OK) else None


def vmhwm(pid):
    try:
        with open("/proc/%d/status" % pid) as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def run(path):
    """Wall time (s) and peak RSS (kB) of one run of plp-extract on `path`."""
    with open(path, "rb") as i, open(os.devnull, "wb") as o, \
            tempfile.NamedTemporaryFile("r") as m:
        pre = [gnu_time, "-f", "%M", "-o", m.name] if gnu_time else []
        t = time.perf_counter()
        child = subprocess.Popen(pre + pin + [prog], stdin=i, stdout=o)
        peak = 0
        while child.poll() is None:
            if not gnu_time:
                peak = max(peak, vmhwm(child.pid))
            time.sleep(0.001)
        wall = time.perf_counter() - t
        if child.returncode:
            sys.exit("plp-extract failed with exit %d" % child.returncode)
        if gnu_time:
            peak = int(m.read().split()[-1])
    return wall, peak


runs = [run(long_in) for _ in range(3)]
wall = min(r[0] for r in runs)
rss = max(r[1] for r in runs)
rss_short = max(run(short_in)[1] for _ in range(2))
audio_s = int(long_n) / 16000.0
print(json.dumps({"name": "plp-extract", "audio_s": audio_s, "wall_s": round(wall, 4),
                  "realtime_factor": round(audio_s / wall, 1), "peak_rss_kb": rss,
                  "peak_rss_kb_1min": rss_short, "audio_s_1min": int(short_n) / 16000.0,
                  "chunk_samples": 160, "cpu": "taskset -c 0" if pin else "unpinned",
                  "rss_from": "GNU time" if gnu_time else "/proc VmHWM"},
                 separators=(",", ":")))
EOF
