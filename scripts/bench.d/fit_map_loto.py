"""Leave-one-take-out check of mlfit's colour-only output map (issue 10; session 12), for
choosing a map on the tuning renders only: for each TAKE_DIR, the clear-frame mouth error of
the fit's own weights (none), of the shipped data/fit-map-2d.txt (shipped) and of a map
retrained on the other takes (loto, lambda $LAM, default 10), as the mean lip-vector vertex
distance (cm; the distance train-fit-map's lambda was chosen with); then, for the takes with
rest frames, how much the largest mean mouth/jaw weight at rest rises through the left-out
map, and each take's largest rest weight. The fits are scripts/train-fit-map's (cached in
build/fit-map; FACEMARK_OPTS and MLFIT_OPTS as there). Not a benchmark (scripts/bench
runs bench.d/*.sh only).
    BIN=bin /usr/bin/python3 scripts/bench.d/fit_map_loto.py TAKE_DIR...   (never a held-out take)"""
import os, sys, importlib.util, importlib.machinery, numpy as np
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
loader = importlib.machinery.SourceFileLoader('tfm', ROOT + '/scripts/train-fit-map')
spec = importlib.util.spec_from_loader('tfm', loader); tfm = importlib.util.module_from_spec(spec); loader.exec_module(tfm)
B = os.environ.get('BIN', os.path.join(ROOT, 'bin')); work = ROOT + '/build/fit-map'
takes = sys.argv[1:]
names = tfm.model_names(ROOT + '/data/face.model'); NE = len(names)
rows = [j for j, n in enumerate(names) if not n.startswith(('brow', 'eye'))]
D = {os.path.basename(d): tfm.take_data(B, d, work) for d in takes}
lb = tfm.lip_basis(B)[:, 1:]
def avd(W, T):
    d = ((W - T) @ lb.T).reshape(len(W), -1, 3); return np.sqrt((d ** 2).sum(2)).mean(1)
def train(keys, lam=10.0):
    F = np.vstack([D[k][0] for k in keys]); T = np.vstack([D[k][1] for k in keys]); R = np.vstack([D[k][2] for k in keys])
    r = R.mean(0); X, Y = (F - r)[:, rows], (T - F)[:, rows]
    M = np.linalg.solve(X.T @ X + lam * np.eye(len(rows)), X.T @ Y).T
    C = np.eye(NE); C[np.ix_(rows, rows)] += M; c = np.zeros(NE); c[rows] = -M @ r[rows]
    return C, c
# the shipped map
C0 = np.eye(NE); c0 = np.zeros(NE); idx = {n: i for i, n in enumerate(names)}
for l in open(ROOT + '/data/fit-map-2d.txt'):
    a = l.split()
    if a and a[0] == 'map': C0[idx[a[1]], idx[a[2]]] = float(a[3])
    if a and a[0] == 'offset': c0[idx[a[1]]] = float(a[2])
lam = float(os.environ.get('LAM', '10'))
S = {'none': [], 'shipped': [], 'loto': []}
for k in D:
    F, T, R = D[k]
    C, c = train([x for x in D if x != k], lam)
    e = {'none': avd(F, T), 'shipped': avd(F @ C0.T + c0, T), 'loto': avd(F @ C.T + c, T)}
    print(k, len(F), *['%s %.4f' % (v, e[v].mean()) for v in e])
    for v in e: S[v].append(e[v])
print('POOLED', *['%s %.4f' % (v, np.concatenate(S[v]).mean()) for v in S])
mouth = [j for j, n in enumerate(names) if n.startswith(('mouth', 'jaw'))]
rise = []
for k in D:
    F, T, R = D[k]
    if not len(R): continue
    C, c = train([x for x in D if x != k], lam)
    a = (R @ C.T + c)[:, mouth].mean(0).max(); b = R[:, mouth].mean(0).max()
    rise.append((round(a - b, 4), k))
print('REST rise max', max(rise), 'takes with rest', len(rise))
for k in D:
    F, T, R = D[k]
    if not len(R): continue
    C, c = train([x for x in D if x != k], lam)
    m = (R @ C.T + c)[:, mouth].mean(0); m0 = R[:, mouth].mean(0)
    j = int(np.argmax(m)); j0 = int(np.argmax(m0))
    print('rest', k, len(R), 'mapped max', names[mouth[j]], round(float(m[j]), 3), 'fit max', names[mouth[j0]], round(float(m0[j0]), 3))
