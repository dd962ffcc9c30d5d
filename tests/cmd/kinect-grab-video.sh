# Program tests for kinect-grab --replay FILE (video file with sound, lib/media on FFmpeg):
# the three GRID clips of ../shared/av-real (MPEG-1 360x288 25 fps + MP2 44.1 kHz stereo, 3 s),
# frame counts and timestamps, stream order, PLP downstream, truncated and non-media files,
# audio/video start alignment against the GRID word alignment; the DIR mode still replays.
. "$(dirname "$0")/lib.sh"
K="$BIN/kinect-grab" FC="$BIN/framecat"
cd "$AVFACE_ROOT"
AV=${AV_REAL:-$AVFACE_SHARED/av-real}

expect_ok kgv_help -- "$K" --help
check kgv_help_file grep -q -- '--replay FILE' "$T/out"
check kgv_help_fov grep -q -- '--fov DEG' "$T/out"
expect_error kgv_bad_fov 2 "--fov" -- "$K" --replay /dev/null --fov 200

# Summarise a frame stream (framecat --json on stdin) as one line of key=value facts.
summarise() {
    python3 -c '
import json, sys
n = {"COLOR": 0, "AUDIO": 0, "DEPTH": 0, "END": 0}
ts, order_ok, dts, sizes, fx = [], True, set(), set(), set()
samples, contiguous, rates, last_t, t_next = 0, True, set(), -1, None
for line in sys.stdin:
    j = json.loads(line)
    k = j["type"]; n[k] = n.get(k, 0) + 1
    t = j["t_us"]
    if k == "END":
        continue
    if t < last_t:
        order_ok = False
    last_t = t
    if k == "COLOR":
        ts.append(t); sizes.add("%dx%d" % (j["width"], j["height"])); fx.add("%g" % round(j["fx"], 3))
    elif k == "AUDIO":
        rates.add(j["sample_rate"])
        if t_next is not None and abs(t - t_next) > 1:
            contiguous = False
        samples += j["n_samples"]
        t_next = t + j["n_samples"] * 1e6 / 16000
for a, b in zip(ts, ts[1:]):
    dts.add(b - a)
print("color=%d audio=%d depth=%d end=%d order=%d dt=%s size=%s fx=%s audio_s=%.3f "
      "contiguous=%d rate=%s t0=%s" % (n["COLOR"], n["AUDIO"], n["DEPTH"], n["END"], order_ok,
      ",".join(map(str, sorted(dts))), ",".join(sorted(sizes)), ",".join(sorted(fx)),
      samples / 16000, contiguous, ",".join(map(str, sorted(rates))), ts[0] if ts else "-"))
'
}
field() { sed -n "s/.*\b$2=\([^ ]*\).*/\1/p" "$1"; }

if ! ls "$AV"/*.mpg >/dev/null 2>&1; then
    fail kgv_clips "no GRID clips in $AV (set AV_REAL)"
    exit 0
fi

for clip in "$AV"/*.mpg; do
    name=$(basename "$clip" .mpg)
    if ! "$K" --replay "$clip" >"$T/$name.frames" 2>"$T/$name.err"; then
        fail "kgv_${name}_runs" "exit $?: $(head -c 300 "$T/$name.err")"; continue
    fi
    check "kgv_${name}_quiet" test ! -s "$T/$name.err"
    check "kgv_${name}_valid" bash -c "\"$FC\" --validate \"$T/$name.frames\" >/dev/null"
    "$FC" --json "$T/$name.frames" | summarise >"$T/$name.sum"
    s="$T/$name.sum"
    n=$(field "$s" color)
    check "kgv_${name}_color_count" test "$n" -ge 73 -a "$n" -le 77
    check "kgv_${name}_color_40ms" test "$(field "$s" dt)" = 40000
    check "kgv_${name}_color_t0" test "$(field "$s" t0)" = 0
    check "kgv_${name}_size" test "$(field "$s" size)" = 360x288
    # --fov 60 default: fx = 180 / tan(30 deg) = 311.769
    check "kgv_${name}_fx_default" test "$(field "$s" fx)" = 311.769
    check "kgv_${name}_no_depth" test "$(field "$s" depth)" = 0
    check "kgv_${name}_end" test "$(field "$s" end)" = 1
    check "kgv_${name}_order" test "$(field "$s" order)" = 1
    check "kgv_${name}_audio_16k" test "$(field "$s" rate)" = 16000
    check "kgv_${name}_audio_contiguous" test "$(field "$s" contiguous)" = 1
    check "kgv_${name}_audio_3s" python3 -c "import sys; sys.exit(not 2.9 <= $(field "$s" audio_s) <= 3.1)"
    "$BIN/plp-extract" <"$T/$name.frames" | "$FC" --count >"$T/$name.plp"
    p=$(sed -n 's/^PLP //p' "$T/$name.plp")
    check "kgv_${name}_plp_count" test "${p:-0}" -ge 290 -a "${p:-0}" -le 305
    echo "# $name: $(cat "$s") plp=$p"
done

clip="$AV/id2_vcd_swwp2s.mpg"
# Options: field of view, leaving a stream out, pipe chunk size.
"$K" --replay "$clip" --fov 90 --no-audio | "$FC" --json | summarise >"$T/s90"
check kgv_fov90 test "$(field "$T/s90" fx)" = 180
check kgv_no_audio test "$(field "$T/s90" audio)" = 0 -a "$(field "$T/s90" color)" -ge 73
"$K" --replay "$clip" --fov 0 --no-audio | "$FC" --json | summarise >"$T/s0"
check kgv_fov0_unknown test "$(field "$T/s0" fx)" = 0
"$K" --replay "$clip" --no-video --audio-chunk 320 | "$FC" --json | summarise >"$T/sa"
check kgv_no_video test "$(field "$T/sa" color)" = 0 -a "$(field "$T/sa" audio)" -ge 145
check kgv_no_video_same_audio test "$(field "$T/sa" audio_s)" = "$(field "$T/id2_vcd_swwp2s.sum" audio_s)"
"$K" --replay - <"$clip" | "$FC" --json | summarise >"$T/sin"
check kgv_stdin test "$(sed 's/fx=[^ ]*//' "$T/sin")" = "$(sed 's/fx=[^ ]*//' "$T/id2_vcd_swwp2s.sum")"
expect_error kgv_nothing 2 "leave nothing to replay" -- "$K" --replay "$clip" --no-audio --no-video

