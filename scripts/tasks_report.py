#!/usr/bin/env python3
"""The per-generation medians and quartiles of a task set's runs, from its committed per-task
curves, before (or without) the merge of its task databases.

    scripts/tasks_report.py docs/replication4-crossover > /tmp/report-from-tasks.csv
    scripts/tasks_report.py docs/replication5-rl-paper --check docs/replication5-rl-paper/report.csv

Every task of a set run by scripts/replicate-tasks.sh commits `tasks/<file>-taskNN/report.csv`,
the report of its one run: with `runs` = 1 its `median` is that run's value of the series in
that generation (the population's mean fitness, for `fitness`). `lamarck report` over the
merged databases gives, per generation, the median and the 25th and 75th percentiles of those
run values (numpy's linear interpolation, src/report/stats.rs). This script computes the same
unsmoothed columns from the task curves, so that scripts/crossover.py can read a set whose lost
task databases have not been run again yet. The smoothed columns need the report's own window
and are left out.

With --check REPORT it reads a merged report.csv instead of printing, and exits 1 unless every
unsmoothed cell of it agrees with the task curves' (to 1e-9 relative: the CSVs hold shortest
round-trip decimals, and the median of two values is computed in a different order).
Standard library only; it reads committed text, no database.
"""
import csv
import glob
import math
import os
import sys

KEY = ("environment", "condition", "series", "generation")
OUT = KEY + ("runs", "median", "q25", "q75")


def percentile(sorted_values, p):
    """numpy's default (linear) percentile of sorted values, p in [0, 100]."""
    if len(sorted_values) == 1:
        return sorted_values[0]
    rank = p / 100 * (len(sorted_values) - 1)
    lo = math.floor(rank)
    hi = min(lo + 1, len(sorted_values) - 1)
    return sorted_values[lo] + (sorted_values[hi] - sorted_values[lo]) * (rank - lo)


def read_tasks(set_dir):
    """{key: [run values]} over every task's report.csv, each a report of one run."""
    paths = sorted(glob.glob(os.path.join(set_dir, "tasks", "*", "report.csv")))
    if not paths:
        sys.exit(f"{set_dir}: no tasks/*/report.csv (a set run by scripts/replicate-tasks.sh has one per task)")
    values = {}
    for path in paths:
        with open(path, newline="") as f:
            rows = csv.DictReader(f)
            missing = [c for c in KEY + ("runs", "median") if c not in (rows.fieldnames or [])]
            if missing:
                sys.exit(f"{path}: no column {', '.join(missing)}")
            for line, row in enumerate(rows, start=2):
                if row["runs"] != "1":
                    sys.exit(f"{path}:{line}: runs is {row['runs']!r}; a task's report is of 1 run")
                try:
                    value = float(row["median"])
                except ValueError:
                    sys.exit(f"{path}:{line}: median {row['median']!r} is not a number")
                key = tuple(row[c] for c in KEY)
                values.setdefault(key, []).append(value)
    return values, len(paths)


def summarise(values):
    """{key: (runs, median, q25, q75)}."""
    out = {}
    for key, v in values.items():
        s = sorted(v)
        out[key] = (len(s), percentile(s, 50), percentile(s, 25), percentile(s, 75))
    return out


def order(key):
    env, cond, series, gen = key
    return (env, cond, series, int(gen))


def check(summary, report):
    """Number of mismatching cells between the task curves' summary and a merged report.csv."""
    bad = 0
    seen = set()
    with open(report, newline="") as f:
        for line, row in enumerate(csv.DictReader(f), start=2):
            key = tuple(row[c] for c in KEY)
            seen.add(key)
            if key not in summary:
                print(f"{report}:{line}: {key} is in no task's curve", file=sys.stderr)
                bad += 1
                continue
            runs, *stats = summary[key]
            if int(row["runs"]) != runs:
                print(f"{report}:{line}: runs {row['runs']}, the tasks have {runs}", file=sys.stderr)
                bad += 1
            for name, mine in zip(("median", "q25", "q75"), stats):
                theirs = float(row[name])
                if not math.isclose(theirs, mine, rel_tol=1e-9, abs_tol=1e-12):
                    print(f"{report}:{line}: {name} {theirs!r}, the tasks give {mine!r}", file=sys.stderr)
                    bad += 1
    for key in sorted(set(summary) - seen, key=order):
        print(f"{report}: no row for {key}, which the tasks have", file=sys.stderr)
        bad += 1
    return bad


def main(argv):
    if len(argv) not in (2, 4) or (len(argv) == 4 and argv[2] != "--check"):
        sys.exit("usage: scripts/tasks_report.py SET_DIR [--check MERGED_REPORT_CSV]")
    values, tasks = read_tasks(argv[1])
    summary = summarise(values)
    if len(argv) == 4:
        bad = check(summary, argv[3])
        print(f"{argv[3]}: {len(summary)} rows against {tasks} task curves, {bad} mismatches")
        return 1 if bad else 0
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(OUT)
    for key in sorted(summary, key=order):
        w.writerow(key + tuple(repr(x) if isinstance(x, float) else x for x in summary[key]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
