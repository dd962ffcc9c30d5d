"""Shared by fit-meshz.sh (not a benchmark itself): does the MediaPipe face mesh's relative depth
z carry the mouth's motion along the camera axis (issue 10)? Per take, the mesh's lip depth
relative to its stable points against the same on the true mesh, over the clear frames (a face
found, 0.3 s or more from the recording's occlusion windows), one JSON line.

Usage: fit_meshz.py NAME MESH_TRACE TRUE3D RECORDING_TXT CAMERA_JSON
  MESH_TRACE  `facemark --mesh-trace` output: t_us presence x y z (px) x 468
  TRUE3D      `test_fit --true-points3d DIR` output: t_us q(4) T(3), then per point camera
              X Y Z and head-frame x y z (cm)
  --oracle    (a 6th argument) the true points, projected, in place of the mesh: the check
              that this measurement itself is right (every r near 1)

Signals (all in mm; a mesh px is converted at the stable points' true depth, Z / fx):
  camera    mean lip depth - mean stable-point depth along the camera axis: the mesh's
            z, the truth's -Z. Head rotation moves this too (yaw and pitch swing the mouth
            towards or away from the camera), which 2D points already show.
  head      the same along the head's own forward axis: the truth's model-space z; the
            mesh's point offsets from their centroid (x, -y, -z/k, k the mesh's own depth
            scale against x, y fitted on the take) turned by the TRUE head rotation's
            inverse (an oracle pose: the best de-rotation any fit could give) and scaled to
            cm. What the colour fit misses is here: pucker, funnel, stretch.
  head_self_aligned  the head signal with the mesh de-rotated by its own rigid alignment
            (Horn's quaternion) of its stable points onto the first clear frame's, no truth
            pose: what a colour-only fit could do with the mesh alone.
  head_partial  the head signal's correlation (r; r_self_aligned for the self-aligned one) after removing from mesh and truth alike what
            the 2D mouth shape (the mesh's lip gap and mouth width over the eye distance, in
            the image) predicts linearly: what z adds beyond the 2D points.
Per signal: r (Pearson, mesh against truth over the clear frames), the truth's std (mm), the
slope (mesh mm per true mm), the residual std after the best affine map of the mesh onto the
truth (mm, non-causal: the noise a perfectly calibrated z would still have) and the jitter
(std of the second difference / sqrt(6), mm: frame-to-frame noise, the truth's own beside it).
Per point (head frame): r of the upper and lower lip centres (0, 17) and the corners (61, 291)."""
import json
import math
import sys

LIPS = [61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 375, 321, 405, 314, 17, 84, 181, 91, 146,
        78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308, 324, 318, 402, 317, 14, 87, 178, 88, 95]
# eye corners, lids, nose ridge and wings (as fit_lmsub.py): points that do not move with the mouth
STABLE = [33, 133, 362, 263, 168, 6, 197, 195, 5, 4, 1, 98, 327, 159, 145, 386, 374]
N = 468


def mean(a):
    return sum(a) / len(a)


def pearson(a, b):
    ma, mb = mean(a), mean(b)
    sab = sum((x - ma) * (y - mb) for x, y in zip(a, b))
    saa = sum((x - ma) ** 2 for x in a)
    sbb = sum((y - mb) ** 2 for y in b)
    return sab / math.sqrt(saa * sbb) if saa > 0 and sbb > 0 else float('nan')


def std(a):
    m = mean(a)
    return math.sqrt(sum((x - m) ** 2 for x in a) / len(a))


def solve(A, y):
    """Least squares y ~ A (rows of features) by the normal equations (Gauss-Jordan)."""
    k = len(A[0])
    M = [[sum(r[i] * r[j] for r in A) for j in range(k)] + [sum(r[i] * v for r, v in zip(A, y))]
         for i in range(k)]
    for c in range(k):
        p = max(range(c, k), key=lambda i: abs(M[i][c]))
        M[c], M[p] = M[p], M[c]
        for i in range(k):
            if i != c:
                f = M[i][c] / M[c][c]
                M[i] = [a - f * b for a, b in zip(M[i], M[c])]
    return [M[i][k] / M[i][i] for i in range(k)]


def residual(A, y):
    b = solve(A, y)
    return [v - sum(bi * ri for bi, ri in zip(b, r)) for r, v in zip(A, y)]


def jitter(a):
    d = [a[i - 1] - 2 * a[i] + a[i + 1] for i in range(1, len(a) - 1)]
    return std(d) / math.sqrt(6)


