//! Whole-component benchmarks behind `lamarck bench`: each submodule measures one component
//! and returns plain figures that the CLI prints as text or as one JSON object.

pub mod bo;
