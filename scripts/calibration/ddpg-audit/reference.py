"""Writes tests/data/ddpg/authors_update.json: what the authors' DDPG class makes of a fixed
sequence of transitions, for the unit test `authors_ddpg_update` in src/learn/ddpg/agent.rs.

Measurement only, like equiv.py: it imports their `DDPG` class unchanged from a checkout of
their code (egedebruin/evogym-bayesian-optimization, branch alife2026; default /work/authors)
at run time and copies none of it into this repository.

Everything the update starts from is a formula that the Rust test computes too, so the fixture
holds only results:

    u(stream, k)  = (splitmix64(stream * 2^32 + k) >> 11) * 2^-53        in [0, 1), exact
    U(stream, k, lo, hi) = float32(lo + (hi - lo) * u(stream, k))        (f64 arithmetic)

    genome      g[k]            = U(1, k, -1, 1)        k < 321, lamarck's genome layout
    critic      q[k]            = U(2, k, -r, r)        lamarck's flat layout (W1 62x128 row-major,
                                                        b1, W2 128x64, b2, w3, b3); r = 0.01 for
                                                        biases, 0.1 for weights
    transition t (t < 40), actuator m < 2, input i < 30:
      s[t][m][i]  = U(3, 60 t + 30 m + i, -1, 1)
      s'[t][m][i] = U(4, 60 t + 30 m + i, -1, 1)
      a[t][m]     = U(5, 2 t + m, 0, 1)
      r[t]        = float32(A(t) * (2 u(6, t) - 1)),  A(t) = 0.3 for t < 20, else 4.0

The small rewards of the first half leave the critic's gradient under the clip norm of 1; the
large ones of the second half push it above from transition 27 on (54 of the 200 critic steps,
the fixture's "clipped"). The actor's gradient stays far below 1, so its clip never acts.

Their layout against lamarck's: critic tensors are flattened in order as they are (their
`critic_hidden_weights` is (62, 128) with rows [s_0 (30), s_1 (30), a_0, a_1], lamarck's W1 is
the same row-major block); the actor's decoded flat vector is `hidden_weights.T` (10 x 30, unit
by unit, lamarck's genome order), `hidden_biases` (10), `output_weights` (10), `output_biases`
(1), the genome decoded with scales 1 / 0.1 / 2 / 1.

With 40 transitions every batch is the whole buffer (min(64, n)); only its order is random, so
the result depends on the sampling seed through float summation order alone. The fixture's
"order_spread" is that dependence measured on their side (a second run, another Python seed).

Usage: /work/authors-venv/bin/python scripts/calibration/ddpg-audit/reference.py \
           [--authors /work/authors] [--out tests/data/ddpg/authors_update.json]
"""
import argparse
import json
import os
import subprocess
import sys
import types

import numpy as np
import torch

M, I, H = 2, 30, 10
N = 40
LR = 1e-4
STRIDE = 13  # critic / target subset: every 13th flat parameter (13 is prime to 128 and 64)
MASK = (1 << 64) - 1


def splitmix64(x):
    z = (x + 0x9E3779B97F4A7C15) & MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def u(stream, k):
    return (splitmix64((stream << 32) + k) >> 11) * 2.0 ** -53


def U(stream, k, lo, hi):
    return np.float32(lo + (hi - lo) * u(stream, k))


def reward(t):
    amp = 0.3 if t < 20 else 4.0
    return np.float32(amp * (2.0 * u(6, t) - 1.0))


D = M * I + M
SHAPES = [(D, 128), (128,), (128, 64), (64,), (64, 1), (1,)]
NAMES = ['critic_hidden_weights', 'critic_hidden_biases', 'critic_hidden2_weights',
         'critic_hidden2_biases', 'critic_output_weights', 'critic_output_biases']


def critic_init():
    flat, k = [], 0
    for j, shape in enumerate(SHAPES):
        r = 0.01 if j % 2 == 1 else 0.1
        n = int(np.prod(shape))
        flat.append(np.array([U(2, k + i, -r, r) for i in range(n)], np.float32).reshape(shape))
        k += n
    return flat


def load_ddpg(authors):
    os.chdir(authors)
    sys.path.insert(0, authors)
    import configs
    cfg = types.ModuleType('configs.config')
    exec(compile(open('configs/example.py').read(), 'configs/example.py', 'exec'), cfg.__dict__)
    cfg.CONTROLLER_TYPE = 'nn'
    cfg.LEARN_METHOD = 'ddpg'
    sys.modules['configs.config'] = cfg
    configs.config = cfg
    from reinforcement_learning.ddpg import DDPG
    return DDPG


