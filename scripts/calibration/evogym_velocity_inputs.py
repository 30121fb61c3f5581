# Measurement probe for docs/CALIBRATION.md: run with EvoGym 2.0's Python (see ../../../shared/calibration/README.md).
# Distribution of the authors' velocity inputs (tanh(mean corner v / 10), their RunningNorm(0,100,'tanh'))
# during open-loop sinusoid gaits on a body in EvoGym, and the share of near-saturated ones.
import numpy as np, sys, os
from evogym import EvoWorld, EvoSim, utils
os.chdir(os.environ.get('AUTHORS', 'authors'))  # the authors' checkout: their worlds/*.json
body = np.array([[int(c) for c in r] for r in sys.argv[1].split('/')])
rng = np.random.default_rng(5)
world = EvoWorld.from_json('worlds/simple_environment.json')
world.add_from_array(name='robot', structure=body, x=100, y=1, connections=utils.get_full_connectivity(body))
sim = EvoSim(world); n = len(sim.get_actuator_indices('robot'))
p0 = sim.object_pos_at_time(0, 'robot')
vals = []
for trial in range(10):
    ph = rng.uniform(0, 2*np.pi, n); sim.reset()
    for t in range(500):
        if t % 5 == 0:
            sim.set_action('robot', 1.1 + 0.5*np.sin(2*np.pi*t/25 + ph))
            v = sim.object_vel_at_time(sim.get_time(), 'robot')
            # per-corner velocity, as a proxy of the per-voxel 4-corner mean
            vals.extend(np.tanh(np.abs(v.ravel())/10.0))
        sim.step()
vals = np.array(vals)
print(f"evogym |vel input| median {np.median(vals):.3f} mean {vals.mean():.3f} p90 {np.quantile(vals,.9):.3f} share>0.9 {np.mean(vals>0.9):.3f}")
