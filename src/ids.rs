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

/// The id of the robot in `slot` of `generation` of run `run_id`.
pub fn robot_id(run_id: i64, generation: u32, slot: u32) -> i64 {
    (((run_id << SLOT_BITS) | generation as i64) << SLOT_BITS) | slot as i64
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
pub fn trial_id(robot_id: i64, idx: u32) -> i64 {
    (robot_id << TRIAL_BITS) | idx as i64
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
