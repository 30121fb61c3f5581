//! The command line: clap declarations, one file per group of commands, each turning its
//! arguments into the library's plain config types and calling the library. No clap type goes
//! below this module; [`exit`] is the one place an error becomes an exit code.

mod analysis;
mod bench;
mod calibrate;
mod common;
pub mod exit;
mod inspect;
mod progress;
mod robot;
mod run;
mod serve;
mod tables;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// `lamarck`'s arguments.
#[derive(Parser)]
#[command(
    name = "lamarck",
    version,
    about = "Evolve voxel soft robots that learn, with Lamarckian or Darwinian inheritance"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate one body with one genome for one episode and print its fitness.
    Evaluate(robot::EvaluateArgs),
    /// Run one robot's lifetime learning and print each trial's fitness.
    Learn(robot::LearnArgs),
    /// Measure lifetime learning per body and learner over seeds: best so far after 10/25/50
    /// trials, and for DDPG the plain-fitness gain of late start-of-episode actors
    /// (docs/CALIBRATION.md).
    Calibrate(calibrate::CalibrateArgs),
    /// Print benchmark figures (release build, one thread unless stated).
    Bench(bench::BenchArgs),
    /// Validate a scenario file without running it.
    Check(inspect::CheckArgs),
    /// Run a scenario into a database (resumes it if the database already holds it).
    Run(run::RunArgs),
    /// Resume every unfinished run in a database.
    Resume(run::ResumeArgs),
    /// Show the runs in a database, the generation each reached and its best fitness.
    Status(inspect::StatusArgs),
    /// Show a robot's ancestry with fitness and what it inherited.
    Lineage(inspect::LineageArgs),
    /// Export per-generation statistics.
    Export(inspect::ExportArgs),
    /// Compare conditions at the final generations: Mann-Whitney U over runs, per environment.
    Compare(analysis::CompareArgs),
    /// Recompute compare's tests from `compare --runs` CSVs, and a declared-tests CSV's p,
    /// Holm values and combined (Stouffer) verdicts, checking each reported number.
    Recompute(analysis::RecomputeArgs),
    /// Re-simulate the best trial of every robot `compare --last` averages: list those whose
    /// simulation diverged, and compare the conditions again without them.
    Audit(analysis::AuditArgs),
    /// Merge run databases of one scenario (e.g. a job array's run-I.db files) into OUT.
    Merge(inspect::MergeArgs),
    /// Print the numbered task list (condition × repetition) and the job-array size.
    Tasks(inspect::TasksArgs),
    /// Draw the study's figures and CSV: per environment, mean population fitness over
    /// generations per condition (median and 25-75 % band across runs, smoothed), and the
    /// before-learning fitness of the Lamarckian conditions.
    Report(analysis::ReportArgs),
    /// Fixed-robot analysis: evolved bodies × random genomes, each evaluated with the goal at
    /// +x and at -x, without and with the direction sensor.
    FixedRobots(analysis::FixedRobotsArgs),
    /// Re-simulate a stored trial (checking it reproduces its stored fitness) and render it.
    Replay(analysis::ReplayArgs),
    /// Serve a read-only web view of lineage databases (safe while `lamarck run` writes).
    Serve(serve::ServeArgs),
}

impl Cli {
    /// Runs the command; the caller maps an error to its exit code with [`exit::report`].
    pub fn run(self) -> anyhow::Result<ExitCode> {
        match self.command {
            Command::Evaluate(a) => robot::evaluate(a),
            Command::Learn(a) => robot::learn(a),
            Command::Bench(a) => bench::bench(a),
            Command::Calibrate(a) => calibrate::calibrate(a),
            Command::Check(a) => inspect::check(a),
            Command::Tasks(a) => inspect::tasks(a),
            Command::Run(a) => run::run(a),
            Command::Resume(a) => run::resume(a),
            Command::Status(a) => inspect::status(a),
            Command::Lineage(a) => inspect::lineage(a),
            Command::Export(a) => inspect::export(a),
            Command::Merge(a) => inspect::merge(a),
            Command::Compare(a) => analysis::compare(a),
            Command::Recompute(a) => analysis::recompute(a),
            Command::Audit(a) => analysis::audit(a),
            Command::Report(a) => analysis::report(a),
            Command::FixedRobots(a) => analysis::fixed_robots(a),
            Command::Replay(a) => analysis::replay(a),
            Command::Serve(a) => serve::serve(a),
        }
    }
}
