"""An independent (Python, stdlib-only) reference of dnn-train --teacher (distillation, issue
16), for known-answer tests (tests/cmd/dnn-train.sh). It follows dnn-train --help and lib/dnn/dnn.h
(dnn_loss_grad_soft: loss -sum q log p, gradient (p - q) / n at the logits), not the C code:
each teacher stacks the frame's context with its own ctx_back / ctx_fwd (schemas/acoustic-model.md)
from the same utterance, the target is W x the teachers' mean posterior + (1 - W) x one-hot(label),
the sweep's accuracy (which picks the best sweep and halves the rate) stays on the labels. The
rest of the training rule is dnn_sgd.py's. Float64 throughout. ReLU models only.

  dnn_distil.py train INIT FRAMES T1[,T2...] W OPTS CUR BEST   train as dnn-train --init INIT
        --teacher T1,T2 --teacher-weight W would on one utterance in full batches (--val-frac 0,
        --batch above the frame count); writes the last and the best sweep's weights, prints a
        JSON summary
  dnn_distil.py kl T1[,T2...] MODEL FRAMES     mean over the labelled frames of KL(teachers'
        mean posterior || MODEL's), in nats
"""
import json
import math
import sys

import dnn_sgd as S


def stack(net, feats, t):
    """Frames t - back .. t + fwd of the utterance, oldest first, clamped at its edges."""
    x = []
    for k in range(t - net['back'], t + net['fwd'] + 1):
        x += feats[min(max(k, 0), len(feats) - 1)]
    return x


def posterior(net, feats, t):
    assert net['act'] == 0, 'ReLU models only'
    return S.forward(net, stack(net, feats, t))[-1]


def mean_posterior(teachers, feats, t):
    ps = [posterior(m, feats, t) for m in teachers]
    return [sum(p[c] for p in ps) / len(ps) for c in range(len(ps[0]))]


def targets(teachers, weight, feats, t, y):
    q = mean_posterior(teachers, feats, t)
    return [weight * qc + (1 - weight) * (c == y) for c, qc in enumerate(q)]


def train(init, frames, teacher_paths, weight, opts):
    net = S.read_model(init)
    teachers = [S.read_model(p) for p in teacher_paths]
    feats, cls = S.read_frames(frames)
    idx = [i for i, c in enumerate(cls) if c >= 0]
    X = [stack(net, feats, i) for i in idx]
    Y = [cls[i] for i in idx]
    Q = [targets(teachers, weight, feats, i, cls[i]) for i in idx]
    return S.sweeps(net, X, Y, opts, Q=Q)


def kl(teacher_paths, model, frames):
    teachers = [S.read_model(p) for p in teacher_paths]
    net = S.read_model(model)
    feats, cls = S.read_frames(frames)
    idx = [i for i, c in enumerate(cls) if c >= 0]
    tot = 0.0
    for i in idx:
        q = mean_posterior(teachers, feats, i)
        p = posterior(net, feats, i)
        tot += sum(qc * math.log(qc / max(pc, 1e-30)) for qc, pc in zip(q, p) if qc > 0)
    return tot / len(idx)


if __name__ == '__main__':
    cmd = sys.argv[1]
    if cmd == 'train':
        cur, best_net, summary = train(sys.argv[2], sys.argv[3], sys.argv[4].split(','),
                                       float(sys.argv[5]), json.loads(sys.argv[6]))
        S.write_model(sys.argv[7], cur)
        S.write_model(sys.argv[8], best_net)
        print(json.dumps(summary))
    elif cmd == 'kl':
        print('%.9g' % kl(sys.argv[2].split(','), sys.argv[3], sys.argv[4]))
