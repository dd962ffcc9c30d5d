#!/usr/bin/env bash
# The colour-only mouth occlusion cue (issue 10 items 2-3; lib/facedet/occlusion.h, facemark's
# default without depth) on the held-out takes of scripts/make-take (awb-hand: hand, yaw to
# +-35 deg; cathy-box: a box, the light dims and swings at 10-13 s; awb-far: 100 cm, a smaller
# face), as a webcam delivers them: `kinect-grab --replay DIR/take.mp4 --fov | facemark |
# mlfit --no-depth`. The cue's parameters were tuned on the take `tune` and on avsynth takes
# of seeds 777 and 778, never on these. One JSON line per take: the mean confidence of the 40
# lip points (outer and inner contours) in LANDMARKS and mlfit's c^v on clear frames and on
# occluded ones (recording.txt's `occlude` ranges; the "covered" part is the middle 60 % of
# each range; "hidden" the frames where the RGB-D pipeline's depth test -- facemark with the
# take's DEPTH frames, a direct measurement of the occluder in front of the lips -- zeroes at
# least half of the 40 lip points), the AUC of each separating clear from occluded / covered /
# hidden frames; per lip point over the occlusion ranges, the share of the points the depth
# test hides that the cue takes under 0.5 and of the points it sees that the cue takes under
# 0.5 (partial occlusion: item 3's per-point confidences), the same with
# the cue off (facemark --no-occlusion) for comparison, and the light-change range's mean c^v
# (cathy-box). Then one line per real GRID clip (clear faces, no truth): mean lip-point
# confidence, mean c^v and the fraction of frames with c^v >= 0.7; and the same clip with an
# occluder composited over the mouth at 1.2-2.2 s (a rectangle 1.7 mouth widths wide, shaded
# and noisy, placed from the clear run's lip points: the face's own cheek colour, dark grey
# as a microphone, white as a cup; shapes and colours the cue was never tuned on) with the
# figures of the takes (occluded = 1.2-2.2 s, covered its middle 60 %). Also the CPU time per
# frame of facemark (its own process, user + sys, the networks included) and of mlfit's fit
# (--stats). TAKES="name ..." or TAKE_DIRS="dir ..." choose other takes;
# OCC_OPTS passes facemark options. Skips (one JSON line) without the face models or ffmpeg.
set -euo pipefail
. "$(dirname "$0")/face-video.bash"
bench_face_video occlusion
export OPENBLAS_NUM_THREADS=1
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
dirs=()
if [ -n "${TAKE_DIRS:-}" ]; then
    dirs=($TAKE_DIRS)
else
    for n in ${TAKES:-awb-hand cathy-box awb-far}; do
        d=${TAKE_ROOT:-build/bench/takes}/$n
        [ -s "$d/take.mp4" ] || scripts/make-take "$n" "$d" >&2
        dirs+=("$d")
    done
fi

# run IN FOV OUT [facemark options]: LANDMARKS and FIT streams, CPU seconds of facemark, mlfit
run() {
    local in=$1 fov=$2 out=$3; shift 3
    local fovopt=()
    [ -n "$fov" ] && fovopt=(--fov "$fov")
    case $in in
    *.frames) cp "$in" "$tmp/col" ;;
    *) "$B/kinect-grab" --replay "$in" "${fovopt[@]}" 2>/dev/null >"$tmp/col" ;;
    esac
    /usr/bin/time -f "%U %S" -o "$out.fmtime" "$B/facemark" ${OCC_OPTS:-} "$@" \
        --occlusion-trace "$out.tr" <"$tmp/col" >"$out.lm"
    "$B/mlfit" --no-depth --drop-input --stats <"$out.lm" >"$out.fit" 2>"$out.stats"
    "$B/framecat" --json "$out.lm" >"$out.lmj"
    "$B/framecat" --json "$out.fit" >"$out.fitj"
}

# depth_ref DIR OUT: the RGB-D LANDMARKS of the take (the depth test marks the hidden points)
depth_ref() {
    "$B/kinect-grab" --replay "$1" 2>/dev/null | "$B/facemark" | "$B/framecat" --json \
        --only LANDMARKS >"$2"
}

