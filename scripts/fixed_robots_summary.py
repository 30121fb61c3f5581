#!/usr/bin/env python3
"""The fixed-robot analysis' figures, from lamarck's CSV or from the authors' own results.

    scripts/fixed_robots_summary.py docs/*/fixed/fixed-robots.csv
    scripts/fixed_robots_summary.py /path/to/authors/b-f-r-results.csv

Why: `lamarck fixed-robots` prints these figures for its own databases; the authors committed
the results of their fixed-robot script (20 evolved bodies x 100 random brains in EvoGym, each
evaluated at two consecutive generations, i.e. the two goals) but not how they summarise them.
This reads either file and prints, without and with the direction sensor, the same figures
for both: pairs, pairs that mirror exactly (fitness towards one goal = minus that towards the
other), the correlation of the two goals' fitness, pairs that move towards both goals (by
more than 0 and by more than one voxel length), the median of the two fitnesses' sum and the
median |fitness|. Fitness is goal-signed and in voxel lengths in both files (EvoGym's Python
API returns positions in voxels). Standard library only; the authors' file is read, not copied
(their repository has no licence).
"""
import csv
import statistics
import sys


def pairs(path):
    """(sensor, goal-one fitness, goal-two fitness) for every pair in the file."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if rows and "fitness_goal_right" in rows[0]:
        return [
            (r["sensor"] == "true", float(r["fitness_goal_right"]), float(r["fitness_goal_left"]))
            for r in rows
        ]
    if rows and "value1" in rows[0]:
        # The authors' environment names: "bidirectional" has no sensor, "bidirectional2" has it.
        known = {"bidirectional": False, "bidirectional2": True}
        unknown = {r["environment"] for r in rows} - set(known)
        if unknown:
            sys.exit(f"{path}: unknown environment(s) {sorted(unknown)}; expected {sorted(known)}")
        return [(known[r["environment"]], float(r["value1"]), float(r["value2"])) for r in rows]
    sys.exit(f"{path}: neither lamarck's fixed-robots.csv (fitness_goal_right, fitness_goal_left, "
             "sensor) nor the authors' results (environment, value1, value2)")


def summary(values):
    a = [x for x, _ in values]
    b = [y for _, y in values]
    mirror = sum(x == -y for x, y in values)
    # A constant column (a body that never moves) has no correlation.
    corr = statistics.correlation(a, b) if len(set(a)) > 1 and len(set(b)) > 1 else float("nan")
    both = sum(x > 0 and y > 0 for x, y in values)
    both1 = sum(x > 1 and y > 1 for x, y in values)
    med_sum = statistics.median(x + y for x, y in values)
    med_abs = statistics.median(abs(x) for x in a + b)
    return (f"pairs {len(values):5}  mirror {mirror:5}  corr {corr:+.2f}  both>0 {both:4} "
            f"({100 * both / len(values):4.1f} %)  both>1 {both1:4} ({100 * both1 / len(values):4.1f} %)  "
            f"median sum {med_sum:+.3f}  median |fitness| {med_abs:.2f}")


def main(paths):
    if not paths:
        sys.exit("usage: scripts/fixed_robots_summary.py FIXED-ROBOTS.csv... (lamarck's, or the "
                 "authors' b-f-r-results.csv)")
    for path in paths:
        values = pairs(path)
        for sensor in (False, True):
            these = [(x, y) for s, x, y in values if s == sensor]
            if these:
                print(f"{path}  {'sensor   ' if sensor else 'no sensor'}  {summary(these)}")


if __name__ == "__main__":
    main(sys.argv[1:])
