# Measurement on EvoGym 2.0 (MIT): how far a point mass's reported velocity differs from its
# actual displacement over the last step, under a random open-loop gait on the walker.
import numpy as np, os
from evogym import EvoWorld, EvoSim, utils
os.chdir('/work/authors')
rng = np.random.default_rng(0)
w = EvoWorld.from_json(os.path.join('worlds', 'simple_environment.json'))
g = np.array([[float(c) for c in r] for r in '00000/00000/03330/01010/01010'.split('/')])
w.add_from_array(name='robot', structure=g, x=1, y=1, connections=utils.get_full_connectivity(g))
s = EvoSim(w)
DT = None
rep, act = [], []
for trial in range(10):
    s.reset(); ph = rng.uniform(0, 2*np.pi, 3)
    prev = s.object_pos_at_time(s.get_time(), 'robot').copy()
    for t in range(500):
        if t % 5 == 0:
            s.set_action('robot', 1.1 + 0.5*np.sin(2*np.pi*t/25 + ph))
        s.step()
        p = s.object_pos_at_time(s.get_time(), 'robot').copy(); v = s.object_vel_at_time(s.get_time(), 'robot')
        if t > 20:
            rep.append(v.ravel()); act.append(((p - prev)).ravel())
        prev = p
rep = np.concatenate(rep); act = np.concatenate(act)
k = np.median(np.abs(rep[np.abs(act) > 0.01]) / np.abs(act[np.abs(act) > 0.01]))
print('median |v| / |dx per step| where moving:', round(float(k), 1), '(1/dt per step)')
impl = act * k
print('corr(reported v, dx/dt):', round(float(np.corrcoef(rep, impl)[0, 1]), 3))
print('median |tanh(v/10)|', round(float(np.median(np.abs(np.tanh(rep/10)))), 3), ' vs from displacement', round(float(np.median(np.abs(np.tanh(impl/10)))), 3))
still = np.abs(impl) < 1.0
print('share of samples that barely move (|dx/dt| < 1 voxel/s):', round(float(still.mean()), 3), '; of those, share with |v| > 10:', round(float((np.abs(rep[still]) > 10).mean()), 3))
