"""An independent (Python, stdlib-only) reference of dnn-train's documented training rule, for
known-answer tests (tests/cmd/dnn-train.sh). It follows schemas/acoustic-model.md (the file),
lib/dnn/dnn.h (forward pass, v = momentum v - lr (g + l2 W), W += v; biases without weight
decay) and dnn-train --help (lr halved when the sweep's accuracy does not improve, times
--lr-decay after every sweep, stop after --patience sweeps without improvement, the best
sweep written) -- not the C code. Float64 throughout: the C code's float32 agrees to ~1e-5.

  dnn_sgd.py init OUT.model SEED HIDDEN     write a small random causal ReLU model (13 x 11
                                            inputs, one hidden layer, 120 classes)
  dnn_sgd.py train INIT.model FRAMES OPTS   train as dnn-train --init INIT.model would, on one
                                            utterance, full batches or --batch B on frames
                                            that are all alike; prints a JSON summary
  dnn_sgd.py diff A.model B.model           max |weight difference|
"""
import json
import math
import random
import struct
import sys
import zlib

K = 120
NFEAT, BACK = 13, 10


def write_model(path, net):
    dims = net['dims']
    L = len(dims) - 1
    b = b'AVDNNMDL' + struct.pack('<6I', 1, NFEAT, BACK, 0, 0, L)
    b += struct.pack('<%dI' % (L + 1), *dims)
    for name in net['names']:
        b += name.encode().ljust(32, b'\0')
    b += struct.pack('<%df' % dims[0], *net['mean'])
    b += struct.pack('<%df' % dims[0], *net['istd'])
    for l in range(L):
        for row in net['W'][l]:
            b += struct.pack('<%df' % len(row), *row)
        b += struct.pack('<%df' % dims[l + 1], *net['b'][l])
    b += struct.pack('<I', zlib.crc32(b) & 0xffffffff)
    open(path, 'wb').write(b)


def read_model(path):
    d = open(path, 'rb').read()
    assert d[:8] == b'AVDNNMDL'
    ver, nfeat, back, fwd, act, L = struct.unpack_from('<6I', d, 8)
    o = 32
    dims = list(struct.unpack_from('<%dI' % (L + 1), d, o))
    o += 4 * (L + 1)
    names = [d[o + 32 * i:o + 32 * i + 32].rstrip(b'\0').decode() for i in range(dims[L])]
    o += 32 * dims[L]

    def floats(n):
        nonlocal o
        v = list(struct.unpack_from('<%df' % n, d, o))
        o += 4 * n
        return v
    mean, istd = floats(dims[0]), floats(dims[0])
    W, B = [], []
    for l in range(L):
        flat = floats(dims[l + 1] * dims[l])
        W.append([flat[r * dims[l]:(r + 1) * dims[l]] for r in range(dims[l + 1])])
        B.append(floats(dims[l + 1]))
    assert o + 4 == len(d)
    return {'dims': dims, 'names': names, 'mean': mean, 'istd': istd, 'W': W, 'b': B,
            'act': act, 'back': back, 'fwd': fwd}


def phones():
    return ['sil', 'aa', 'ae', 'ah', 'ao', 'aw', 'ay', 'b', 'ch', 'd', 'dh', 'eh', 'er', 'ey',
            'f', 'g', 'hh', 'ih', 'iy', 'jh', 'k', 'l', 'm', 'n', 'ng', 'ow', 'oy', 'p', 'r',
            's', 'sh', 't', 'th', 'uh', 'uw', 'v', 'w', 'y', 'z', 'zh']  # schemas/phones.md


def init_model(path, seed, hidden):
    rnd = random.Random(seed)
    d0 = NFEAT * (BACK + 1)
    dims = [d0, hidden, K]
    W = [[[rnd.gauss(0, 0.3) for _ in range(dims[l])] for _ in range(dims[l + 1])]
         for l in range(2)]
    B = [[rnd.uniform(0, 0.2) for _ in range(dims[l + 1])] for l in range(2)]
    names = ['%s_%d' % (p, s) for p in phones() for s in (1, 2, 3)]
    write_model(path, {'dims': dims, 'names': names, 'mean': [0.0] * d0, 'istd': [1.0] * d0,
                       'W': W, 'b': B})


def read_frames(path):
    """PLP coefficients in stream order and the LABEL spans (schemas/README.md header)."""
    d = open(path, 'rb').read()
    o, plp, labels = 0, [], []
    while o < len(d):
        typ, ln = struct.unpack_from('<HI', d, o + 6)
        t_us = struct.unpack_from('<q', d, o + 24)[0]
        p = d[o + 32:o + 32 + ln]
        if typ == 2:
            n = struct.unpack_from('<I', p, 4)[0]
            plp.append((t_us, list(struct.unpack_from('<%df' % n, p, 8))))
        elif typ == 11:
            dur, state, nl = struct.unpack_from('<III', p)
            labels.append((t_us, dur, state, p[12:12 + nl].decode()))
        o += 32 + ln
    cls = []
    for t, _ in plp:
        c = -1
        for lt, dur, st, name in labels:
            if lt <= t < lt + dur:
                c = phones().index(name) * 3 + st - 1
        cls.append(c)
    return [f for _, f in plp], cls


def stack(feats, t):
    x = []
    for k in range(t - BACK, t + 1):
        x += feats[min(max(k, 0), len(feats) - 1)]
    return x


