//! `lamarck bench`.

use super::common::{print, print_lines};
use super::exit::usage;
use std::process::ExitCode;

/// `lamarck bench`'s arguments.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Which groups to run (default: world, bo, ddpg, lifetime). Every name is checked before
    /// the first group runs, so a typo after a slow group does not cost that group's minutes.
    #[arg(long, value_delimiter = ',',
          value_parser = clap::builder::PossibleValuesParser::new(lamarck::bench::GROUPS))]
    only: Vec<String>,
}

pub fn bench(a: BenchArgs) -> anyhow::Result<ExitCode> {
    let groups = if a.only.is_empty() {
        vec![
            "world".to_string(),
            "bo".into(),
            "ddpg".into(),
            "lifetime".into(),
        ]
    } else {
        a.only
    };
    let mut out = serde_json::Map::new();
    for g in &groups {
        if !a.json {
            eprintln!("measuring {g} ...");
        }
        let v = lamarck::bench::group(g).map_err(usage)?;
        if !a.json {
            print_lines([format!("{g}: {}", serde_json::to_string_pretty(&v)?)])?;
        }
        out.insert(g.clone(), v);
    }
    if a.json {
        print(format!("{}\n", serde_json::Value::Object(out)))?;
    }
    Ok(ExitCode::SUCCESS)
}
