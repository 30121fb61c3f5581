#!/usr/bin/env python3
"""Run by run, the first generation at which two lamarck databases differ.

    scripts/first_difference.py A.db B.db

Runs are matched by condition and repetition (the seed depends on those alone, so the same
scenario run twice gives the same run). For each run in both databases it prints the first
generation whose stored mean fitness, best fitness or before-learning mean differs (bit for
bit), or "same" if every generation both have finished is identical. Used by issue 12's
experiment 4 to count the runs that world version 3's divergence stop changed: a run in which
no episode diverged is identical in worlds 2 and 3. Standard library only; read-only.
"""
import sqlite3
import sys


def generations(path):
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    rows = db.execute(
        "SELECT r.condition, r.repetition, g.generation, g.mean_fitness, g.best_fitness, "
        "g.mean_before_fitness FROM runs r JOIN generations g ON g.run_id = r.id "
        "WHERE g.mean_fitness IS NOT NULL ORDER BY r.condition, r.repetition, g.generation"
    ).fetchall()
    runs = {}
    for condition, rep, gen, *values in rows:
        runs.setdefault((condition, rep), {})[gen] = tuple(values)
    return runs


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: first_difference.py A.db B.db")
    a, b = (generations(p) for p in sys.argv[1:])
    same = differ = 0
    print("condition\trepetition\tgenerations compared\tfirst differing generation\tmean fitness there (A, B)")
    for key in sorted(a.keys() & b.keys()):
        common = sorted(a[key].keys() & b[key].keys())
        first = next((g for g in common if a[key][g] != b[key][g]), None)
        if first is None:
            same += 1
            print(f"{key[0]}\t{key[1]}\t{len(common)}\tsame\t")
        else:
            differ += 1
            print(f"{key[0]}\t{key[1]}\t{len(common)}\t{first}\t{a[key][first][0]:.4f}, {b[key][first][0]:.4f}")
    only = len(a.keys() ^ b.keys())
    print(f"# {same} runs the same, {differ} differ, {only} in one database only")


if __name__ == "__main__":
    main()