# Concatenated program streams restart their timestamps at each joint: the clock runs on
# (COLOR 40 ms apart throughout, audio silence-filled at the joints to stay on it), and memory
# stays flat (peak RSS of 10 clips within 8 MB of one clip's).
cat "$clip" "$clip" "$clip" >"$T/three.mpg"
"$K" --replay "$T/three.mpg" | "$FC" --json | summarise >"$T/s3"
check kgv_concat_color test "$(field "$T/s3" color)" = 225 -a "$(field "$T/s3" dt)" = 40000
check kgv_concat_order test "$(field "$T/s3" order)" = 1 -a "$(field "$T/s3" contiguous)" = 1
check kgv_concat_audio python3 -c "import sys; sys.exit(not 8.95 <= $(field "$T/s3" audio_s) <= 9.05)"
# (Not under AddressSanitizer, whose quarantine holds freed memory on purpose.)
if [ -x /usr/bin/time ] && ! ldd "$K" 2>/dev/null | grep -q libasan; then
    for i in 1 2 3 4 5 6 7 8 9 10; do cat "$clip"; done >"$T/ten.mpg"
    /usr/bin/time -f %M -o "$T/rss1" "$K" --replay "$clip" >/dev/null
    /usr/bin/time -f %M -o "$T/rss10" "$K" --replay "$T/ten.mpg" >/dev/null
    echo "# peak RSS KB: 1 clip $(cat "$T/rss1"), 10 clips $(cat "$T/rss10")"
    check kgv_memory_flat test $(($(cat "$T/rss10") - $(cat "$T/rss1"))) -lt 8192
fi

# Truncated copies: whole frames and a clean END, or a one-line error; never a crash.
size=$(stat -c %s "$clip")
for cut in 1000 40000 $((size / 3)) $((size / 2 + 777)) $((size - 5000)); do
    head -c "$cut" "$clip" >"$T/cut.mpg"
    "$K" --replay "$T/cut.mpg" >"$T/cut.frames" 2>"$T/cut.err"
    rc=$?
    lines=$(wc -l <"$T/cut.err")
    if [ "$rc" -gt 1 ]; then fail "kgv_truncated_$cut" "exit $rc"
    elif [ "$lines" -gt 1 ]; then fail "kgv_truncated_$cut" "$lines stderr lines: $(head -c 300 "$T/cut.err")"
    elif [ "$rc" -eq 1 ] && [ ! -s "$T/cut.frames" ]; then
        pass "kgv_truncated_$cut"; echo "# cut $cut: exit 1, nothing written: $(cat "$T/cut.err")"
    elif ! "$FC" --validate "$T/cut.frames" >/dev/null 2>"$T/cut.v"; then
        fail "kgv_truncated_$cut" "partial output: $(cat "$T/cut.v")"
    elif [ "$rc" -eq 0 ] && ! "$FC" --count "$T/cut.frames" | grep -q '^END 1$'; then
        fail "kgv_truncated_$cut" "exit 0 without END"
    else pass "kgv_truncated_$cut"; echo "# cut $cut: exit $rc $(cat "$T/cut.err") $("$FC" --count "$T/cut.frames" | tr '\n' ' ')"; fi
done

# Damaged copies (random bytes overwritten after the headers): skipped frames and packets,
# one warning line, whole frames, the audio still contiguous on the clock.
for seed in 3 8; do
    python3 -c "
