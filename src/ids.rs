//! Row ids derived from natural keys, never allocated: a robot's id packs (run, generation,
//! slot), a trial's id packs (robot, index). The same run therefore gets the same ids in every
//! database, whatever order concurrent runs commit in, and databases of different runs merge
//! without renumbering. Limits: run ids below 2^21, generations, slots and trial indices below
//! 2^14 (16 384) each; the scenario validator enforces them.

/// Bits of the slot, and of the generation, in a robot id.
pub const SLOT_BITS: u32 = 14;
/// Bits of the trial index in a trial id.
pub const TRIAL_BITS: u32 = 14;
/// Largest generation, slot or trial index an id can hold.
pub const MAX_INDEX: u32 = (1 << SLOT_BITS) - 1;
/// Largest run id: a trial id packs the run above the generation, slot and trial index, and
/// ids are positive 63-bit integers.
pub const MAX_RUN: i64 = (1 << (63 - 2 * SLOT_BITS - TRIAL_BITS)) - 1;

/// The id of the robot in `slot` of `generation` of run `run_id`.
pub const fn robot_id(run_id: i64, generation: u32, slot: u32) -> i64 {
    (((run_id << SLOT_BITS) | generation as i64) << SLOT_BITS) | slot as i64
}

/// The smallest robot id (run 1, generation 0, slot 0): every id below it is a run's.
pub const FIRST_ROBOT: i64 = robot_id(1, 0, 0);

/// The smallest trial id (trial 0 of [`FIRST_ROBOT`]): every robot id is below it.
pub const FIRST_TRIAL: i64 = trial_id(FIRST_ROBOT, 0);

/// The layout of a robot id in words, for messages that say what a valid id is.
pub fn robot_id_layout() -> String {
    format!(
        "(run << {}) | (generation << {SLOT_BITS}) | slot with run ≥ 1, e.g. {FIRST_ROBOT} for \
         run 1, generation 0, slot 0",
        2 * SLOT_BITS
    )
}

/// The robots of run `run_id`, as a range of ids.
pub fn run_robots(run_id: i64) -> std::ops::Range<i64> {
    robot_id(run_id, 0, 0)..robot_id(run_id + 1, 0, 0)
}

/// The SQL expression of [`robot_id`] over three column names, for queries that check or
/// derive ids inside SQLite (the same bit layout, from the same constants).
pub fn robot_id_sql(run: &str, generation: &str, slot: &str) -> String {
    format!("((({run} << {SLOT_BITS}) | {generation}) << {SLOT_BITS}) | {slot}")
}

/// Splits a robot id back into (run, generation, slot); `None` for ids no robot can have.
pub fn split_robot_id(id: i64) -> Option<(i64, u32, u32)> {
    if id <= 0 {
        return None;
    }
    let mask = MAX_INDEX as i64;
    let slot = (id & mask) as u32;
    let generation = ((id >> SLOT_BITS) & mask) as u32;
    let run = id >> (2 * SLOT_BITS);
    (run > 0).then_some((run, generation, slot))
}

/// The id of trial `idx` of robot `robot_id`.
pub const fn trial_id(robot_id: i64, idx: u32) -> i64 {
    (robot_id << TRIAL_BITS) | idx as i64
}

/// The robot a trial id belongs to.
pub fn trial_robot(trial_id: i64) -> i64 {
    trial_id >> TRIAL_BITS
}

/// The trial index inside a trial id.
pub fn trial_index(trial_id: i64) -> u32 {
    (trial_id & ((1 << TRIAL_BITS) - 1)) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_ids_split_back_into_run_generation_and_slot() {
        let id = robot_id(7, 99, 42);
        assert_eq!(split_robot_id(id), Some((7, 99, 42)));
        assert_eq!(split_robot_id(0), None);
        assert_eq!(split_robot_id(5), None); // run 0 does not exist
        assert_eq!((FIRST_ROBOT, FIRST_TRIAL), (1 << 28, 1 << 42));
        assert_eq!(split_robot_id(FIRST_ROBOT), Some((1, 0, 0)));
        let t = trial_id(id, 9);
        assert_eq!((trial_robot(t), trial_index(t)), (id, 9));
        assert!(run_robots(7).contains(&id) && !run_robots(8).contains(&id));
        assert!(robot_id_layout().contains("(run << 28) | (generation << 14) | slot"));
    }

    #[test]
    fn the_sql_expression_packs_like_robot_id() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        let got: i64 = rt.block_on(async {
            use sqlx::Row;
            let pool = sqlx::SqlitePool::connect("sqlite::memory:").await.unwrap();
            let sql = format!(
                "SELECT {} FROM (SELECT 7 AS r, 99 AS g, 42 AS s)",
                robot_id_sql("r", "g", "s")
            );
            sqlx::query(sqlx::AssertSqlSafe(sql))
                .fetch_one(&pool)
                .await
                .unwrap()
                .get(0)
        });
        assert_eq!(got, robot_id(7, 99, 42));
    }

    #[test]
    fn ids_are_ordered_distinct_and_decodable() {
        let a = robot_id(3, 99, MAX_INDEX);
        let b = robot_id(3, 100, 0);
        assert!(a < b);
        assert_eq!(trial_id(a, 49) >> TRIAL_BITS, a);
        assert_eq!(trial_index(trial_id(a, 49)), 49);
        let big = robot_id((1 << 21) - 1, MAX_INDEX, MAX_INDEX);
        assert!(
            trial_id(big, MAX_INDEX) > 0,
            "the largest ids still fit in an i64"
        );
    }
}
