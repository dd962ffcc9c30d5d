#!/usr/bin/env python3
"""Per-axis error of a FIT stream's lip vector v against the truth's (issue 9, session 11: the
diagnosis behind bench.d/fusion-vz.sh). v is the model's mouth vertices on the neutral
identity for the FIT's w_exp (x, y, z per vertex, cm; z the model's forward axis, the depth
of a near-frontal head); the truth's v is the same map of truth.frames' weights. The map
v = v0 + B w is linear at the neutral identity and is identified here by least squares on the
FIT frames themselves (its largest residual is printed first: ~1e-6 cm proves it). Per FRONT
and pooled: Avd of v, rms and mean |error| per axis, each axis's share of the squared error
(all, clear, occluded frames: recording.txt's occlude lines), and on clear frames the truth's
and the fit's std per axis and the mean Pearson r of the vertex trajectories per axis.
Not a benchmark (scripts/bench runs bench.d/*.sh only); pure Python, ~1 s a take.
usage: python3 scripts/bench.d/lip_axes.py BIN FRONT TRUTH RECORDING_TXT [FRONT TRUTH REC ...]
  e.g. FRONT = a fusion front (kinect-grab | facemark | mlfit [--no-depth] | plp-extract |
  dnn-pspp), TRUTH = the take's truth.frames"""
import json, subprocess, sys, math
B = sys.argv[1]
def frames(path, only):
    p = subprocess.run(f"{B}/framecat --json --only {only} < {path}", shell=True,
                       capture_output=True, text=True, check=True)
    return [json.loads(l) for l in p.stdout.splitlines() if l.startswith("{")]
def solve(A, b):  # Gaussian elimination, A n x n list, b n x m list
    n = len(A); M = [A[i][:] + b[i][:] for i in range(n)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(M[r][c])); M[c], M[p] = M[p], M[c]
        piv = M[c][c]
        if abs(piv) < 1e-12: continue
        for r in range(n):
            if r != c and M[r][c] != 0:
                f = M[r][c] / piv; Mr, Mc = M[r], M[c]
                for k in range(c, len(Mr)): Mr[k] -= f * Mc[k]
    return [[M[i][n + j] / M[i][i] if abs(M[i][i]) > 1e-12 else 0.0 for j in range(len(b[0]))] for i in range(n)]
sets = []
for i in range(2, len(sys.argv), 3):
    fr, tr, rec = sys.argv[i:i + 3]
    fits = [f for f in frames(fr, "FIT") if f["tracked"]]
    truth = [f for f in frames(tr, "FACE")]
    occ = []
    for l in open(rec):
        if l.startswith("occlude"):
            a = l.split(); occ.append((float(a[1]) * 1e6, float(a[2]) * 1e6))
    sets.append((fr, fits, truth, occ))
# identify the map on all FIT frames
ne = 53; dv = len(sets[0][1][0]["lip"])
XtX = [[0.0] * (ne + 1) for _ in range(ne + 1)]; XtY = [[0.0] * dv for _ in range(ne + 1)]
for _, fits, _, _ in sets:
    for f in fits:
        x = f["w_exp"] + [1.0]; y = f["lip"]
        nz = [i for i, xi in enumerate(x) if xi != 0]
        for i in nz:
            xi = x[i]; row = XtX[i]; ry = XtY[i]
            for j in nz: row[j] += xi * x[j]
            for k in range(dv): ry[k] += xi * y[k]
for i in range(ne + 1): XtX[i][i] += 1e-9
Bm = solve(XtX, XtY)
def vmap(w):
    x = list(w) + [1.0]; out = [0.0] * dv
    for i, xi in enumerate(x):
        if xi:
            r = Bm[i]
            for k in range(dv): out[k] += xi * r[k]
    return out
