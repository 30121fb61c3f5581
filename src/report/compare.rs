//! `lamarck compare`: are two conditions different at the final generations?
//!
//! Per run, the statistic is the population's mean fitness averaged over the last `last`
//! finished generations (averaging a few generations steadies the alternating fitness of the
//! bidirectional environments without mixing in the early, still-evolving ones). Runs are
//! grouped by condition name across all the databases given, and every pair of conditions of
//! one environment is compared with a two-sided Mann-Whitney U test over the runs
//! ([`crate::stats::mann_whitney`]).

use crate::report::ReportError;
use crate::report::study::{RunCurve, load_curves};
use crate::stats::{MannWhitney, mann_whitney};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// One condition's per-run values.
#[derive(Clone, Debug, PartialEq)]
pub struct ConditionRuns {
    /// The condition's name.
    pub condition: String,
    /// The environment's name (how conditions are grouped).
    pub environment: String,
    /// Generations of its shortest finished run: a `last` above it averages whole runs.
    pub shortest: usize,
    /// One value per finished run: mean of the population mean fitness over the last
    /// generations.
    pub values: Vec<f64>,
}

/// One pairwise comparison.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// The environment.
    pub environment: String,
    /// First condition and its median.
    pub a: (String, f64),
    /// Second condition and its median.
    pub b: (String, f64),
    /// The test of a against b.
    pub test: MannWhitney,
    /// Runs in each.
    pub n: (usize, usize),
}

impl Comparison {
    /// The effect size next to the test: the probability that a run of `a` beats a run of `b`
    /// (Vargha and Delaney's A, `U / (n_a n_b)`): 0.5 is no difference, 0 or 1 complete
    /// separation. With 20 runs a side p shrinks fast; A says how large the difference is.
    pub fn superiority(&self) -> f64 {
        self.test.u / (self.n.0 * self.n.1) as f64
    }
}

/// Reads every finished run of the databases: the mean of its last `last` generations' mean
/// fitness (`before = true`: mean before-learning fitness instead). The runs are read as the
/// report reads them ([`load_curves`]), so a run given twice is refused here too rather than
/// counted twice.
pub async fn collect(
    dbs: &[PathBuf],
    last: usize,
    before: bool,
) -> Result<Vec<ConditionRuns>, ReportError> {
    let (curves, _) = load_curves(dbs).await?;
    Ok(condition_runs(&curves, last, before))
}

/// [`collect`]'s values from curves already read (`lamarck serve`'s compare view reads them
/// once for its figures and its table).
pub fn condition_runs(curves: &[RunCurve], last: usize, before: bool) -> Vec<ConditionRuns> {
    let mut by: BTreeMap<String, ConditionRuns> = BTreeMap::new();
    for run in curves {
        let means: Vec<f64> = if before {
            run.before.iter().flatten().copied().collect()
        } else {
            run.mean.clone()
        };
        // Unfinished runs, and runs missing a before-learning value, are left out.
        if means.len() < run.generations as usize || means.is_empty() {
            continue;
        }
        let tail = &means[means.len().saturating_sub(last.max(1))..];
        let value = tail.iter().sum::<f64>() / tail.len() as f64;
        let condition = run.condition.name();
        by.entry(condition.clone())
            .and_modify(|c| c.shortest = c.shortest.min(means.len()))
            .or_insert_with(|| ConditionRuns {
                condition,
                environment: run.condition.environment_name(),
                shortest: means.len(),
                values: Vec::new(),
            })
            .values
            .push(value);
    }
    by.into_values().collect()
}

/// The median (the mean of the middle two for an even count), as the report computes it.
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        crate::report::stats::Band::of(v).median
    }
}

