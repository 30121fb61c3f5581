"""Evolve a controller for one body with a simple evolution strategy, then plot its walk.

    python python/examples/search_walker.py [--iterations 30] [--terrain rugged] [--out walk.png]

A (mu/mu, lambda) evolution strategy over the brain's genome (321 numbers in [-1, 1]): each
iteration samples `lambda` genomes around the mean, scores them all at once with
lamarck.evaluate_many (Rust threads, GIL released), and moves the mean to the average of the
best `mu`, shrinking the step size slowly. The best genome's episode is then recorded with
lamarck.rollout and drawn with matplotlib if it is installed (`pip install matplotlib`):
each corner mass's path, the body at the start and at the end, and the ground.
"""

from __future__ import annotations

import argparse

import numpy as np

import lamarck


def search(body: str, terrain: str, iterations: int, population: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    p = lamarck.genome_size()
    mean = rng.uniform(-1, 1, p)
    sigma = 0.3
    mu = population // 4
    best, best_fitness = mean, -np.inf
    for it in range(iterations):
        genomes = np.clip(mean + sigma * rng.standard_normal((population, p)), -1, 1)
        fitness = lamarck.evaluate_many(body, genomes, terrain=terrain, seed=seed)
        order = np.argsort(fitness)[::-1]
        if fitness[order[0]] > best_fitness:
            best, best_fitness = genomes[order[0]], fitness[order[0]]
        mean = genomes[order[:mu]].mean(axis=0)
        sigma *= 0.97
        print(f"iteration {it:3d}  best {fitness[order[0]]:7.3f}  mean {fitness.mean():7.3f}  "
              f"best so far {best_fitness:7.3f} voxels")
    return best


def plot(body: str, genome: np.ndarray, terrain: str, seed: int, out: str) -> None:
    r = lamarck.rollout(body, genome, terrain=terrain, seed=seed)
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print(f"matplotlib is not installed: no plot (fitness {r.fitness:.3f} voxels; "
              f"r.corners has the {r.corners.shape[1]} corners' paths). pip install matplotlib")
        return
    v = lamarck.VOXEL
    fig, ax = plt.subplots(figsize=(10, 3.5))
    xs, ys = r.corners[:, :, 0] / v, r.corners[:, :, 1] / v
    ax.plot(xs, ys, lw=0.5, color="tab:blue", alpha=0.4)
    for t, colour in ((0, "tab:gray"), (r.steps_run, "tab:red")):
        ax.scatter(xs[t], ys[t], s=8, color=colour, zorder=3)
    ground = lamarck.WalkerEnv(body=body, terrain=terrain, seed=seed)
    heights, x0 = ground.terrain_columns()
    ax.step(np.arange(len(heights) + 1) + x0, np.r_[heights, heights[-1]], where="post", color="k", lw=1)
    lo, hi = np.nanmin(xs) - 2, np.nanmax(xs) + 2
    ax.set_xlim(lo, hi)
    ax.set_ylim(min(0, np.nanmin(ys)) - 0.5, np.nanmax(ys) + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (voxels)")
    ax.set_ylabel("y (voxels)")
    ax.set_title(f"{body} on {terrain} ground: {r.fitness:.2f} voxels in {r.steps_run} steps")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--body", default="00000/00000/03330/01010/01010")
    p.add_argument("--terrain", default="flat", choices=["flat", "rugged"])
    p.add_argument("--iterations", type=int, default=30)
    p.add_argument("--population", type=int, default=32)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", default="walk.png")
    a = p.parse_args()
    best = search(a.body, a.terrain, a.iterations, a.population, a.seed)
    plot(a.body, best, a.terrain, a.seed, a.out)


if __name__ == "__main__":
    main()
