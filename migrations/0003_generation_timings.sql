-- lamarck lineage store, schema version 3: how long each generation took, for `lamarck status`.
-- Documented in docs/schema.md ("Generation timings").
--
-- Wall-clock time is the one thing a run records that the scenario and seed do not determine,
-- so it lives in a table of its own: the results (runs, generations, robots, trials) stay
-- identical on any machine and thread count, and identity dumps (`Store::dump`,
-- scripts/identity/check.sh) leave this table out. A database without it (schema 1 or 2) reads
-- as before; `status` then shows no pace for its runs.

CREATE TABLE generation_timings (
    run_id      INTEGER NOT NULL,
    generation  INTEGER NOT NULL CHECK (generation >= 0),
    -- when the generation's statistics were stored (UTC)
    finished_at TEXT    NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    -- wall seconds from the generation's start (or, after a resume, from the resume) to its end
    seconds     REAL    NOT NULL CHECK (seconds >= 0),
    -- robots computed in those seconds: the population, or fewer when resumed mid-generation
    robots      INTEGER NOT NULL CHECK (robots >= 0),
    -- the generation's population (a partly timed generation scales to a whole one)
    population  INTEGER NOT NULL CHECK (population >= 0),
    PRIMARY KEY (run_id, generation),
    FOREIGN KEY (run_id, generation) REFERENCES generations (run_id, generation)
) WITHOUT ROWID;