res = max(max(abs(a - b) for a, b in zip(vmap(f["w_exp"]), f["lip"])) for _, fits, _, _ in sets for f in fits[::7])
print(json.dumps({"map_max_residual_cm": res}))
SEGS = ("all", "clear", "occluded")
tot = {s: {"n": 0, "sq": [0.0] * 3, "abs": [0.0] * 3, "tv": [0.0] * 3, "dist": 0.0} for s in SEGS}
per = []
for fr, fits, truth, occ in sets:
    ts = [f["t_us"] for f in truth]; j = 0
    acc = {s: {"n": 0, "sq": [0.0] * 3, "abs": [0.0] * 3, "dist": 0.0} for s in SEGS}
    # truth lip mean (for the variance of motion per axis)
    for f in fits:
        while j + 1 < len(ts) and ts[j + 1] <= f["t_us"]: j += 1
        vt = vmap(truth[j]["w_exp"]); v = f["lip"]
        o = any(a <= f["t_us"] < b for a, b in occ)
        for s in ("all", "occluded" if o else "clear"):
            A = acc[s]; A["n"] += 1; d = 0.0
            for q in range(dv // 3):
                e = [v[3 * q + c] - vt[3 * q + c] for c in range(3)]
                for c in range(3):
                    A["sq"][c] += e[c] ** 2 / (dv // 3); A["abs"][c] += abs(e[c]) / (dv // 3)
                d += math.sqrt(sum(x * x for x in e)) / (dv // 3)
            A["dist"] += d
    row = {"front": fr}
    # clear-frame per-axis trajectories: truth std and Pearson r of the FIT against it
    j = 0; tr_ = []; es_ = []
    for f in fits:
        while j + 1 < len(ts) and ts[j + 1] <= f["t_us"]: j += 1
        if any(a <= f["t_us"] < b for a, b in occ): continue
        tr_.append(vmap(truth[j]["w_exp"])); es_.append(f["lip"])
    n = len(tr_); rs = [[], [], []]; sd = [0.0] * 3; esd = [0.0] * 3
    for k in range(dv):
        a = [r[k] for r in tr_]; b = [r[k] for r in es_]
        ma, mb = sum(a) / n, sum(b) / n
        saa = sum((x - ma) ** 2 for x in a); sbb = sum((x - mb) ** 2 for x in b)
        sab = sum((x - ma) * (y - mb) for x, y in zip(a, b))
        sd[k % 3] += math.sqrt(saa / n) / (dv // 3); esd[k % 3] += math.sqrt(sbb / n) / (dv // 3)
        if saa > 1e-12: rs[k % 3].append(sab / math.sqrt(saa * sbb) if sbb > 0 else 0.0)
    row["clear_truth_std_xyz_cm"] = [round(x, 4) for x in sd]
    row["clear_fit_std_xyz_cm"] = [round(x, 4) for x in esd]
    row["clear_cor_xyz"] = [round(sum(r) / len(r), 3) if r else None for r in rs]
    for s in SEGS:
        A = acc[s]
        if not A["n"]: continue
        T = tot[s]; T["n"] += A["n"]; T["dist"] += A["dist"]
        for c in range(3): T["sq"][c] += A["sq"][c]; T["abs"][c] += A["abs"][c]
        row[s] = {"frames": A["n"], "avd_v_cm": round(A["dist"] / A["n"], 4),
                  "rms_xyz_cm": [round(math.sqrt(A["sq"][c] / A["n"]), 4) for c in range(3)],
                  "mean_abs_xyz_cm": [round(A["abs"][c] / A["n"], 4) for c in range(3)],
                  "sq_share_xyz": [round(A["sq"][c] / sum(A["sq"]), 3) for c in range(3)]}
    per.append(row)
    print(json.dumps(row))
out = {"pooled": True}
for s in SEGS:
    T = tot[s]
    if not T["n"]: continue
    out[s] = {"frames": T["n"], "avd_v_cm": round(T["dist"] / T["n"], 4),
              "rms_xyz_cm": [round(math.sqrt(T["sq"][c] / T["n"]), 4) for c in range(3)],
              "mean_abs_xyz_cm": [round(T["abs"][c] / T["n"], 4) for c in range(3)],
              "sq_share_xyz": [round(T["sq"][c] / sum(T["sq"]), 3) for c in range(3)]}
print(json.dumps(out))
