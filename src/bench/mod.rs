//! Whole-component benchmarks behind `lamarck bench`: each submodule measures one component
//! and returns plain figures that the CLI prints as text or as one JSON object. Figures are
//! measurements on a shared machine: compare two things only within one run.

pub mod bo;
pub mod ddpg;
mod generation;
mod lifetime;
pub mod validity;
pub mod world;

/// The benchmark groups `lamarck bench --only` accepts.
/// `generation` takes minutes and is only run when asked for.
pub const GROUPS: [&str; 5] = ["world", "bo", "ddpg", "lifetime", "generation"];

/// Runs one benchmark group and returns its figures as JSON.
pub fn group(name: &str) -> Result<serde_json::Value, String> {
    let v = match name {
        "world" => serde_json::to_value(world::figures(100)),
        "bo" => serde_json::to_value(bo::suggest_timing(7)),
        "ddpg" => serde_json::to_value(ddpg::figures()),
        "lifetime" => serde_json::to_value(lifetime::figures()),
        "generation" => serde_json::to_value(generation::figures()),
        other => {
            return Err(format!(
                "unknown benchmark group '{other}'; valid groups: {}",
                GROUPS.join(", ")
            ));
        }
    };
    Ok(v.expect("figures serialise"))
}
