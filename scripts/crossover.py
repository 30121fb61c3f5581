#!/usr/bin/env python3
"""The Darwinian - Lamarckian difference of the per-generation medians in a report.csv, and
the first generation from which it stays positive (experiment 7's declared descriptive
"crossover", docs/REPLICATION.md).

    scripts/crossover.py docs/replication4-crossover/report.csv [ENVIRONMENT ...]

Per environment (all in the file unless named): every generation's median of the runs'
population mean fitness (`median`, unsmoothed) for the Darwinian and the Lamarckian condition
of one learner, their difference D - L, and the first generation g such that D - L > 0 at g and
at every later generation ("never" if the last is not positive). Also the same over even and
over odd generations alone, since the goal alternates and experiment 2 showed the gap depends
on the goal's parity. Standard library only: it reads committed text, no database.
"""
import csv
import sys


def first_positive_tail(diffs):
    """The first generation from which every difference is positive, or None."""
    first = None
    for g, d in diffs:
        if d > 0:
            if first is None:
                first = g
        else:
            first = None
    return first


def main(path, wanted):
    series = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row["series"] != "fitness":
                continue
            env, cond = row["environment"], row["condition"]
            if wanted and env not in wanted:
                continue
            series.setdefault(env, {}).setdefault(cond, {})[int(row["generation"])] = float(
                row["median"]
            )
    if not series:
        sys.exit(f"{path}: no fitness rows" + (f" for {', '.join(wanted)}" if wanted else ""))
    for env, conds in sorted(series.items()):
        learners = sorted({c.split("-")[0] for c in conds})
        for learner in learners:
            dar = [c for c in conds if c.startswith(f"{learner}-darwinian")]
            lam = [c for c in conds if c.startswith(f"{learner}-lamarckian")]
            if len(dar) != 1 or len(lam) != 1:
                continue
            d, l = conds[dar[0]], conds[lam[0]]
            gens = sorted(set(d) & set(l))
            diffs = [(g, d[g] - l[g]) for g in gens]
            print(f"== {env}: {dar[0]} - {lam[0]}")
            print("generation  darwinian  lamarckian     D - L")
            for g, x in diffs:
                print(f"{g:>10}  {d[g]:>9.3f}  {l[g]:>10.3f}  {x:>+8.3f}")
            for name, parity in (("all", None), ("even", 0), ("odd", 1)):
                sel = [(g, x) for g, x in diffs if parity is None or g % 2 == parity]
                g = first_positive_tail(sel)
                print(f"D - L stays > 0 from generation ({name} generations): {'never' if g is None else g}")

if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1], set(sys.argv[2:]))
