"""Steps per second of lamarck's gymnasium walker from Python, against EvoGym 2.0's
`Walker-v0` with the same body, in one run; and evaluate_many's speed-up on 2 threads.

    python python/bench/walker_vs_evogym.py --evogym-python /path/to/py310-venv/bin/python

lamarck is imported in this interpreter (3.11 with `pip install ./python`); the EvoGym loop
runs in a second interpreter that has evogym 2.0.0 (it is on the package index for Python
3.10: `python3.10 -m venv evogym-venv && evogym-venv/bin/pip install evogym==2.0.0
"setuptools<81"`, since EvoGym 2.0 imports pkg_resources), kept alive for the whole run.
The two loops take turns, round by round (EvoGym, lamarck, EvoGym, ...), both pinned to the
same single CPU, so a change in the machine's load hits both; the ratio is taken round by
round and its median printed.

The loop is what a researcher writes: `obs, r, terminated, truncated, info = env.step(a)`
with a random action per step, `reset()` when an episode ends, through `gymnasium.make`'s
wrappers in both. One EvoGym step is one of its 500-step episode's steps; lamarck acts at
every simulation step with control_every=1, the same unit (1/500 of an episode), which is
the comparison's headline. lamarck's default environment (control_every=5, as the paper)
holds each action for 5 simulation steps: its environment steps are 5 simulated steps
each, reported separately.

No timing is asserted anywhere: this prints figures, docs/python.md quotes them.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

BODY = "00000/00000/03330/01010/01010"

# The EvoGym side: a worker reading "steps N" lines and answering with the seconds taken.
EVOGYM_WORKER = r"""
import json, os, sys, time
import numpy as np
import gymnasium as gym
import evogym.envs  # registers Walker-v0
cpu = int(sys.argv[1])
if cpu >= 0:
    os.sched_setaffinity(0, {cpu})
body = np.array([[int(c) for c in row] for row in sys.argv[2].split("/")])
env = gym.make("Walker-v0", body=body)
env.reset(seed=0)
rng = np.random.default_rng(0)
n_act = env.action_space.shape[0]
import evogym
print(json.dumps({"ready": True, "actuators": n_act, "evogym": getattr(evogym, "__version__", "2.0.0"),
                  "python": sys.version.split()[0]}), flush=True)
for line in sys.stdin:
    n = int(line.split()[1])
    actions = rng.uniform(0.6, 1.6, (n, n_act))
    t = time.perf_counter()
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            env.reset()
    print(json.dumps({"seconds": time.perf_counter() - t}), flush=True)
"""


def lamarck_loop(env, steps: int, rng) -> float:
    import numpy as np

    actions = rng.uniform(0.0, 1.0, (steps, env.action_space.shape[0])).astype(np.float32)
    t = time.perf_counter()
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            env.reset()
    return time.perf_counter() - t


def read_json(worker) -> dict:
    """The worker's next JSON line (EvoGym prints a banner of its own on stdout)."""
    while True:
        line = worker.stdout.readline()
        if not line:
            raise SystemExit(f"the EvoGym worker stopped (exit {worker.wait()}): is evogym 2.0 installed there?")
        if line.startswith("{"):
            return json.loads(line)