def forward(net, x):
    h = [(v - m) * s for v, m, s in zip(x, net['mean'], net['istd'])]
    hs = [h]
    L = len(net['W'])
    for l in range(L):
        a = [sum(w * v for w, v in zip(row, h)) + bb for row, bb in zip(net['W'][l], net['b'][l])]
        if l < L - 1:
            h = [max(0.0, v) for v in a]
        else:
            m = max(a)
            e = [math.exp(v - m) for v in a]
            s = sum(e)
            h = [v / s for v in e]
        hs.append(h)
    return hs


def step(net, vel, X, Y, lr, mom, l2, Q=None):
    """One minibatch step on the labels Y, or with Q on soft targets (one distribution a row:
    loss -sum q log p, gradient (p - q) / n at the logits; dnn_distil.py), the hits still
    counted against Y; returns (correct, loss)."""
    L = len(net['W'])
    gW = [[[0.0] * len(r) for r in net['W'][l]] for l in range(L)]
    gB = [[0.0] * len(net['b'][l]) for l in range(L)]
    correct, loss = 0, 0.0
    n = len(X)
    for k, (x, y) in enumerate(zip(X, Y)):
        hs = forward(net, x)
        p = hs[-1]
        correct += max(range(len(p)), key=lambda i: (p[i], -i)) == y
        if Q is None:
            loss -= math.log(max(p[y], 1e-30))
            delta = [(pi - (i == y)) / n for i, pi in enumerate(p)]
        else:
            loss -= sum(qc * math.log(max(pc, 1e-30)) for pc, qc in zip(p, Q[k]) if qc)
            delta = [(pc - qc) / n for pc, qc in zip(p, Q[k])]
        for l in range(L - 1, -1, -1):
            hin = hs[l]
            for r, dr in enumerate(delta):
                if dr:
                    row = gW[l][r]
                    for c, v in enumerate(hin):
                        row[c] += dr * v
                gB[l][r] += dr
            if l:
                back = [sum(net['W'][l][r][c] * delta[r] for r in range(len(delta)))
                        for c in range(len(hin))]
                delta = [b if hin[c] > 0 else 0.0 for c, b in enumerate(back)]
    for l in range(L):
        for r in range(len(net['W'][l])):
            for c in range(len(net['W'][l][r])):
                v = mom * vel['W'][l][r][c] - lr * (gW[l][r][c] + l2 * net['W'][l][r][c])
                vel['W'][l][r][c] = v
                net['W'][l][r][c] += v
            v = mom * vel['b'][l][r] - lr * gB[l][r]
            vel['b'][l][r] = v
            net['b'][l][r] += v
    return correct, loss / n


def train(init, frames, opts):
    net = read_model(init)
    feats, cls = read_frames(frames)
    idx = [i for i, c in enumerate(cls) if c >= 0]
    X = [stack(feats, i) for i in idx]
    Y = [cls[i] for i in idx]
    return sweeps(net, X, Y, opts)


def sweeps(net, X, Y, opts, Q=None):
    """dnn-train's sweeps over stacked inputs X (minibatches of opts['batch'], default all):
    the best sweep by its accuracy on the labels Y, the rate halved when a sweep does not
    improve, --lr-decay after each, stopping after --patience sweeps without a gain; on soft
    targets Q when given (dnn_distil.py). Returns (last net, best net, summary)."""
    vel = {'W': [[[0.0] * len(r) for r in W] for W in net['W']],
           'b': [[0.0] * len(b) for b in net['b']]}
    lr, best, bad, done = opts['lr'], -1.0, 0, 0
    best_net = json.loads(json.dumps(net))
    batch = opts.get('batch', len(X))
    accs, losses = [], []
    while done < opts['epochs'] and bad < opts['patience']:
        hits, loss = 0, 0.0
        for b0 in range(0, len(X), batch):
            c, l = step(net, vel, X[b0:b0 + batch], Y[b0:b0 + batch], lr, opts['momentum'],
                        opts['l2'], Q=None if Q is None else Q[b0:b0 + batch])
            hits += c
            loss += l
        acc = hits / len(X)
        accs.append(acc)
        losses.append(loss)
        if acc > best:
            best, bad = acc, 0
            best_net = json.loads(json.dumps(net))
        else:
            bad += 1
            lr *= 0.5
        lr *= opts['lr_decay']
        done += 1
    return net, best_net, {'sweeps': done, 'lr': lr, 'bad': bad, 'best_acc': best,
                           'accs': accs, 'losses': losses}


def max_diff(a, b):
    m = 0.0
    for l in range(len(a['W'])):
        for ra, rb in zip(a['W'][l], b['W'][l]):
            m = max(m, max(abs(x - y) for x, y in zip(ra, rb)))
        m = max(m, max(abs(x - y) for x, y in zip(a['b'][l], b['b'][l])))
    return m


if __name__ == '__main__':
    cmd = sys.argv[1]
    if cmd == 'init':
        init_model(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
    elif cmd == 'train':
        # train INIT FRAMES JSON-OPTS [CURRENT_OUT BEST_OUT]
        net, best_net, summary = train(sys.argv[2], sys.argv[3], json.loads(sys.argv[4]))
        if len(sys.argv) > 6:
            write_model(sys.argv[5], net)
            write_model(sys.argv[6], best_net)
        print(json.dumps(summary))
    elif cmd == 'diff':
        print('%.9g' % max_diff(read_model(sys.argv[2]), read_model(sys.argv[3])))
