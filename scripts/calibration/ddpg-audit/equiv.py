"""Feed one fixed sequence of transitions to the authors' DDPG (their classes, unchanged) and dump
initial and final parameters, so lamarck's Agent can be fed the same sequence and compared.
Measurement only: imports their code from /work/authors, copies none of it."""
import os, sys, types, json, random
import numpy as np, torch
AUTH = '/work/authors'
os.chdir(AUTH); sys.path.insert(0, AUTH)
import configs
cfg = types.ModuleType('configs.config')
exec(compile(open('configs/example.py').read(), 'configs/example.py', 'exec'), cfg.__dict__)
cfg.CONTROLLER_TYPE = 'nn'; cfg.LEARN_METHOD = 'ddpg'
sys.modules['configs.config'] = cfg; configs.config = cfg
from reinforcement_learning.ddpg import DDPG

lr = float(sys.argv[1]); N = int(sys.argv[2]); out = sys.argv[3]; RS = float(sys.argv[4]) if len(sys.argv) > 4 else 0.3
M, I, H = 3, 30, 10
random.seed(0); torch.manual_seed(0)
agent = DDPG(M)
agent.policy_lr = lr; agent.critic_lr = lr; agent.set_critic_optimizer(lr)

def critic_flat(prefix=''):
    names = ['critic_hidden_weights', 'critic_hidden_biases', 'critic_hidden2_weights',
             'critic_hidden2_biases', 'critic_output_weights', 'critic_output_biases']
    return np.concatenate([getattr(agent, prefix + n).detach().numpy().astype(np.float32).ravel() for n in names]).tolist()

rng = np.random.default_rng(1)
P = H * I + 2 * H + 1
g = rng.uniform(-1, 1, P).astype(np.float32)
f = np.float32
hw = np.zeros((I, H), np.float32)
for k in range(H):
    hw[:, k] = g[k * I:(k + 1) * I] * f(1.0)
hb = (g[H * I:H * I + H] * f(0.1)).reshape(1, H)
ow = (g[H * I + H:H * I + 2 * H] * f(2.0)).reshape(H, 1)
ob = (g[H * I + 2 * H:] * f(1.0)).reshape(1, 1)
pw = {'hidden_weights': torch.nn.Parameter(torch.tensor(hw)), 'hidden_biases': torch.nn.Parameter(torch.tensor(hb)),
      'output_weights': torch.nn.Parameter(torch.tensor(ow)), 'output_biases': torch.nn.Parameter(torch.tensor(ob))}
agent.set_policy_optimizer(pw, agent.policy_lr)
agent.set_update_networks(True, True)

def actor_flat():
    hw_, hb_, ow_, ob_ = (pw[k].detach().numpy() for k in ['hidden_weights', 'hidden_biases', 'output_weights', 'output_biases'])
    return np.concatenate([hw_.T.ravel(), hb_.ravel(), ow_.ravel(), ob_.ravel()]).astype(np.float32).tolist()

init = dict(critic=critic_flat(), target=critic_flat('target_'), actor_decoded=actor_flat(), genome=g.astype(float).tolist())
buffer = []
trans = []
for k in range(N):
    s = rng.uniform(-1, 1, (M, I)).astype(np.float32)
    s2 = rng.uniform(-1, 1, (M, I)).astype(np.float32)
    a = rng.uniform(0, 1, (M, 1)).astype(np.float32)
    r = float(np.float32(rng.normal(0, RS)))
    trans.append(dict(s=s.ravel().astype(float).tolist(), a=a.ravel().astype(float).tolist(), r=r, s2=s2.ravel().astype(float).tolist()))
    buffer.append(([row for row in s], a, r, [row for row in s2]))
    agent.update(pw, buffer)
json.dump(dict(lr=lr, n_act=M, inputs=I, init=init, transitions=trans,
               final=dict(critic=critic_flat(), target=critic_flat('target_'), actor_decoded=actor_flat())), open(out, 'w'))
print('wrote', out)
