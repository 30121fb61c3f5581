//! lamarck: evolving voxel soft robots whose controllers learn during their lifetime, with
//! Lamarckian or Darwinian handover of what was learned (de Bruin, Glette, Ellefsen 2026).
//!
//! Modules follow the data flow of the study, each owning one concept:
//! `body` → `terrain` → `world` (rapier2d) → `brain` → `episode` → `learn` (BO, DDPG) →
//! `evolve` (actors) → `store` (SQLite lineage) ← `scenario`; `report` reads the store and `serve` shows it in a browser.
#![warn(missing_docs)]

pub mod bench;
pub mod body;
pub mod brain;
pub mod episode;
pub mod evolve;
pub mod exit;
pub mod ids;
pub mod learn;
pub mod report;
pub mod scenario;
pub mod seed;
pub mod serve;
pub mod shutdown;
pub mod stats;
pub mod store;
pub mod terrain;
pub mod world;
