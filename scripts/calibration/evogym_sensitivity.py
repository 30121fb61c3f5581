# Measurement probe for docs/CALIBRATION.md: run with EvoGym 2.0's Python (see ../../../shared/calibration/README.md).
import numpy as np, sys, os
from evogym import EvoWorld, EvoSim, utils
os.chdir(os.environ.get('AUTHORS', 'authors'))  # the authors' checkout: their worlds/*.json
body = np.array([[int(c) for c in r] for r in sys.argv[1].split('/')])
rng = np.random.default_rng(7)
world = EvoWorld.from_json('worlds/simple_environment.json')
world.add_from_array(name='robot', structure=body, x=100, y=1, connections=utils.get_full_connectivity(body))
sim = EvoSim(world); n = len(sim.get_actuator_indices('robot'))
def run(ph):
    sim.reset(); x0 = sim.object_pos_at_time(sim.get_time(), 'robot')[0].mean()
    for t in range(500):
        if t % 5 == 0: sim.set_action('robot', 1.1 + 0.5*np.sin(2*np.pi*t/25 + ph))
        sim.step()
    return sim.object_pos_at_time(sim.get_time(), 'robot')[0].mean() - x0
for d in [1e-5, 1e-3, 1e-1]:
    rel=[]; sds=[]; f0s=[]
    for _ in range(5):
        ph = rng.uniform(0, 2*np.pi, n); f0 = run(ph)
        fs = [run(ph + d*rng.uniform(-1,1,n)) for _ in range(6)]
        sd = np.std(fs, ddof=1); rel.append(sd/max(abs(f0),0.1)); sds.append(sd); f0s.append(abs(f0))
    print(f"evogym δ={d:e}: median sd {np.median(sds):.4f}, median |d| {np.median(f0s):.3f}, median sd/|d| {np.median(rel):.4f}", flush=True)
