//! Every integration test in one binary (issue 27, item 5), as ripgrep keeps its own: one
//! link of the library and its dependencies instead of one per file, which was most of a cold
//! `cargo test --release`. Each module is the concept its file names; run one with
//! `cargo test --release --test integration <module>::`.

mod common;

mod audit;
mod bo_optimises;
mod browser;
mod cli;
mod crash;
mod ddpg_learning;
mod engine;
mod gp_vectors;
mod longruns;
mod merge;
mod readings;
mod replay;
mod report;
mod scenarios;
mod serve;
mod sql_docs;
mod storage;
mod store;
mod world_physics;
mod world_validity;
mod world_version;
