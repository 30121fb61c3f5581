# Measurement probe for docs/CALIBRATION.md: run with EvoGym 2.0's Python (see ../../../shared/calibration/README.md).
import numpy as np, sys, os
from evogym import EvoWorld, EvoSim, utils
os.chdir(os.environ.get('AUTHORS', 'authors'))  # the authors' checkout: their worlds/*.json
bt = sys.argv[1]
body = np.array([[int(c) for c in r] for r in bt.split('/')])
rng = np.random.default_rng(12345)
world = EvoWorld.from_json('worlds/simple_environment.json')
X0, Y0 = 100, 1
world.add_from_array(name='robot', structure=body, x=X0, y=Y0, connections=utils.get_full_connectivity(body))
sim = EvoSim(world)
n = len(sim.get_actuator_indices('robot'))
p0 = sim.object_pos_at_time(0, 'robot')
def idx(x, y):
    d = (p0[0]-x)**2 + (p0[1]-y)**2
    return int(np.argmin(d))
H = body.shape[0]
vox = []
for r in range(5):
    for c in range(5):
        if body[r, c]:
            # row r from top; EvoGym y up: bottom of the 5x5 array at Y0
            yb = Y0 + (H - 1 - r); xl = X0 + c
            vox.append((body[r,c], [idx(xl, yb+1), idx(xl+1, yb+1), idx(xl+1, yb), idx(xl, yb)]))
def area(p, q):
    x = p[0][q]; y = p[1][q]
    return 0.5*abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
ph = rng.uniform(0, 2*np.pi, n)
sim.reset()
amin = {}; amax = {}
for t in range(500):
    if t % 5 == 0: sim.set_action('robot', 1.1 + 0.5*np.sin(2*np.pi*t/25 + ph))
    sim.step()
    p = sim.object_pos_at_time(sim.get_time(), 'robot')
    for k, (typ, q) in enumerate(vox):
        a = area(p, q); amin[k] = min(amin.get(k, 9), a); amax[k] = max(amax.get(k, 0), a)
for k, (typ, q) in enumerate(vox):
    print(f"type {typ} area range {amin[k]:.3f}-{amax[k]:.3f}")