/// Every pair of conditions within each environment.
pub fn compare(runs: &[ConditionRuns]) -> Vec<Comparison> {
    let mut out = Vec::new();
    for (i, a) in runs.iter().enumerate() {
        for b in &runs[i + 1..] {
            if a.environment != b.environment {
                continue;
            }
            if let Some(test) = mann_whitney(&a.values, &b.values) {
                out.push(Comparison {
                    environment: a.environment.clone(),
                    a: (a.condition.clone(), median(&a.values)),
                    b: (b.condition.clone(), median(&b.values)),
                    test,
                    n: (a.values.len(), b.values.len()),
                });
            }
        }
    }
    out
}

/// The comparisons as a text table.
pub fn table(comparisons: &[Comparison]) -> String {
    let mut s = format!(
        "{:<22} {:<36} {:>9} {:<36} {:>9} {:>5} {:>6} {:>7} {:>8}\n",
        "environment", "a", "median a", "b", "median b", "n", "U", "P(a>b)", "p"
    );
    for c in comparisons {
        s.push_str(&format!(
            "{:<22} {:<36} {:>9.3} {:<36} {:>9.3} {:>2}/{:<2} {:>6.1} {:>7.2} {:>8}{}\n",
            c.environment,
            c.a.0,
            c.a.1,
            c.b.0,
            c.b.1,
            c.n.0,
            c.n.1,
            c.test.u,
            c.superiority(),
            p_text(c.test.p),
            if c.test.exact { "" } else { " (approx.)" }
        ));
    }
    s
}

/// The CSV header of [`csv`].
pub const CSV_HEADER: &str =
    "environment,condition_a,median_a,condition_b,median_b,runs_a,runs_b,u,p_a_beats_b,p,exact";

/// The comparisons as CSV (full precision), for analysis elsewhere.
pub fn csv(comparisons: &[Comparison]) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for c in comparisons {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            c.environment,
            c.a.0,
            c.a.1,
            c.b.0,
            c.b.1,
            c.n.0,
            c.n.1,
            c.test.u,
            c.superiority(),
            c.test.p,
            c.test.exact
        ));
    }
    s
}

/// A p-value to 4 decimals, or to 2 significant digits below 0.001, so that 20-against-20
/// comparisons (p down to ~1e-11) do not all print as 0.0000.
pub fn p_text(p: f64) -> String {
    if p >= 0.001 {
        format!("{p:.4}")
    } else {
        format!("{p:.1e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_are_formed_within_environments_only() {
        let runs = vec![
            ConditionRuns {
                condition: "bo-darwinian-rugged-c10".into(),
                environment: "rugged-c10".into(),
                shortest: 10,
                values: vec![1.0, 2.0, 3.0, 4.0, 5.0],
            },
            ConditionRuns {
                condition: "bo-lamarckian-rugged-c10".into(),
                environment: "rugged-c10".into(),
                shortest: 10,
                values: vec![6.0, 7.0, 8.0, 9.0, 10.0],
            },
            ConditionRuns {
                condition: "bo-lamarckian-bidirectional".into(),
                environment: "bidirectional".into(),
                shortest: 10,
                values: vec![0.0; 5],
            },
        ];
        let c = compare(&runs);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].a.1, 3.0);
        assert_eq!(c[0].b.1, 8.0);
        assert!((c[0].test.p - 2.0 / 252.0).abs() < 1e-12);
        assert_eq!(c[0].superiority(), 0.0, "no run of a beats one of b");
        assert!(table(&c).contains("rugged-c10"));
        let csv = csv(&c);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(lines.len(), 2);
        let fields: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(fields.len(), CSV_HEADER.split(',').count());
        assert_eq!(fields[0], "rugged-c10");
        assert_eq!(fields[2].parse::<f64>().unwrap(), 3.0);
        assert_eq!(fields[9].parse::<f64>().unwrap(), c[0].test.p);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
    }

    #[test]
    fn small_p_values_keep_their_digits() {
        assert_eq!(p_text(2.0 / 252.0), "0.0079");
        assert_eq!(p_text(1.0), "1.0000");
        assert_eq!(p_text(1.45e-11), "1.5e-11");
    }
}