def median_ratio(a: list[float], b: list[float]) -> float:
    return statistics.median(x / y for x, y in zip(a, b))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--evogym-python", default=os.environ.get("EVOGYM_PYTHON"),
                   help="a Python with evogym 2.0.0 (default $EVOGYM_PYTHON); without it only lamarck is timed")
    p.add_argument("--rounds", type=int, default=5, help="rounds of each loop (default 5)")
    p.add_argument("--evogym-steps", type=int, default=1500, help="EvoGym steps per round")
    p.add_argument("--lamarck-steps", type=int, default=30000, help="lamarck steps per round")
    p.add_argument("--cpu", type=int, default=None,
                   help="the CPU both loops are pinned to (default: the first this process may use; -1: no pinning)")
    p.add_argument("--genomes", type=int, default=48, help="genomes per evaluate_many round")
    args = p.parse_args()

    import gymnasium as gym
    import numpy as np

    import lamarck

    cpu = args.cpu if args.cpu is not None else min(os.sched_getaffinity(0))
    all_cpus = os.sched_getaffinity(0)
    print(f"lamarck {lamarck.__version__} (world version {lamarck.WORLD_VERSION}), Python "
          f"{sys.version.split()[0]}, gymnasium {gym.__version__}; body {BODY}; "
          f"{'pinned to CPU ' + str(cpu) if cpu >= 0 else 'not pinned'}; {args.rounds} rounds")

    worker = None
    if args.evogym_python:
        worker = subprocess.Popen([args.evogym_python, "-c", EVOGYM_WORKER, str(cpu), BODY],
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        hello = read_json(worker)
        print(f"EvoGym {hello['evogym']} Walker-v0 in Python {hello['python']} "
              f"({hello['actuators']} actuators)")
    else:
        print("EvoGym: not timed (give --evogym-python)")

    if cpu >= 0:
        os.sched_setaffinity(0, {cpu})
    rng = np.random.default_rng(0)
    every_step = gym.make("lamarck/Walker-v0", body=BODY, control_every=1)
    default = gym.make("lamarck/Walker-v0", body=BODY)
    every_step.reset(seed=0)
    default.reset(seed=0)
    lamarck_loop(every_step, 2000, rng)  # warm-up
    lamarck_loop(default, 500, rng)

    evo, lam1, lam5 = [], [], []
    for _ in range(args.rounds):
        if worker:
            worker.stdin.write(f"steps {args.evogym_steps}\n")
            worker.stdin.flush()
            evo.append(args.evogym_steps / read_json(worker)["seconds"])
        lam1.append(args.lamarck_steps / lamarck_loop(every_step, args.lamarck_steps, rng))
        lam5.append(args.lamarck_steps / 5 / lamarck_loop(default, args.lamarck_steps // 5, rng))
    if worker:
        worker.stdin.close()
        worker.wait()

    def fmt(xs: list[float]) -> str:
        return f"{statistics.median(xs):>10,.0f} /s (min {min(xs):,.0f}, max {max(xs):,.0f})"

    print()
    print("env.step per second from Python, one core:")
    if evo:
        print(f"  EvoGym Walker-v0                          {fmt(evo)}")
    print(f"  lamarck/Walker-v0, control_every=1        {fmt(lam1)}")
    print(f"  lamarck/Walker-v0, control_every=5        {fmt(lam5)}"
          f"  = {statistics.median(lam5) * 5:,.0f} simulated steps/s")
    if evo:
        print()
        print(f"ratio lamarck (control_every=1) / EvoGym, per step:       "
              f"{median_ratio(lam1, evo):.1f}x (median of {args.rounds} rounds)")
        print(f"ratio lamarck (control_every=5) / EvoGym, per simulated step: "
              f"{median_ratio([x * 5 for x in lam5], evo):.1f}x")

    # evaluate_many: the same genomes on 1 and on 2 threads, in turns.
    if cpu >= 0:
        os.sched_setaffinity(0, all_cpus)
    genomes = np.random.default_rng(1).uniform(-1, 1, (args.genomes, lamarck.genome_size()))
    lamarck.evaluate_many(BODY, genomes[:4], threads=2)
    one, two = [], []
    for _ in range(args.rounds):
        t = time.perf_counter()
        a = lamarck.evaluate_many(BODY, genomes, threads=1)
        one.append(time.perf_counter() - t)
        t = time.perf_counter()
        b = lamarck.evaluate_many(BODY, genomes, threads=2)
        two.append(time.perf_counter() - t)
        assert (a == b).all()
    print()
    print(f"evaluate_many, {args.genomes} episodes of 500 steps ({len(all_cpus)} CPUs allowed):")
    print(f"  1 thread   {statistics.median(one) * 1e3:8.1f} ms  "
          f"({args.genomes / statistics.median(one):,.0f} episodes/s)")
    print(f"  2 threads  {statistics.median(two) * 1e3:8.1f} ms  "
          f"({args.genomes / statistics.median(two):,.0f} episodes/s)")
    print(f"  speed-up on 2 threads: {median_ratio(one, two):.2f}x (median of {args.rounds} rounds)")

    # The vector environment: robot-steps per second on 1 and 2 threads, in turns.
    n, calls = 16, max(args.lamarck_steps // 16 // 5, 20)
    vecs = {t: lamarck.WalkerVecEnv(n, body=BODY, threads=t) for t in (1, 2)}
    for v in vecs.values():
        v.reset(seed=0)
    rates: dict[int, list[float]] = {1: [], 2: []}
    actions = rng.uniform(0, 1, (calls, n, vecs[1].single_action_space.shape[0])).astype(np.float32)
    for _ in range(args.rounds):
        for t, v in vecs.items():
            start = time.perf_counter()
            for a in actions:
                v.step(a)
            rates[t].append(calls * n / (time.perf_counter() - start))
    print()
    print(f"WalkerVecEnv, {n} robots, control_every=5 (robot-steps per second):")
    for t in (1, 2):
        print(f"  {t} thread{'s' if t > 1 else ' '}  {fmt(rates[t])}")
    print(f"  speed-up on 2 threads: {median_ratio(rates[2], rates[1]):.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