def run(DDPG, sample_seed):
    """Their DDPG fed the N transitions; returns final critic, target (lists of tensors as
    numpy) and the decoded actor (lamarck's order)."""
    import random
    agent = DDPG(M)  # consumes Python `random` for its own critic init, overwritten below
    assert agent.gamma == 0.95 and agent.tau == 0.01 and agent.critic_lr == LR
    with torch.no_grad():
        for name, value in zip(NAMES, critic_init()):
            getattr(agent, name).data.copy_(torch.tensor(value))
    agent.set_target_critic_parameters()
    g = np.array([U(1, k, -1.0, 1.0) for k in range(H * I + 2 * H + 1)], np.float32)
    f = np.float32
    hw = np.ascontiguousarray(g[:H * I].reshape(H, I).T * f(1.0))
    hb = (g[H * I:H * I + H] * f(0.1)).reshape(1, H)
    ow = (g[H * I + H:H * I + 2 * H] * f(2.0)).reshape(H, 1)
    ob = (g[H * I + 2 * H:] * f(1.0)).reshape(1, 1)
    pw = {k: torch.nn.Parameter(torch.tensor(v)) for k, v in
          [('hidden_weights', hw), ('hidden_biases', hb), ('output_weights', ow), ('output_biases', ob)]}
    agent.set_policy_optimizer(pw, agent.policy_lr)
    agent.set_update_networks(True, True)
    random.seed(sample_seed)
    buffer = []
    for t in range(N):
        s = np.array([[U(3, 60 * t + 30 * m + i, -1.0, 1.0) for i in range(I)] for m in range(M)], np.float32)
        s2 = np.array([[U(4, 60 * t + 30 * m + i, -1.0, 1.0) for i in range(I)] for m in range(M)], np.float32)
        a = np.array([[U(5, 2 * t + m, 0.0, 1.0)] for m in range(M)], np.float32)
        buffer.append((s, a, float(reward(t)), s2))
        agent.update(pw, buffer)
    critic = [getattr(agent, n).detach().numpy().copy() for n in NAMES]
    target = [getattr(agent, 'target_' + n).detach().numpy().copy() for n in NAMES]
    actor = np.concatenate([pw['hidden_weights'].detach().numpy().T.ravel(),
                            pw['hidden_biases'].detach().numpy().ravel(),
                            pw['output_weights'].detach().numpy().ravel(),
                            pw['output_biases'].detach().numpy().ravel()]).astype(np.float32)
    init_actor = np.concatenate([hw.T.ravel(), hb.ravel(), ow.ravel(), ob.ravel()])
    assert np.array_equal(init_actor, g * np.array([1.0] * (H * I) + [0.1] * H + [2.0] * H + [1.0], np.float32))
    return critic, target, actor


def flat(tensors):
    return np.concatenate([t.ravel() for t in tensors]).astype(np.float32)


def rel(got, want, init):
    got, want, init = (np.asarray(x, np.float64) for x in (got, want, init))
    return float(np.linalg.norm(got - want) / np.linalg.norm(want - init))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--authors', default='/work/authors')
    ap.add_argument('--out', default=os.path.join(os.getcwd(), 'tests/data/ddpg/authors_update.json'))
    args = ap.parse_args()
    out = os.path.abspath(args.out)
    torch.set_num_threads(1)
    commit = subprocess.run(['git', '-C', args.authors, 'rev-parse', 'HEAD'], capture_output=True,
                            text=True).stdout.strip()
    DDPG = load_ddpg(args.authors)

    # Record every gradient norm their code clips (torch's clip_grad_norm_ returns it).
    norms = []
    clip = torch.nn.utils.clip_grad_norm_

    def recording(params, max_norm, *a, **kw):
        params = list(params)
        total = clip(params, max_norm, *a, **kw)
        norms.append((len(params), float(total)))
        return total
    torch.nn.utils.clip_grad_norm_ = recording

    critic, target, actor = run(DDPG, 0)
    critic_norms = [n for p, n in norms if p == 6]
    actor_norms = [n for p, n in norms if p == 4]
    assert len(critic_norms) == 5 * N and len(actor_norms) == N
    norms.clear()
    critic2, target2, actor2 = run(DDPG, 1)

    q0 = critic_init()
    g = np.array([U(1, k, -1.0, 1.0) for k in range(H * I + 2 * H + 1)], np.float32)
    a0 = g * np.array([1.0] * (H * I) + [0.1] * H + [2.0] * H + [1.0], np.float32)

    def net(tensors):
        fl = flat(tensors)
        return dict(
            values=[float(x) for x in fl[::STRIDE]] + [float(fl[-1])],
            norms=[float(np.linalg.norm(t.astype(np.float64))) for t in tensors],
            moved=[float(np.linalg.norm(t.astype(np.float64) - t0.astype(np.float64)))
                   for t, t0 in zip(tensors, q0)],
        )

    fixture = dict(
        about="The authors' DDPG class (reinforcement_learning/ddpg.py, their code unchanged) fed "
              "40 formula transitions from formula initial parameters; see the generator's "
              "docstring for the formulas and layouts. Values are float32 written as decimals.",
        generator='scripts/calibration/ddpg-audit/reference.py',
        authors_commit=commit,
        torch=torch.__version__,
        n_act=M, inputs=I, transitions=N, lr=LR, gamma=0.95, tau=0.01, critic_updates=5,
        critic_stride=STRIDE,
        clipped=dict(
            critic=sum(n > 1.0 for n in critic_norms), critic_of=len(critic_norms),
            critic_norm_range=[min(critic_norms), max(critic_norms)],
            actor=sum(n > 1.0 for n in actor_norms), actor_of=len(actor_norms),
            actor_norm_range=[min(actor_norms), max(actor_norms)],
        ),
        order_spread=dict(
            critic=rel(flat(critic2), flat(critic), flat(q0)),
            target=rel(flat(target2), flat(target), flat(q0)),
            actor=rel(actor2, actor, a0),
        ),
        actor=[float(x) for x in actor],
        critic=net(critic),
        target=net(target),
    )

    def compact(o):
        # float32 values as their shortest decimal (what np.float32's repr prints)
        if isinstance(o, float):
            return float(repr(np.float32(o))) if abs(o) < 1e30 else o
        if isinstance(o, list):
            return [compact(x) for x in o]
        if isinstance(o, dict):
            return {k: compact(v) for k, v in o.items()}
        return o
    for key in ('actor',):
        fixture[key] = compact(fixture[key])
    for key in ('critic', 'target'):
        fixture[key]['values'] = compact(fixture[key]['values'])
    with open(out, 'w') as fh:
        json.dump(fixture, fh, separators=(',', ':'))
        fh.write('\n')
    print('wrote', out, os.path.getsize(out), 'bytes')
    print('clipped', fixture['clipped'])
    print('order spread', fixture['order_spread'])


if __name__ == '__main__':
    main()
