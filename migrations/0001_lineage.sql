-- lamarck lineage store, schema version 1.
-- Documented in docs/schema.md. Timestamps are the only non-deterministic values (runs.created_at).
-- Genomes are BLOBs of little-endian IEEE-754 f64, 8 bytes per gene: length(genome) / 8 = P.

CREATE TABLE runs (
    id             INTEGER PRIMARY KEY,
    scenario_name  TEXT    NOT NULL,
    -- hex digest of the scenario's canonical text (computed by the caller)
    scenario_hash  TEXT    NOT NULL,
    scenario_text  TEXT    NOT NULL,
    -- e.g. 'bo-lamarckian-rugged-c10'
    condition      TEXT    NOT NULL,
    condition_json TEXT    NOT NULL,
    repetition     INTEGER NOT NULL CHECK (repetition >= 0),
    -- the run's u64 seed, stored as the i64 with the same bit pattern
    seed           INTEGER NOT NULL,
    status         TEXT    NOT NULL DEFAULT 'running'
                           CHECK (status IN ('running', 'finished', 'interrupted')),
    -- planned number of generations
    generations    INTEGER NOT NULL CHECK (generations >= 0),
    created_at     TEXT    NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
    UNIQUE (scenario_hash, condition, repetition)
);

CREATE INDEX runs_by_condition ON runs (condition, repetition);

CREATE TABLE generations (
    run_id              INTEGER NOT NULL REFERENCES runs (id),
    generation          INTEGER NOT NULL CHECK (generation >= 0),
    -- the generation's terrain as JSON (rugged profile steps, or flat)
    environment_json    TEXT    NOT NULL,
    goal                TEXT    NOT NULL CHECK (goal IN ('right', 'left')),
    sensor              INTEGER NOT NULL CHECK (sensor IN (0, 1)),
    -- NULL until the generation has finished
    mean_fitness        REAL,
    best_fitness        REAL,
    mean_before_fitness REAL,
    PRIMARY KEY (run_id, generation)
) WITHOUT ROWID;

CREATE TABLE robots (
    id             INTEGER PRIMARY KEY,
    run_id         INTEGER NOT NULL,
    generation     INTEGER NOT NULL,
    slot           INTEGER NOT NULL CHECK (slot >= 0),
    -- NULL exactly in generation 0; otherwise a robot of the same run, one generation earlier
    parent_id      INTEGER REFERENCES robots (id),
    -- 5 rows of 5 cell codes joined by '/', row 0 at the top
    body           TEXT    NOT NULL CHECK (body GLOB
        '[0-4][0-4][0-4][0-4][0-4]/[0-4][0-4][0-4][0-4][0-4]/[0-4][0-4][0-4][0-4][0-4]/[0-4][0-4][0-4][0-4][0-4]/[0-4][0-4][0-4][0-4][0-4]'),
    -- the robot's own genome (generation 0 random genome or Darwinian genotype);
    -- NULL for Lamarckian offspring, whose starting points are their inherited trials
    genome         BLOB    CHECK (genome IS NULL OR (length(genome) > 0 AND length(genome) % 8 = 0)),
    -- the best trial's fitness
    fitness        REAL    NOT NULL,
    -- before-learning fitness (SPEC 5): best inherited trial, trial 0, or first episode
    before_fitness REAL,
    -- the robot's derived u64 seed, as the i64 with the same bit pattern
    seed           INTEGER NOT NULL,
    UNIQUE (run_id, generation, slot),
    FOREIGN KEY (run_id, generation) REFERENCES generations (run_id, generation),
    CHECK ((parent_id IS NULL) = (generation = 0))
);

CREATE INDEX robots_by_parent ON robots (parent_id);
CREATE INDEX robots_by_run_fitness ON robots (run_id, fitness);

-- A parent must live in the same run, one generation earlier.
CREATE TRIGGER robots_parent_is_previous_generation
BEFORE INSERT ON robots
WHEN NEW.parent_id IS NOT NULL AND NOT EXISTS (
    SELECT 1 FROM robots p
    WHERE p.id = NEW.parent_id AND p.run_id = NEW.run_id AND p.generation = NEW.generation - 1)
BEGIN
    SELECT RAISE(ABORT, 'robot parent must be a robot of the same run, one generation earlier');
END;

CREATE TABLE trials (
    id              INTEGER PRIMARY KEY,
    robot_id        INTEGER NOT NULL REFERENCES robots (id),
    -- 0-based index within the robot's lifetime
    idx             INTEGER NOT NULL CHECK (idx >= 0),
    kind            TEXT    NOT NULL
                            CHECK (kind IN ('initial', 'inherited', 'suggested', 'episode')),
    -- the parent's trial whose genome this trial copies (required for 'inherited')
    source_trial_id INTEGER REFERENCES trials (id),
    genome          BLOB    NOT NULL CHECK (length(genome) > 0 AND length(genome) % 8 = 0),
    fitness         REAL    NOT NULL,
    UNIQUE (robot_id, idx),
    CHECK (kind <> 'inherited' OR source_trial_id IS NOT NULL)
);

CREATE INDEX trials_by_source ON trials (source_trial_id);

-- A copied trial must come from the robot's parent.
CREATE TRIGGER trials_source_is_parent_trial
BEFORE INSERT ON trials
WHEN NEW.source_trial_id IS NOT NULL AND NOT EXISTS (
    SELECT 1 FROM trials s JOIN robots r ON r.id = NEW.robot_id
    WHERE s.id = NEW.source_trial_id AND s.robot_id = r.parent_id)
BEGIN
    SELECT RAISE(ABORT, 'source_trial_id must name a trial of the robot''s parent');
END;
