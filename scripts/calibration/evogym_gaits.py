# Measurement probe for docs/CALIBRATION.md: run with EvoGym 2.0's Python (see ../../../shared/calibration/README.md).
import numpy as np, sys, os
from evogym import EvoWorld, EvoSim, utils
os.chdir(os.environ.get('AUTHORS', 'authors'))  # the authors' checkout: their worlds/*.json
body = np.array([[int(c) for c in r] for r in sys.argv[1].split('/')])
period = float(sys.argv[2]) if len(sys.argv) > 2 else 25.0
amp = float(sys.argv[3]) if len(sys.argv) > 3 else 0.5
rng = np.random.default_rng(12345)
world = EvoWorld.from_json('worlds/simple_environment.json')
world.add_from_array(name='robot', structure=body, x=100, y=1, connections=utils.get_full_connectivity(body))
sim = EvoSim(world)
n = len(sim.get_actuator_indices('robot'))
all = []
for trial in range(int(sys.argv[4]) if len(sys.argv) > 4 else 40):
    ph = rng.uniform(0, 2*np.pi, n)
    sim.reset()
    x0 = sim.object_pos_at_time(sim.get_time(), 'robot')[0].mean()
    for t in range(500):
        if t % 5 == 0:
            sim.set_action('robot', 1.1 + amp*np.sin(2*np.pi*t/period + ph))
        sim.step()
    all.append(abs(sim.object_pos_at_time(sim.get_time(), 'robot')[0].mean() - x0))
all = np.sort(all)
print(f"evogym |disp| median {np.median(all):.3f} p90 {np.quantile(all, .9):.3f} max {all[-1]:.3f}")
