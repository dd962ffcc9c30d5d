#!/usr/bin/env bash
# The database's own pauses (issue 9, the audio half's pause model; lipregress --silence-relax
# and --silence-relax-damped): how the recorded mouth moves once speech stops, measured on
# build/avdb/default.avdb alone (no take), so a time constant taken from here has seen no
# held-out data. A pause is a run of frames with silence > 0.4 (c^a = 0, Sec. 5.3) inside one
# session's continuous 10 ms clock with speech on both sides; s is its last speech frame.
# One line:
#   fusion-pause-db  pauses (count, median length), g(L) for L = 0..600 ms: the least-squares
#                    factor of v(s+L) - m on v(s) - m (m the mean lip vector 400 ms and more
#                    into pauses of 800 ms and more; v in cm on the neutral identity), the same
#                    before speech starts (v(e-L) on v(e), e the first speech frame), and the
#                    time constant tau of each shape fitted to g over 0..600 ms:
#                    first order exp(-L/tau) and critically damped (1 + L/tau) exp(-L/tau)
# About 20 s (reads the 200 k frames' silence and lip vectors).
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
db=${AVDB:-build/avdb/default.avdb}
[ -s "$db" ] || { echo '{"name":"fusion-pause-db","skipped":"no database (make avdb)"}'; exit 0; }
python3 - "$db" <<'EOF'
import array, json, math, mmap, struct, sys
f = open(sys.argv[1], "rb")
mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
N, da, dv, ne, ns = struct.unpack_from("<QIIII", mm, 32)   # schemas/avdb.md header
sec = {}
for i in range(10):
    sid, _, off, size, _, _ = struct.unpack_from("<IIQQII", mm, 256 + 32 * i)
    sec[sid] = off
def arr(code, sid, n):
    a = array.array(code)
    a.frombytes(mm[sec[sid]:sec[sid] + a.itemsize * n])
    return a
t, sil, v = arr("q", 4, N), arr("f", 5, N), arr("f", 7, N * dv)
S = [x > 0.4 for x in sil]
runs, i = [], 1
while i < N:  # interior pauses: (last speech frame, first silent, first speech after)
    if S[i] and not S[i - 1] and t[i] - t[i - 1] == 10000:
        j = i
        while j < N and S[j] and t[j] - t[j - 1] == 10000:
            j += 1
        if j < N and not S[j] and t[j] - t[j - 1] == 10000:
            runs.append((i - 1, i, j))
        i = j
    else:
        i += 1
row = lambda k: v[k * dv:(k + 1) * dv]
m, cnt = [0.0] * dv, 0
for s, a, b in runs:
    if b - a >= 80:
        for k in range(a + 40, b):
            r = row(k)
            for d in range(dv):
                m[d] += r[d]
            cnt += 1
m = [x / max(1, cnt) for x in m]
def curve(after):
    out = []
    for L in range(0, 61, 2):
        num = den = 0.0
        n = 0
        for s, a, b in runs:
            if b - a < 30:  # pauses of 300 ms and more: the whole relaxation is inside
                continue
            ref, k = (s, a + L) if after else (b, b - 1 - L)
            if not a <= k < b:
                continue
            x, y = row(ref), row(k)
            for d in range(dv):
                num += (x[d] - m[d]) * (y[d] - m[d])
                den += (x[d] - m[d]) ** 2
            n += 1
        out.append([10 * L, round(num / den, 4), n])
    return out
def fit(g, shape):
    best = None
    for tau in range(5, 401):
        e = sum((gl - shape(ms / tau)) ** 2 for ms, gl, _ in g)
        if best is None or e < best[1]:
            best = (tau, e)
    return {"tau_ms": best[0], "rms": round(math.sqrt(best[1] / len(g)), 4)}
after, before = curve(True), curve(False)
lens = sorted(b - a for _, a, b in runs)
print(json.dumps({"name": "fusion-pause-db", "db_frames": N, "pauses": len(runs),
                  "pauses_300ms_or_more": sum(1 for x in lens if x >= 30),
                  "pause_median_ms": 10 * lens[len(lens) // 2] if lens else None,
                  "g_after_speech": after, "g_before_speech": before,
                  "fit_first_order": fit(after, lambda x: math.exp(-x)),
                  "fit_damped": fit(after, lambda x: (1 + x) * math.exp(-x))}))
EOF
