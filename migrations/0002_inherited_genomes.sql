-- lamarck lineage store, schema version 2: an inherited trial's genome is stored once.
-- Documented in docs/schema.md ("Stored genomes").
--
-- An inherited trial re-evaluates its source trial's genome on the offspring, so its genome is
-- by definition the source's; storing it again was 8 BLOBs of 2 568 bytes per Lamarckian BO
-- robot. The trials now live in `trial_rows`, where a trial whose genome is bit-for-bit the
-- genome of an earlier trial stores NULL and names that trial in `genome_of`; `trials` is a
-- view with exactly the columns and values of the old table (the genome resolved), so every
-- query written for schema 1 reads the same rows. INSTEAD OF triggers keep hand edits of
-- `trials` (INSERT, UPDATE, DELETE) working as before.
--
-- Old rows are copied as they are (every genome stored): the copy is exact and needs no
-- lookups; only trials written from now on share genomes. The freed pages of the old table
-- are reused by new rows; `VACUUM` returns them to the file system.

CREATE TABLE trial_rows (
    id              INTEGER PRIMARY KEY,
    robot_id        INTEGER NOT NULL REFERENCES robots (id),
    -- 0-based index within the robot's lifetime
    idx             INTEGER NOT NULL CHECK (idx >= 0),
    kind            TEXT    NOT NULL
                            CHECK (kind IN ('initial', 'inherited', 'suggested', 'episode')),
    -- the parent's trial whose genome this trial copies (required for 'inherited')
    source_trial_id INTEGER REFERENCES trial_rows (id),
    -- the evaluated genome; NULL when it is the stored genome of trial `genome_of`
    genome          BLOB    CHECK (genome IS NULL OR (length(genome) > 0 AND length(genome) % 8 = 0)),
    -- set exactly when genome is NULL: an inherited trial's genome holder, the first trial up
    -- its chain of sources that stores the bytes
    genome_of       INTEGER REFERENCES trial_rows (id),
    fitness         REAL    NOT NULL,
    UNIQUE (robot_id, idx),
    CHECK (kind <> 'inherited' OR source_trial_id IS NOT NULL),
    CHECK ((genome IS NULL) = (genome_of IS NOT NULL)),
    CHECK (genome_of IS NULL OR kind = 'inherited')
);

INSERT INTO trial_rows (id, robot_id, idx, kind, source_trial_id, genome, genome_of, fitness)
SELECT id, robot_id, idx, kind, source_trial_id, genome, NULL, fitness FROM trials ORDER BY id;

DROP TABLE trials;

CREATE INDEX trials_by_source ON trial_rows (source_trial_id);
-- Who shares a trial's genome: needed before that trial is edited or deleted by hand.
CREATE INDEX trial_rows_by_genome_of ON trial_rows (genome_of) WHERE genome_of IS NOT NULL;

-- A copied trial must come from the robot's parent.
CREATE TRIGGER trials_source_is_parent_trial
BEFORE INSERT ON trial_rows
WHEN NEW.source_trial_id IS NOT NULL AND NOT EXISTS (
    SELECT 1 FROM trial_rows s JOIN robots r ON r.id = NEW.robot_id
    WHERE s.id = NEW.source_trial_id AND s.robot_id = r.parent_id)
BEGIN
    SELECT RAISE(ABORT, 'source_trial_id must name a trial of the robot''s parent');
END;

-- A shared genome must be the one of an earlier trial of the same chain of sources that
-- stores it.
CREATE TRIGGER trial_rows_genome_of_holds_a_genome
BEFORE INSERT ON trial_rows
WHEN NEW.genome_of IS NOT NULL AND NOT EXISTS (
    SELECT 1 FROM trial_rows g WHERE g.id = NEW.genome_of AND g.genome IS NOT NULL
    AND g.id = (SELECT coalesce(s.genome_of, s.id) FROM trial_rows s WHERE s.id = NEW.source_trial_id))
BEGIN
    SELECT RAISE(ABORT, 'genome_of must name the trial holding the genome of the source trial');
END;

-- Every trial with its genome, as schema 1 stored it.
CREATE VIEW trials (id, robot_id, idx, kind, source_trial_id, genome, fitness) AS
SELECT t.id, t.robot_id, t.idx, t.kind, t.source_trial_id, coalesce(t.genome, g.genome), t.fitness
FROM trial_rows t LEFT JOIN trial_rows g ON g.id = t.genome_of;

CREATE TRIGGER trials_insert INSTEAD OF INSERT ON trials
BEGIN
    INSERT INTO trial_rows (id, robot_id, idx, kind, source_trial_id, genome, genome_of, fitness)
    VALUES (NEW.id, NEW.robot_id, NEW.idx, NEW.kind, NEW.source_trial_id, NEW.genome, NULL,
            NEW.fitness);
END;

-- Before a genome holder changes id or genome or goes away, the trials sharing its genome
-- get their own copy, so they keep the genome they had.
CREATE TRIGGER trials_update INSTEAD OF UPDATE ON trials
BEGIN
    UPDATE trial_rows SET genome = OLD.genome, genome_of = NULL
    WHERE genome_of = OLD.id AND (NEW.id IS NOT OLD.id OR NEW.genome IS NOT OLD.genome);
    UPDATE trial_rows SET
        id = NEW.id, robot_id = NEW.robot_id, idx = NEW.idx, kind = NEW.kind,
        source_trial_id = NEW.source_trial_id, fitness = NEW.fitness,
        genome = CASE WHEN NEW.genome IS OLD.genome AND NEW.kind IS OLD.kind
                      AND NEW.source_trial_id IS OLD.source_trial_id THEN genome
                      ELSE NEW.genome END,
        genome_of = CASE WHEN NEW.genome IS OLD.genome AND NEW.kind IS OLD.kind
                         AND NEW.source_trial_id IS OLD.source_trial_id THEN genome_of
                         END
    WHERE id = OLD.id;
END;

CREATE TRIGGER trials_delete INSTEAD OF DELETE ON trials
BEGIN
    UPDATE trial_rows SET genome = OLD.genome, genome_of = NULL WHERE genome_of = OLD.id;
    DELETE FROM trial_rows WHERE id = OLD.id;
END;