def figures(m, t):
    """m, t: mesh and true signal (mm) over the clear frames."""
    r = pearson(m, t)
    slope = r * std(m) / std(t)
    # residual of the truth after the best affine map of the mesh: the mesh's noise in true mm
    res = residual([[1, v] for v in m], t)
    return {'r': round(r, 3), 'true_std_mm': round(std(t), 3), 'slope': round(slope, 3),
            'resid_std_mm': round(std(res), 3), 'jitter_mm': round(jitter(m), 3),
            'true_jitter_mm': round(jitter(t), 3)}


def quat_matrix(q):
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]


def jacobi_top(S):
    """Eigenvector of the largest eigenvalue of a symmetric 4 x 4 matrix (cyclic Jacobi)."""
    A = [r[:] for r in S]
    V = [[float(i == j) for j in range(4)] for i in range(4)]
    for _ in range(50):
        off = sum(A[i][j] ** 2 for i in range(4) for j in range(4) if i != j)
        if off < 1e-18:
            break
        for p in range(3):
            for q in range(p + 1, 4):
                if abs(A[p][q]) < 1e-30:
                    continue
                th = (A[q][q] - A[p][p]) / (2 * A[p][q])
                t = (1 if th >= 0 else -1) / (abs(th) + math.sqrt(th * th + 1))
                c = 1 / math.sqrt(t * t + 1)
                sn = t * c
                for k in range(4):
                    akp, akq = A[k][p], A[k][q]
                    A[k][p], A[k][q] = c * akp - sn * akq, sn * akp + c * akq
                for k in range(4):
                    apk, aqk = A[p][k], A[q][k]
                    A[p][k], A[q][k] = c * apk - sn * aqk, sn * apk + c * aqk
                for k in range(4):
                    vkp, vkq = V[k][p], V[k][q]
                    V[k][p], V[k][q] = c * vkp - sn * vkq, sn * vkp + c * vkq
    i = max(range(4), key=lambda i: A[i][i])
    return [V[k][i] for k in range(4)]


