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

# Debian's python3 (install-deps has it) times the child and reads its peak RSS from
# getrusage, so no `time` package is needed.
/usr/bin/python3 - "$bin/plp-extract" "$tmp/long.frames" "$(soxi -s "$tmp/long.wav")" \
    "$tmp/short.frames" "$(soxi -s "$tmp/short.wav")" "${pin[@]}" <<'EOF'
import json, subprocess, sys

prog, long_in, long_n, short_in, short_n = sys.argv[1:6]
pin = sys.argv[6:]

def run(path):
    """Wall time and peak RSS (kB) of one run on `path`, in a fresh child process."""
    code = ("import resource, subprocess, sys, time\n"
            "t = time.perf_counter()\n"
            "with open(sys.argv[1], 'rb') as i, open('/dev/null', 'wb') as o:\n"
            "    subprocess.run(sys.argv[2:], stdin=i, stdout=o, check=True)\n"
            "print(time.perf_counter() - t, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n")
    out = subprocess.run([sys.executable, "-c", code, path] + pin + [prog],
                         capture_output=True, text=True, check=True).stdout.split()
    return float(out[0]), int(out[1])

runs = [run(long_in) for _ in range(3)]
wall = min(r[0] for r in runs)
rss = max(r[1] for r in runs)
rss_short = run(short_in)[1]
audio_s = int(long_n) / 16000.0
print(json.dumps({"name": "plp-extract", "audio_s": audio_s, "wall_s": round(wall, 4),
                  "realtime_factor": round(audio_s / wall, 1), "peak_rss_kb": rss,
                  "peak_rss_kb_1min": rss_short, "audio_s_1min": int(short_n) / 16000.0,
                  "chunk_samples": 160, "cpu": "taskset -c 0" if pin else "unpinned"},
                 separators=(",", ":")))
EOF
