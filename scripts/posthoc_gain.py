#!/usr/bin/env python3
"""Post-hoc check of the 20-run BO follow-up (docs/REPLICATION.md), not part of lamarck.

For each replication-bo20/*.db: the generation-0 medians of the two conditions, the exact
Mann-Whitney p of the last-3-generation means (an independent check of `lamarck compare`),
and of each run's gain from generation 0 to generations 7-9. Needs scipy.
"""
import sqlite3,glob
from scipy.stats import mannwhitneyu
for db in sorted(glob.glob('replication-bo20/*.db')):
    c=sqlite3.connect(db)
    rows=c.execute("""select r.condition, r.repetition, b.generation, avg(b.fitness) from robots b join runs r on r.id=b.run_id group by r.id, b.generation""").fetchall()
    d={}
    for cond,rep,g,f in rows:
        d.setdefault(cond,{}).setdefault(rep,{})[g]=f
    conds=sorted(d)
    g0={k:[d[k][r][0] for r in sorted(d[k])] for k in conds}
    last={k:[sum(d[k][r][g] for g in (7,8,9))/3 for r in sorted(d[k])] for k in conds}
    gain={k:[l-z for l,z in zip(last[k],g0[k])] for k in conds}
    a,b=conds
    import statistics as st
    p0=mannwhitneyu(g0[a],g0[b],method='exact').pvalue
    pl=mannwhitneyu(last[a],last[b],method='exact').pvalue
    pg=mannwhitneyu(gain[a],gain[b],method='exact').pvalue
    print(f"{db.split('/')[-1][:-3]:22} gen0 {st.median(g0[a]):.2f} vs {st.median(g0[b]):.2f} p={p0:.3f} | last3 p={pl:.4f} | gain {st.median(gain[a]):.2f} vs {st.median(gain[b]):.2f} p={pg:.4f}")
