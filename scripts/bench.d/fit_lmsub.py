"""Shared by fit-lmoracle.sh (not a benchmark itself): rewrite a frame stream's 468-point
LANDMARKS frames with some points replaced by where a perfect detector would put them, to
measure which of the detector's points the fit loses accuracy on. Every other frame, and the
confidences, pass through unchanged; the stream format is schemas/README.md's (32-byte
header, CRC-32 of the payload) and schemas/landmarks.frame's.

Usage: fit_lmsub.py VARIANT TRUE_POINTS FRAMES [RECORDING_TXT] > FRAMES
  TRUE_POINTS  `test_fit --true-points DIR` output (100 Hz; interpolated to each frame's time)
  VARIANT      lips       the 40 lip-contour points true, the rest as detected
               rest       every point but the lips true, the lips as detected
               all        every point true
               unbiased   the detected points less the take's own mean detector offset (in a
                          face frame fitted to stable points each frame; over the clear frames
                          0.3 s or more from the recording's occlusion windows): the best any
                          static, look-specific landmark correction could do (non-causal)"""
import struct
import sys
import zlib

LIPS = [61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 375, 321, 405, 314, 17, 84, 181, 91, 146,
        78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308, 324, 318, 402, 317, 14, 87, 178, 88, 95]
# eye corners, lids, nose ridge and wings: points that do not move with the mouth
STABLE = [33, 133, 362, 263, 168, 6, 197, 195, 5, 4, 1, 98, 327, 159, 145, 386, 374]
HDR = struct.Struct('<4sHHIIQq')
T_LANDMARKS = 6
N = 468


def frames(f):
    while True:
        h = f.read(HDR.size)
        if len(h) < HDR.size:
            return
        magic, ver, typ, n, crc, seq, t = HDR.unpack(h)
        yield ver, typ, seq, t, f.read(n)


def write(f, ver, typ, seq, t, payload):
    f.write(HDR.pack(b'AVFR', ver, typ, len(payload), zlib.crc32(payload) & 0xffffffff, seq, t))
    f.write(payload)


def parse(p):
    ps, score = struct.unpack_from('<If', p, 0)
    n, = struct.unpack_from('<I', p, 24)
    return ps, score, n, list(struct.unpack_from('<%df' % (2 * n), p, 28))


def with_points(p, n, pts):
    return p[:28] + struct.pack('<%df' % (2 * n), *pts) + p[28 + 8 * n:]


def true_points(path):
    T = {}
    for line in open(path):
        a = line.split()
        T[int(a[0])] = list(map(float, a[1:]))
    return T


def true_at(T, t):
    k0 = t // 10000 * 10000
    if k0 not in T:
        return None
    u = (t - k0) / 10000
    if u == 0 or k0 + 10000 not in T:
        return T[k0]
    return [(1 - u) * a + u * b for a, b in zip(T[k0], T[k0 + 10000])]


def solve3(A, b):
    """x with A x = b, 3 x 3, Cramer's rule (A is a small normal matrix)."""
    def det(M):
        return (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
                M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]))
    d = det(A)
    out = []
    for k in range(3):
        M = [row[:] for row in A]
        for i in range(3):
            M[i][k] = b[i]
        out.append(det(M) / d)
    return out


def frame_of(pts, ref):
    """The affine map (2 x 3) taking pts' stable points onto ref's, least squares."""
    A = [[0.0] * 3 for _ in range(3)]
    bx, by = [0.0] * 3, [0.0] * 3
    for i, j in enumerate(STABLE):
        x = (pts[2 * j], pts[2 * j + 1], 1.0)
        for a in range(3):
            for b in range(3):
                A[a][b] += x[a] * x[b]
            bx[a] += x[a] * ref[2 * i]
            by[a] += x[a] * ref[2 * i + 1]
    return solve3(A, bx), solve3(A, by)


def to_face(M, x, y):
    return M[0][0] * x + M[0][1] * y + M[0][2], M[1][0] * x + M[1][1] * y + M[1][2]


def from_face(M, u, v):
    a, b, c = M[0]
    d, e, f = M[1]
    det = a * e - b * d
    u, v = u - c, v - f
    return (e * u - b * v) / det, (a * v - d * u) / det


def mean_offset(inp, T, occ):
    """Pass 1 of 'unbiased': the reference stable shape (the first clear frame's) and the mean
    detected-minus-true offset of every point in that face frame over the clear frames."""
    ref, acc, n = None, [0.0] * (2 * N), 0
    for ver, typ, seq, t, p in frames(inp):
        if typ != T_LANDMARKS:
            continue
        ps, score, n_pts, pts = parse(p)
        tr = true_at(T, t)
        if n_pts != N or score <= 0 or tr is None or any(a - 0.3 <= t / 1e6 <= b + 0.3 for a, b in occ):
            continue
        if ref is None:
            ref = [c for j in STABLE for c in (pts[2 * j], pts[2 * j + 1])]
        M = frame_of(pts, ref)
        for i in range(N):
            du, dv = to_face(M, pts[2 * i], pts[2 * i + 1])
            tu, tv = to_face(M, tr[2 * i], tr[2 * i + 1])
            acc[2 * i] += du - tu
            acc[2 * i + 1] += dv - tv
        n += 1
    return ref, [a / max(n, 1) for a in acc]


def main():
    variant, tpath = sys.argv[1], sys.argv[2]
    if variant not in ('lips', 'rest', 'all', 'unbiased'):
        sys.exit('fit_lmsub.py: unknown variant %r (lips, rest, all, unbiased)' % variant)
    T = true_points(tpath)
    out = sys.stdout.buffer
    ref = off = None
    if variant == 'unbiased':  # two passes: the offset needs the whole take
        occ = []
        if len(sys.argv) > 4:
            occ = [(float(r[1]), float(r[2])) for r in (l.split() for l in open(sys.argv[4]))
                   if r and r[0] == 'occlude']
        with open(sys.argv[3], 'rb') as f:
            ref, off = mean_offset(f, T, occ)
    inp = open(sys.argv[3], 'rb')
    lips = set(LIPS)
    for ver, typ, seq, t, p in frames(inp):
        if typ == T_LANDMARKS:
            ps, score, n, pts = parse(p)
            tr = true_at(T, t)
            if n == N and score > 0 and tr is not None and ref is not None:
                M = frame_of(pts, ref)
                for i in range(N):
                    u, v = to_face(M, pts[2 * i], pts[2 * i + 1])
                    pts[2 * i], pts[2 * i + 1] = from_face(M, u - off[2 * i], v - off[2 * i + 1])
                p = with_points(p, n, pts)
            elif n == N and score > 0 and tr is not None:
                for i in range(N):
                    if variant == 'all' or (i in lips) == (variant == 'lips'):
                        pts[2 * i], pts[2 * i + 1] = tr[2 * i], tr[2 * i + 1]
                p = with_points(p, n, pts)
        write(out, ver, typ, seq, t, p)


main()