# stats NAME OUT OFF RANGES LIGHT [DEPTHREF]: the JSON line
stats() {
    python3 - "$@" <<'PY'
import json, sys
name, out, off, ranges, light = sys.argv[1:6]
dref = sys.argv[6] if len(sys.argv) > 6 else None
LIPS = [61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 375, 321, 405, 314, 17, 84, 181, 91, 146,
        78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308, 324, 318, 402, 317, 14, 87, 178, 88, 95]
def parse(r):
    return [tuple(map(float, x.split(':'))) for x in r.split(',') if ':' in x]
occ, lig = parse(ranges), parse(light)
def load(o):
    conf, cv = {}, {}
    for l in open(o + '.lmj'):
        j = json.loads(l)
        if j['type'] == 'LANDMARKS':
            c = j['confidence']
            conf[j['t_us']] = sum(c[i] for i in LIPS) / len(LIPS) if len(c) == 468 else 0.0
    for l in open(o + '.fitj'):
        j = json.loads(l)
        if j['type'] == 'FIT':
            cv[j['t_us']] = j['c_visual']
    return conf, cv
def mean(a): return round(sum(a) / len(a), 3) if a else None
def auc(pos, neg):
    if not pos or not neg: return None
    s = sum(1 if p > n else 0.5 if p == n else 0 for p in pos for n in neg)
    return round(s / len(pos) / len(neg), 3)
hidden, hid_pts = set(), {}
if dref:
    for l in open(dref):
        j = json.loads(l)
        c = j['confidence']
        if j['type'] == 'LANDMARKS' and len(c) == 468:
            hid_pts[j['t_us']] = [c[i] == 0 for i in LIPS]
            if sum(hid_pts[j['t_us']]) >= 20:
                hidden.add(j['t_us'])
def cls(t):
    s = t / 1e6
    for a, b in occ:
        if a <= s <= b:
            m = 0.2 * (b - a)
            return 2 if a + m <= s <= b - m else 1
    return 0
def figures(o, tag):
    conf, cv = load(o)
    d = {}
    for key, vals in (('conf', conf), ('cv', cv)):
        c = [v for t, v in vals.items() if cls(t) == 0]
        oc = [v for t, v in vals.items() if cls(t) >= 1]
        cov = [v for t, v in vals.items() if cls(t) == 2]
        hid = [v for t, v in vals.items() if t in hidden]
        p = key + tag
        d[p + '_clear'] = mean(c); d[p + '_occluded'] = mean(oc); d[p + '_covered'] = mean(cov)
        d[p + '_auc_occluded'] = auc(c, oc); d[p + '_auc_covered'] = auc(c, cov)
        if dref:
            d[p + '_hidden'] = mean(hid); d[p + '_auc_hidden'] = auc(c, hid)
        if not occ:
            d[p + '_ge_0.7'] = mean([v >= 0.7 for v in c])
        if lig:
            d[p + '_light_change'] = mean([v for t, v in vals.items()
                                           if any(a <= t / 1e6 <= b for a, b in lig) and cls(t) == 0])
    d['frames' + tag] = len(cv)
    if dref and not tag:
        d['frames_hidden'] = len([t for t in cv if t in hidden])
    return d
res = {'name': 'occlusion-' + name}
res.update(figures(out, ''))
if off != '-':
    res.update(figures(off, '_cue_off'))
def cpu(o):
    u, s = open(o + '.fmtime').read().split()
    return (float(u) + float(s)) * 1000 / max(1, len(load(o)[1]))
if dref:
    # per lip point, inside the occlusion ranges: the depth test's hidden points that the cue
    # takes under 0.5, and the points the depth sees that it takes under 0.5
    hit = nh = fa = nv = 0
    for l in open(out + '.lmj'):
        j = json.loads(l)
        t = j['t_us']
        if j['type'] != 'LANDMARKS' or len(j['confidence']) != 468 or t not in hid_pts or not cls(t):
            continue
        for h, i in zip(hid_pts[t], LIPS):
            low = j['confidence'][i] < 0.5
            if h:
                nh += 1; hit += low
            else:
                nv += 1; fa += low
    res['points_hidden_lowered'] = round(hit / nh, 3) if nh else None
    res['points_seen_lowered'] = round(fa / nv, 3) if nv else None
res['facemark_cpu_ms_per_frame'] = round(cpu(out), 2)
tr = [l.split() for l in open(out + '.tr')]
cue = [float(x[5]) for x in tr if len(x) > 5 and x[1] == '1']
res['cue_cpu_us_per_frame'] = round(sum(cue) / len(cue), 1) if cue else None
st = open(out + '.stats').read()
import re
m = re.search(r'fit ([0-9.]+) ms per frame', st)
res['mlfit_cpu_ms_per_frame'] = float(m.group(1)) if m else None
res['occluded_ranges'] = ranges
print(json.dumps(res))
PY
}

