#!/usr/bin/env python3
"""The Darwinian - Lamarckian difference of the per-generation medians in a report.csv, and
the first generation from which it stays positive (experiment 7's declared descriptive
"crossover", docs/REPLICATION.md).

    scripts/crossover.py docs/replication4-crossover/report.csv [ENVIRONMENT ...]

Per environment (all in the file unless named) and learner: every generation's median of the
runs' population mean fitness (`median`, unsmoothed) for the Darwinian and the Lamarckian
condition (`<learner>-darwinian-...` and `<learner>-lamarckian-...`), their difference D - L,
and the first generation g such that D - L > 0 at g and at every later generation ("never" if
the last is not positive). Also the same over even and over odd generations alone, since the
goal alternates and experiment 2 showed the gap depends on the goal's parity. Standard library
only: it reads committed text, no database. Exit 1 when no pair could be compared.
"""
import csv
import sys

COLUMNS = ("environment", "condition", "series", "generation", "runs", "median")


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


def read(path, wanted):
    """{environment: {condition: {generation: (median, runs)}}} of the fitness series."""
    series = {}
    with open(path, newline="") as f:
        rows = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (rows.fieldnames or [])]
        if missing:
            sys.exit(f"{path}: no column {', '.join(missing)}; a report.csv has {', '.join(COLUMNS)}, ...")
        for line, row in enumerate(rows, start=2):
            if row["series"] != "fitness" or (wanted and row["environment"] not in wanted):
                continue
            try:
                g, median, runs = int(row["generation"]), float(row["median"]), int(row["runs"])
            except ValueError:
                sys.exit(f"{path}:{line}: generation {row['generation']!r}, median {row['median']!r} "
                         f"or runs {row['runs']!r} is not a number")
            series.setdefault(row["environment"], {}).setdefault(row["condition"], {})[g] = (median, runs)
    return series


def main(path, wanted):
    series = read(path, wanted)
    for env in sorted(wanted - set(series)):
        print(f"{path}: no fitness rows for environment {env!r}", file=sys.stderr)
    printed = 0
    for env, conds in sorted(series.items()):
        for learner in sorted({c.split("-")[0] for c in conds}):
            dar = [c for c in conds if c.startswith(f"{learner}-darwinian")]
            lam = [c for c in conds if c.startswith(f"{learner}-lamarckian")]
            if len(dar) != 1 or len(lam) != 1:
                print(f"{env}, {learner}: not one Darwinian and one Lamarckian condition "
                      f"({', '.join(sorted(dar + lam)) or 'none'}); skipped", file=sys.stderr)
                continue
            d, l = conds[dar[0]], conds[lam[0]]
            gens = sorted(set(d) & set(l))
            if set(d) != set(l):
                print(f"{env}: generations {sorted(set(d) ^ set(l))} are in only one condition; "
                      "left out", file=sys.stderr)
            if not gens:
                print(f"{env}, {learner}: no generation in both conditions; skipped", file=sys.stderr)
                continue
            diffs = [(g, d[g][0] - l[g][0]) for g in gens]
            print(f"== {env}: {dar[0]} - {lam[0]}, generations {gens[0]}-{gens[-1]}")
            print("generation  darwinian  lamarckian     D - L   runs D/L")
            for g, x in diffs:
                print(f"{g:>10}  {d[g][0]:>9.3f}  {l[g][0]:>10.3f}  {x:>+8.3f}   {d[g][1]}/{l[g][1]}")
            for name, parity in (("all", None), ("even", 0), ("odd", 1)):
                sel = [(g, x) for g, x in diffs if parity is None or g % 2 == parity]
                g = first_positive_tail(sel)
                print(f"D - L stays > 0 from generation ({name} generations): {'never' if g is None else g}")
            printed += 1
    if printed == 0:
        sys.exit(f"{path}: no Darwinian-Lamarckian pair to compare")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1], set(sys.argv[2:]))