def horn(src, dst):
    """Rotation matrix R minimising sum |R src_i - dst_i|^2 (both centred): Horn's unit
    quaternion, the top eigenvector of his 4 x 4 matrix."""
    M = [[sum(a[i] * b[j] for a, b in zip(src, dst)) for j in range(3)] for i in range(3)]
    (sxx, sxy, sxz), (syx, syy, syz), (szx, szy, szz) = M
    S = [[sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
         [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
         [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
         [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz]]
    return quat_matrix(jacobi_top(S))


def main():
    name, mesh_path, true_path, rec_path, cam_path = sys.argv[1:6]
    oracle = len(sys.argv) > 6 and sys.argv[6] == '--oracle'
    cam = json.load(open(cam_path))
    fx = cam['fx']
    occ = []
    for line in open(rec_path):
        a = line.split()
        if a and a[0] == 'occlude':
            occ.append((float(a[1]) - 0.3, float(a[2]) + 0.3))
    T = []
    for line in open(true_path):
        a = list(map(float, line.split()))
        T.append(a)
    T.sort(key=lambda a: a[0])
    ts = [a[0] for a in T]

    def truth_at(t):
        # the 100 Hz truth row nearest t (a video frame falls on or within 5 ms of one)
        lo, hi = 0, len(ts) - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if ts[mid] <= t:
                lo = mid
            else:
                hi = mid
        return T[lo] if abs(ts[lo] - t) <= abs(ts[hi] - t) else T[hi]

    rows = []
    n_frames = 0
    for line in open(mesh_path):
        a = line.split()
        n_frames += 1
        t = int(a[0])
        if float(a[1]) <= 0 or len(a) < 2 + 3 * N:
            continue
        if any(o0 <= t / 1e6 <= o1 for o0, o1 in occ):
            continue
        p = list(map(float, a[2:]))
        tr = truth_at(t)
        if oracle:
            # the check of this measurement: the true points, projected, as the mesh
            X = [tr[8 + 6 * i:8 + 6 * i + 3] for i in range(N)]
            s = fx / mean([-X[i][2] for i in STABLE])
            p = []
            for x in X:
                p += [cam['cx'] + cam['fx'] * x[0] / -x[2], cam['cy'] - cam['fy'] * x[1] / -x[2],
                      -x[2] * s]
        rows.append((t, [p[3 * i:3 * i + 3] for i in range(N)], tr))
    if len(rows) < 20:
        print(json.dumps({'name': name, 'skipped': 'fewer than 20 clear frames with a face'}))
        return

    # the mesh's own depth scale k: its z offsets (from the face centroid) against the true
    # depth offsets in px, over lips and stable points of every clear frame
    num = den = 0.0
    idx = LIPS + STABLE
    for t, P, tr in rows:
        X = [tr[8 + 6 * i:8 + 6 * i + 3] for i in range(N)]
        s = fx / mean([-X[i][2] for i in STABLE])
        zm = mean([P[i][2] for i in idx])
        zt = mean([-X[i][2] for i in idx])
        for i in idx:
            u, v = P[i][2] - zm, (-X[i][2] - zt) * s
            num += u * v
            den += v * v
    k = num / den

    sig = {s: ([], []) for s in ('camera', 'head', 'self')}
    # the self-aligned variant's reference: the first clear frame's stable points (mesh
    # axes x, -y, -z/k, centred), turned into head axes by that frame's true pose
    def mesh_vec(P, i, c):
        return [P[i][0] - c[0], -(P[i][1] - c[1]), -(P[i][2] - c[2]) / k]
    P0, tr0 = rows[0][1], rows[0][2]
    c0 = [mean([P0[i][j] for i in STABLE]) for j in range(3)]
    R0 = quat_matrix(tr0[1:5])
    ref = []
    for i in STABLE:
        v = mesh_vec(P0, i, c0)
        ref.append([sum(R0[r][j] * v[r] for r in range(3)) for j in range(3)])
    pts = {i: ([], []) for i in (0, 17, 61, 291)}
    feat = []
    for t, P, tr in rows:
        X = [tr[8 + 6 * i:8 + 6 * i + 3] for i in range(N)]
        H = [tr[8 + 6 * i + 3:8 + 6 * i + 6] for i in range(N)]
        depth = mean([-X[i][2] for i in STABLE])
        mm = 10 * depth / fx  # mm per px at the face
        # camera axis
        m_cam = (mean([P[i][2] for i in LIPS]) - mean([P[i][2] for i in STABLE])) / k * mm
        t_cam = 10 * (mean([-X[i][2] for i in LIPS]) - mean([-X[i][2] for i in STABLE]))
        sig['camera'][0].append(m_cam)
        sig['camera'][1].append(t_cam)
        # head axis: mesh offsets in camera axes (x right, y up, z towards the viewer: the
        # camera looks down -Z), de-rotated by the true pose R^T
        R = quat_matrix(tr[1:5])
        c = [mean([P[i][j] for i in idx]) for j in range(3)]
        hz = {}
        for i in set(LIPS + STABLE + list(pts)):
            v = [P[i][0] - c[0], -(P[i][1] - c[1]), -(P[i][2] - c[2]) / k]
            hz[i] = sum(R[r][2] * v[r] for r in range(3)) * mm
        m_head = mean([hz[i] for i in LIPS]) - mean([hz[i] for i in STABLE])
        t_head = 10 * (mean([H[i][2] for i in LIPS]) - mean([H[i][2] for i in STABLE]))
        sig['head'][0].append(m_head)
        sig['head'][1].append(t_head)
        # self-aligned: the mesh's own rigid alignment of its stable points onto the reference
        # (no truth pose: what a colour-only fit could do with the mesh alone)
        cs = [mean([P[i][j] for i in STABLE]) for j in range(3)]
        Rs = horn([mesh_vec(P, i, cs) for i in STABLE], ref)
        sz = {i: sum(Rs[2][r] * mesh_vec(P, i, cs)[r] for r in range(3)) * mm
              for i in LIPS + STABLE}
        sig['self'][0].append(mean([sz[i] for i in LIPS]) - mean([sz[i] for i in STABLE]))
        sig['self'][1].append(t_head)
        ref_m = mean([hz[i] for i in STABLE])
        ref_t = 10 * mean([H[i][2] for i in STABLE])
        for i in pts:
            pts[i][0].append(hz[i] - ref_m)
            pts[i][1].append(10 * H[i][2] - ref_t)
        eye = math.dist(P[33][:2], P[263][:2])
        feat.append([1, math.dist(P[13][:2], P[14][:2]) / eye, math.dist(P[61][:2], P[291][:2]) / eye])

    out = {'name': name, 'frames': n_frames, 'clear_frames': len(rows),
           'mesh_z_scale': round(k, 3), 'units': 'mm',
           'camera': figures(*sig['camera']), 'head': figures(*sig['head']),
           'head_self_aligned': figures(*sig['self'])}
    m, t = sig['head']
    rm, rt = residual(feat, m), residual(feat, t)
    pred = [a - b for a, b in zip(t, rt)]
    rs = residual(feat, sig['self'][0])
    out['head_partial'] = {'r': round(pearson(rm, rt), 3),
                           'r_self_aligned': round(pearson(rs, rt), 3),
                           'true_explained_by_2d_r': round(pearson(pred, t), 3),
                           'true_resid_std_mm': round(std(rt), 3)}
    out['head_point_r'] = {str(i): round(pearson(*pts[i]), 3) for i in pts}
    print(json.dumps(out))


main()