import random
d = bytearray(open('$clip', 'rb').read()); r = random.Random($seed)
for i in range(20 * $seed):
    d[r.randrange(2048, len(d))] = r.randrange(256)
open('$T/bad.mpg', 'wb').write(d)"
    "$K" --replay "$T/bad.mpg" >"$T/bad.frames" 2>"$T/bad.err"
    rc=$?
    "$FC" --json "$T/bad.frames" 2>/dev/null | summarise >"$T/sbad"
    if [ "$rc" -gt 1 ]; then fail "kgv_damaged_$seed" "exit $rc"
    elif [ "$(wc -l <"$T/bad.err")" -gt 1 ]; then fail "kgv_damaged_$seed" "stderr: $(head -c 300 "$T/bad.err")"
    elif ! "$FC" --validate "$T/bad.frames" >/dev/null 2>&1; then fail "kgv_damaged_$seed" "invalid output"
    elif [ "$(field "$T/sbad" order)" != 1 ] || [ "$(field "$T/sbad" contiguous)" != 1 ]; then
        fail "kgv_damaged_$seed" "$(cat "$T/sbad")"
    else pass "kgv_damaged_$seed"; echo "# damaged $seed: exit $rc $(cat "$T/bad.err") $(cat "$T/sbad")"; fi
done

# Not media: one line, exit 1, no output — for any garbage, including bytes on which one of
# FFmpeg's probes half-matches a container (seeds 72-74 do: once reported as
# "cannot open ...: Invalid argument").
for seed in $(seq 61 85); do
    python3 -c "import random, sys; sys.stdout.buffer.write(random.Random($seed).randbytes(20000))" >"$T/noise.mpg"
    expect_error "kgv_not_media_$seed" 1 "noise.mpg is not a media file" -- "$K" --replay "$T/noise.mpg"
done
cp README.md "$T/notes.txt"
expect_error kgv_text_file 1 "text file, not a media file" -- "$K" --replay "$T/notes.txt"
: >"$T/empty.mp4"
expect_error kgv_empty 1 "empty.mp4" -- "$K" --replay "$T/empty.mp4"
sox -n -r 44100 -c 2 "$T/tone.wav" synth 0.5 sine 440
expect_error kgv_no_video_stream 1 "has no video stream" -- "$K" --replay "$T/tone.wav"
"$K" --replay "$T/tone.wav" --no-video | "$FC" --json | summarise >"$T/stone"
check kgv_audio_file_no_video test "$(field "$T/stone" audio_s)" = 0.500

# Audio/video start alignment: the speech onset in raw PLP c0 against the GRID word
# alignment (swwp2s.align, 1/25000 s: first word after the leading "sil"). Onset = the first
# PLP frame whose c0 rises 0.5 (ln gain) above the lowest c0 of the 100 ms before it and
# reaches 1.0 above the leading silence's median within 50 ms (so noise blips do not count).
"$K" --replay "$clip" | "$BIN/plp-extract" --no-norm | "$FC" --json >"$T/plp.json"
python3 - "$T/plp.json" "$AV/swwp2s.align" >"$T/onset" <<'EOF'
import json, sys
c = [(j["t_us"], j["coeffs"][0]) for j in map(json.loads, open(sys.argv[1])) if j["type"] == "PLP"]
words = [l.split() for l in open(sys.argv[2]) if l.strip()]
speech = next(int(w[0]) for w in words if w[2] != "sil") / 25000.0
sil = sorted(x for t, x in c if t < speech * 1e6)
floor = sil[len(sil) // 2]
onset = None
for i in range(10, len(c)):
    if c[i][1] > min(x for _, x in c[i - 10:i]) + 0.5 and any(x > floor + 1.0 for _, x in c[i:i + 6]):
        onset = c[i][0] / 1e6
        break
print("onset_plp=%.4f onset_align=%.4f diff_ms=%.1f" % (onset, speech, (onset - speech) * 1e3))
EOF
echo "# alignment: $(cat "$T/onset")"
d=$(field "$T/onset" diff_ms)
check kgv_av_onset_50ms python3 -c "import sys; sys.exit(not abs(${d:-999}) <= 50)"

# The DIR mode still replays a recording (an avsynth one made from a given utterance).
sox -n -r 16000 -c 1 "$T/u.wav" synth 1.2 sine 220
printf '0.10 0.30 m\n0.30 0.60 aa\n0.60 0.80 pau\n' >"$T/u.phones"
if "$BIN/avsynth" -q --out "$T/rec" --audio "$T/u.wav" --phones "$T/u.phones" 2>"$T/as.err"; then
    "$K" --replay "$T/rec" --no-video | "$FC" --count >"$T/c"
    check kgv_dir_mode grep -q '^AUDIO 120$' "$T/c"
else
    fail kgv_dir_mode "avsynth: $(head -c 300 "$T/as.err")"
fi