for d in "${dirs[@]}"; do
    name=$(basename "$d")
    ranges=$(awk '$1 == "occlude" {printf "%s%s:%s", s, $2, $3; s = ","}' "$d/recording.txt")
    light=$(awk '$1 == "light_change" {printf "%s%s:%s", s, $2, $3; s = ","}' "$d/recording.txt")
    run "$d/take.mp4" "$(cat "$d/fov.txt")" "$tmp/on"
    off=-
    if [ "${OCC_BASELINE:-1}" = 1 ]; then
        run "$d/take.mp4" "$(cat "$d/fov.txt")" "$tmp/off" --no-occlusion
        off=$tmp/off
    fi
    dref=()
    if [ -d "$d/depth" ]; then
        depth_ref "$d" "$tmp/dref"
        dref=("$tmp/dref")
    fi
    stats "$name" "$tmp/on" "$off" "$ranges" "$light" "${dref[@]}"
done
# composite IN LANDMARKS_JSON T0:T1 COLOUR > OUT: the occluder painted into the COLOR frames
composite() {
    python3 - "$@" <<'PY'
import json, random, struct, sys, zlib
src, lmj, rng, colour = sys.argv[1:5]
t0, t1 = map(float, rng.split(':'))
L = [61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 375, 321, 405, 314, 17, 84, 181, 91, 146]
box = {}
for l in open(lmj):
    j = json.loads(l)
    if j['type'] == 'LANDMARKS' and j['n_points'] == 468:
        p = j['points']
        xs, ys = [p[2 * i] for i in L], [p[2 * i + 1] for i in L]
        box[j['t_us']] = (min(xs), min(ys), max(xs), max(ys), [(p[2 * k], p[2 * k + 1]) for k in (50, 280)])
data = open(src, 'rb').read()
out = sys.stdout.buffer
rnd = random.Random(5)
off = 0
while off < len(data):
    magic, ver, typ, ln, crc, seq, t = struct.unpack_from('<4sHHIIQq', data, off)
    hdr, pay = data[off:off + 32], bytearray(data[off + 32:off + 32 + ln])
    off += 32 + ln
    if typ == 4 and t0 <= t / 1e6 <= t1 and t in box:   # COLOR: u32 w, h, f32 fx fy cx cy, rgb
        w, h = struct.unpack_from('<II', pay, 0)
        x0, y0, x1, y1, cheeks = box[t]
        mw, mh, cx, cy = x1 - x0, y1 - y0, (x0 + x1) / 2, (y0 + y1) / 2
        bx0, bx1 = int(cx - 0.85 * mw), int(cx + 0.85 * mw)
        by0, by1 = int(cy - 0.5 * mh - 0.35 * mw), int(cy + 0.5 * mh + 0.35 * mw)
        if colour == 'skin':
            col = [0.0, 0.0, 0.0]
            for px, py in cheeks:
                for dy in range(-2, 3):
                    for dx in range(-2, 3):
                        q = 24 + 3 * ((int(py) + dy) * w + int(px) + dx)
                        for k in range(3):
                            col[k] += pay[q + k] / 50
        else:
            col = {'grey': (70, 70, 75), 'white': (235, 232, 225)}[colour]
        for y in range(max(0, by0), min(h, by1)):
            g = 1.08 - 0.16 * (y - by0) / max(1, by1 - by0)   # shaded top to bottom
            for x in range(max(0, bx0), min(w, bx1)):
                q = 24 + 3 * (y * w + x)
                for k in range(3):
                    pay[q + k] = max(0, min(255, int(col[k] * g + rnd.randint(-4, 4))))
        hdr = struct.pack('<4sHHIIQq', magic, ver, typ, ln, zlib.crc32(bytes(pay)) & 0xffffffff,
                          seq, t)
    out.write(hdr)
    out.write(bytes(pay))
PY
}

if [ "${OCC_GRID:-1}" = 1 ]; then
    for clip in "${AV_REAL:-${AVFACE_SHARED:-/work/shared}/av-real}"/*.mpg; do
        [ -f "$clip" ] || continue
        g=grid-$(basename "$clip" .mpg)
        run "$clip" "" "$tmp/on"
        stats "$g" "$tmp/on" - "" ""
        "$B/kinect-grab" --replay "$clip" 2>/dev/null >"$tmp/clip.frames"
        "$B/framecat" --json --only LANDMARKS "$tmp/on.lm" >"$tmp/clip.lm.json"
        for colour in skin grey white; do
            composite "$tmp/clip.frames" "$tmp/clip.lm.json" 1.2:2.2 $colour >"$tmp/comp.frames"
            run "$tmp/comp.frames" "" "$tmp/on"
            stats "$g-$colour-occluder" "$tmp/on" - "1.2:2.2" ""
        done
    done
fi
