//! `lamarck recompute`: every reported number again, from committed files alone.
//!
//! Two inputs, both CSV. A *runs* file (`compare --runs`) holds each run's value that a test
//! used; recomputing its comparisons gives `compare`'s table and CSV exactly (the same
//! grouping, [`super::compare::group`], and the same test). A *declared-tests* file names the
//! tests a study declared, one per row: the finding and sample it belongs to, its Holm family,
//! the condition the paper predicts higher and the one it predicts lower, and either a runs
//! file to read them from or, for experiments whose runs are lost, the reported U and n
//! (docs/REPLICATION.md: the databases of the first three rounds are gone). From those it
//! computes every two-sided p ([`crate::stats::u_test_p`], the exact test `compare` uses), the
//! Holm values per family, each test's one-sided mid-p in the predicted direction, and per
//! finding Stouffer's weighted Z over its independent samples, weights √(n_higher + n_lower)
//! (the declared verdict, docs/REPLICATION.md "The fair analysis"). Where a row carries the
//! reported p or Holm value, the recomputed one must round to it, digit for digit.

use super::ReportError;
use super::compare::{Comparison, ConditionRuns, Goals, Measure, RUNS_HEADER, RunValue, group};
use crate::stats::{Alternative, MannWhitney, holm, mann_whitney_with, stouffer, u_test_p};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The header of a declared-tests file. `world` (the world version that made the sample) and
/// `scale` (runs × robots × generations and the lifetime, free text) say what each piece of
/// evidence is worth; the verdicts are combined per world as well as over all of them.
pub const TESTS_HEADER: &str = "finding,sample,family,independent,measure,environment,higher,\
lower,runs,n_higher,n_lower,u_higher,p,holm,summary,world,scale";

/// The header declared-tests files had before `world` and `scale` (2026-12-18): still read,
/// with both empty.
pub const TESTS_HEADER_V1: &str = "finding,sample,family,independent,measure,environment,higher,\
lower,runs,n_higher,n_lower,u_higher,p,holm,summary";

/// Reads runs CSVs back into the values `compare --runs` wrote.
pub fn read_runs(paths: &[PathBuf]) -> Result<Vec<RunValue>, ReportError> {
    let mut out = Vec::new();
    for path in paths {
        let text = read(path)?;
        let lines = body(
            path,
            &text,
            RUNS_HEADER,
            "a runs CSV (`lamarck compare --runs`)",
        )?;
        // A run's value per measure and goals is one row: a second one would be counted as
        // another run (`compare` refuses duplicate runs for the same reason).
        let mut seen: BTreeMap<(String, String, String, String), usize> = BTreeMap::new();
        for (i, line) in lines {
            let at = |what: &str| format!("{}:{}: {what}", path.display(), i + 1);
            let f: Vec<&str> = line.split(',').collect();
            if f.len() != 9 {
                return Err(ReportError::Usage(at(&format!(
                    "{} fields where the header has 9",
                    f.len()
                ))));
            }
            // Finite only: a NaN has no rank, so the test it is in could not be made.
            let num = |k: usize, name: &str| match f[k].parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(ReportError::Usage(at(&format!(
                    "{name} {:?} is not a finite number",
                    f[k]
                )))),
            };
            let key = (f[0].into(), f[1].into(), f[5].into(), f[6].into());
            if let Some(first) = seen.insert(key, i + 1) {
                return Err(ReportError::Usage(at(&format!(
                    "run {} of {} has a second {} value for goals {} (the first is on line \
                     {first}); each run is one row",
                    f[1], f[0], f[5], f[6]
                ))));
            }
            let int = |k: usize, name: &str| {
                f[k].parse::<i64>().map_err(|_| {
                    ReportError::Usage(at(&format!("{name} {:?} is not an integer", f[k])))
                })
            };
            let generations = f[7]
                .split(';')
                .map(|g| g.parse::<u32>())
                .collect::<Result<Vec<u32>, _>>()
                .map_err(|_| {
                    ReportError::Usage(at(&format!(
                        "generations {:?} is not a ;-separated list of generation numbers",
                        f[7]
                    )))
                })?;
            out.push(RunValue {
                db: f[0].to_string(),
                run_id: int(1, "run_id")?,
                repetition: u32::try_from(int(2, "repetition")?)
                    .map_err(|_| ReportError::Usage(at("repetition out of range")))?,
                condition: f[3].to_string(),
                environment: f[4].to_string(),
                measure: Measure::parse(f[5]).ok_or_else(|| {
                    ReportError::Usage(at(&format!(
                        "measure {:?} is not one of fitness, before-best-inherited, before-trial0",
                        f[5]
                    )))
                })?,
                goals: Goals::parse(f[6]).ok_or_else(|| {
                    ReportError::Usage(at(&format!("goals {:?} is not all, right or left", f[6])))
                })?,
                generations,
                value: num(8, "value")?,
            });
        }
    }
    Ok(out)
}

/// The comparisons of runs files, as `compare` made them: per measure, every pair of
/// conditions within an environment.
pub fn comparisons(values: &[RunValue]) -> Vec<(Measure, Comparison)> {
    let grouped = group(values);
    let mut out = Vec::new();
    for m in Measure::ALL {
        let runs: Vec<ConditionRuns> = grouped
            .iter()
            .filter(|(g, _)| *g == m)
            .map(|(_, c)| c.clone())
            .collect();
        out.extend(super::compare::compare(&runs).into_iter().map(|c| (m, c)));
    }
    out
}

/// One declared test, recomputed.
#[derive(Clone, Debug, PartialEq)]
pub struct Test {
    /// The finding it tests (its combined verdict's key).
    pub finding: String,
    /// The sample (experiment) it is.
    pub sample: String,
    /// Its Holm family (empty: none).
    pub family: String,
    /// Whether it enters its finding's combination (an independent sample).
    pub independent: bool,
    /// What is measured.
    pub measure: String,
    /// The environment.
    pub environment: String,
    /// The condition the paper predicts higher, and the one it predicts lower.
    pub higher: String,
    /// The lower.
    pub lower: String,
    /// Runs of each, when known.
    pub n: Option<(usize, usize)>,
    /// The two-sided test (U of `higher`), when its U is known.
    pub test: Option<MannWhitney>,
    /// The one-sided mid-p of `higher` > `lower`.
    pub mid_p: Option<f64>,
    /// The Holm value within its family, when every member's p is known.
    pub holm: Option<f64>,
    /// The reported p and Holm value (text as printed), if given.
    pub reported: (String, String),
    /// Where the summary table of docs/REPLICATION.md prints it (`ROW@COLUMN`), if it does.
    pub summary: String,
    /// The world version that made it (`None` in a file of the header of before `world`).
    pub world: Option<u32>,
    /// Its scale, as the file describes it: carried to the CSV for the reader (the summary
    /// of docs/REPLICATION.md prints it beside each sample); it enters no computation.
    pub scale: String,
}

impl Test {
    /// The reported numbers that the recomputed ones do not round to.
    pub fn mismatches(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut check = |what: &str, reported: &str, got: Option<f64>| {
            if let (false, Some(got)) = (reported.is_empty(), got)
                && !rounds_to(got, reported)
            {
                out.push(format!(
                    "{} {} {}: reported {what} {reported}, recomputed {got:.3e}",
                    self.finding, self.sample, self.environment
                ));
            }
        };
        check("p", &self.reported.0, self.test.map(|t| t.p));
        check("Holm", &self.reported.1, self.holm);
        out
    }
}

/// Stouffer's combination over some of a finding's independent samples.
#[derive(Clone, Debug, PartialEq)]
pub struct Combination {
    /// The samples combined.
    pub samples: Vec<String>,
    /// Samples left out because their U was not recorded (with no other sample, untested).
    pub unrecorded: Vec<String>,
    /// Stouffer's Z and one-sided p, when at least one sample is known.
    pub combined: Option<crate::stats::Stouffer>,
}

impl Combination {
    /// The combination of `tests`: each recorded one enters with its mid-p and the weight
    /// √(n_higher + n_lower); `mid_p` is only ever set with `n`, so the two pair up.
    fn of(tests: &[&Test]) -> Combination {
        let (known, unknown): (Vec<&Test>, Vec<&Test>) =
            tests.iter().partition(|t| t.mid_p.is_some());
        let (p, w): (Vec<f64>, Vec<f64>) = known
            .iter()
            .filter_map(|t| Some((t.mid_p?, ((t.n?.0 + t.n?.1) as f64).sqrt())))
            .unzip();
        let names = |ts: &[&Test]| ts.iter().map(|t| t.sample.clone()).collect();
        Combination {
            samples: names(&known),
            unrecorded: names(&unknown),
            combined: stouffer(&p, &w),
        }
    }
}

/// One finding's combined verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    /// The finding.
    pub finding: String,
    /// Over all its independent samples.
    pub all: Combination,
    /// The same within each world version that has an independent sample, in ascending
    /// order of world: a later world may have fixed what an earlier one got wrong
    /// (docs/WORLD.md), so a verdict is read beside its newest world's alone.
    pub by_world: Vec<(u32, Combination)>,
    /// Over the samples named with [`Recomputed::name_samples`] alone (`None` until then, or
    /// when none of them is this finding's): a declared subset, such as one reading's samples
    /// across experiments, read beside the others.
    pub named: Option<Combination>,
}

/// The declared reading of a combination (docs/REPLICATION.md, "The fair analysis"):
/// reproduced if p < 0.05, direction only if Z > 0, not reproduced if Z ≤ 0, untested
/// without a sample.
pub fn verdict_label(combined: Option<crate::stats::Stouffer>) -> &'static str {
    match combined {
        None => "untested",
        Some(c) if c.p < 0.05 => "reproduced",
        Some(c) if c.z > 0.0 => "direction only",
        Some(_) => "not reproduced",
    }
}

/// What `recompute --tests` found.
#[derive(Clone, Debug, PartialEq)]
pub struct Recomputed {
    /// Every declared test, in file order.
    pub tests: Vec<Test>,
    /// Per finding, in order of first appearance.
    pub verdicts: Vec<Verdict>,
}

impl Recomputed {
    /// Every reported number that does not match.
    pub fn mismatches(&self) -> Vec<String> {
        self.tests.iter().flat_map(Test::mismatches).collect()
    }

    /// Adds to every finding that has an independent sample among `samples` the combination
    /// over those alone ([`Verdict::named`]). A name that is no sample of the file is an error
    /// that lists the file's samples; a named sample that is not independent enters no
    /// combination, as everywhere else.
    pub fn name_samples(&mut self, samples: &[String]) -> Result<(), ReportError> {
        let mut known: Vec<&str> = self.tests.iter().map(|t| t.sample.as_str()).collect();
        known.sort_unstable();
        known.dedup();
        if let Some(bad) = samples.iter().find(|s| !known.contains(&s.as_str())) {
            return Err(ReportError::Usage(format!(
                "--samples: {bad:?} is no sample of the declared tests; they are {}",
                known.join(", ")
            )));
        }
        for v in &mut self.verdicts {
            let here: Vec<&Test> = independent_of(&self.tests, &v.finding)
                .into_iter()
                .filter(|t| samples.contains(&t.sample))
                .collect();
            v.named = (!here.is_empty()).then(|| Combination::of(&here));
        }
        Ok(())
    }
}

/// The tests that enter `finding`'s combinations: its independent samples, in file order.
fn independent_of<'a>(tests: &'a [Test], finding: &str) -> Vec<&'a Test> {
    tests
        .iter()
        .filter(|t| t.independent && t.finding == finding)
        .collect()
}

/// Recomputes a declared-tests file (see the module doc); runs files it names are read
/// relative to its folder.
pub fn recompute_tests(path: &Path) -> Result<Recomputed, ReportError> {
    let text = read(path)?;
    let v1 = text.lines().next() == Some(TESTS_HEADER_V1);
    let header = if v1 { TESTS_HEADER_V1 } else { TESTS_HEADER };
    let lines = body(
        path,
        &text,
        header,
        "a declared-tests CSV (the 15-column header of before `world` and `scale` is read too)",
    )?;
    let width = header.split(',').count();
    // Rows of the earlier header lack `world` and `scale`: padded to the current width.
    let full = TESTS_HEADER.split(',').count();
    let folder = path.parent().unwrap_or(Path::new("."));
    let mut runs_cache: BTreeMap<String, Vec<RunValue>> = BTreeMap::new();
    let mut tests = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let at = |what: String| ReportError::Usage(format!("{}:{}: {what}", path.display(), i + 1));
        let mut f: Vec<&str> = line.split(',').collect();
        if f.len() != width {
            return Err(at(format!(
                "{} fields where the header has {width}",
                f.len()
            )));
        }
        f.resize(full, "");
        let count = |k: usize, name: &str| -> Result<Option<usize>, ReportError> {
            match f[k] {
                "" => Ok(None),
                v => v
                    .parse()
                    .map(Some)
                    .map_err(|_| at(format!("{name} {v:?} is not a count"))),
            }
        };
        let independent = match f[3] {
            "yes" => true,
            "no" => false,
            v => return Err(at(format!("independent {v:?} is neither yes nor no"))),
        };
        let (higher, lower) = (f[6].to_string(), f[7].to_string());
        let (mut n, mut test, mut mid_p) = (None, None, None);
        if !f[8].is_empty() {
            let values = match runs_cache.get(f[8]) {
                Some(v) => v,
                None => {
                    let v = read_runs(&[folder.join(f[8])]).map_err(|e| at(e.to_string()))?;
                    runs_cache.entry(f[8].to_string()).or_insert(v)
                }
            };
            let measure = Measure::parse(f[4])
                .ok_or_else(|| at(format!("measure {:?} is not a runs CSV measure", f[4])))?;
            let sample = |condition: &str| -> Vec<f64> {
                group(values)
                    .into_iter()
                    .find(|(m, c)| {
                        *m == measure && c.environment == f[5] && c.condition == condition
                    })
                    .map(|(_, c)| c.values)
                    .unwrap_or_default()
            };
            let (h, l) = (sample(&higher), sample(&lower));
            if h.is_empty() || l.is_empty() {
                return Err(at(format!(
                    "{} has no {} runs of {higher} and {lower} in {}",
                    f[8], f[4], f[5]
                )));
            }
            n = Some((h.len(), l.len()));
            test = mann_whitney_with(&h, &l, Alternative::TwoSided);
            mid_p = mann_whitney_with(&h, &l, Alternative::GreaterMidP).map(|t| t.p);
            // With a runs file the counts and U come from it; any also written in the row
            // must be the file's, or the row says two things.
            let from_file = [
                ("n_higher", Some(h.len() as f64)),
                ("n_lower", Some(l.len() as f64)),
                ("u_higher", test.map(|t| t.u)),
            ];
            for (k, (name, recomputed)) in (9..12).zip(from_file) {
                if f[k].is_empty() {
                    continue;
                }
                if f[k].parse::<f64>().ok() != recomputed {
                    return Err(at(format!(
                        "{name} is {}, but {} gives {}; leave n_higher, n_lower and u_higher \
                         empty when runs names a file",
                        f[k],
                        f[8],
                        recomputed.map_or("none".into(), |x| x.to_string())
                    )));
                }
            }
        } else if let (Some(a), Some(b)) = (count(9, "n_higher")?, count(10, "n_lower")?) {
            n = Some((a, b));
            if !f[11].is_empty() {
                let u: f64 = f[11]
                    .parse()
                    .map_err(|_| at(format!("u_higher {:?} is not a number", f[11])))?;
                test = u_test_p(u, a, b, Alternative::TwoSided);
                if test.is_none() {
                    return Err(at(format!(
                        "u_higher {u} is not a whole number of run pairs in 0..={}",
                        a * b
                    )));
                }
                mid_p = u_test_p(u, a, b, Alternative::GreaterMidP).map(|t| t.p);
            }
        }
        // A reported p or Holm value is a probability; anything else is a typo in the file,
        // not a number that differs from its recomputation.
        for (k, name) in [(12, "p"), (13, "holm")] {
            if !f[k].is_empty() && !f[k].parse::<f64>().is_ok_and(|x| (0.0..=1.0).contains(&x)) {
                return Err(at(format!(
                    "{name} {:?} is not a probability in [0, 1]",
                    f[k]
                )));
            }
        }
        tests.push(Test {
            finding: f[0].to_string(),
            sample: f[1].to_string(),
            family: f[2].to_string(),
            independent,
            measure: f[4].to_string(),
            environment: f[5].to_string(),
            higher,
            lower,
            n,
            test,
            mid_p,
            holm: None,
            reported: (f[12].to_string(), f[13].to_string()),
            summary: f[14].to_string(),
            world: match (v1, f[15].parse::<u32>()) {
                (true, _) => None,
                (false, Ok(w)) if (1..=crate::world::WORLD_VERSION).contains(&w) => Some(w),
                (false, _) => {
                    return Err(at(format!(
                        "world {:?} is not a world version: 1 to {}",
                        f[15],
                        crate::world::WORLD_VERSION
                    )));
                }
            },
            scale: f[16].to_string(),
        });
    }
    // Holm within each family whose members' p are all known.
    let families: Vec<String> = tests
        .iter()
        .map(|t| t.family.clone())
        .filter(|f| !f.is_empty())
        .collect();
    for family in families {
        let members: Vec<usize> = (0..tests.len())
            .filter(|&i| tests[i].family == family)
            .collect();
        let p: Option<Vec<f64>> = members
            .iter()
            .map(|&i| tests[i].test.map(|t| t.p))
            .collect();
        if let Some(p) = p {
            for (&i, h) in members.iter().zip(holm(&p)) {
                tests[i].holm = Some(h);
            }
        }
    }
    let mut findings: Vec<&str> = Vec::new();
    for t in tests.iter().filter(|t| t.independent) {
        if !findings.contains(&t.finding.as_str()) {
            findings.push(&t.finding);
        }
    }
    let verdicts = findings
        .into_iter()
        .map(|finding| {
            let independent = independent_of(&tests, finding);
            let mut worlds: Vec<u32> = independent.iter().filter_map(|t| t.world).collect();
            worlds.sort_unstable();
            worlds.dedup();
            let by_world = worlds
                .into_iter()
                .map(|world| {
                    let here: Vec<&Test> = independent
                        .iter()
                        .copied()
                        .filter(|t| t.world == Some(world))
                        .collect();
                    (world, Combination::of(&here))
                })
                .collect();
            Verdict {
                finding: finding.to_string(),
                all: Combination::of(&independent),
                by_world,
                named: None,
            }
        })
        .collect();
    Ok(Recomputed { tests, verdicts })
}

/// Whether `x` printed with `reported`'s precision is `reported`: "0.018" has 3 decimals,
/// "6.0e-5" and "2e-9" are scientific with 1 and 0 decimals.
pub fn rounds_to(x: f64, reported: &str) -> bool {
    let decimals = |s: &str| s.split('.').nth(1).map_or(0, str::len);
    let printed = match reported.split_once('e') {
        Some((mantissa, _)) => format!("{x:.*e}", decimals(mantissa)),
        None => format!("{x:.*}", decimals(reported)),
    };
    printed == reported
}

/// The recomputed tests and verdicts as CSV: per test, then per finding.
pub fn tests_csv(r: &Recomputed) -> String {
    let opt = |x: Option<f64>| x.map_or(String::new(), super::csv_num);
    let mut s = String::from(
        "finding,sample,family,independent,measure,environment,higher,lower,n_higher,n_lower,\
         u_higher,p,holm,mid_p_higher,reported_p,reported_holm,summary,world,scale\n",
    );
    for t in &r.tests {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            t.finding,
            t.sample,
            t.family,
            if t.independent { "yes" } else { "no" },
            t.measure,
            t.environment,
            t.higher,
            t.lower,
            t.n.map_or(String::new(), |n| n.0.to_string()),
            t.n.map_or(String::new(), |n| n.1.to_string()),
            opt(t.test.map(|t| t.u)),
            opt(t.test.map(|t| t.p)),
            opt(t.holm),
            opt(t.mid_p),
            t.reported.0,
            t.reported.1,
            t.summary,
            t.world.map_or(String::new(), |w| w.to_string()),
            t.scale
        ));
    }
    s
}

/// The per-finding verdicts as CSV: one row over all independent samples (`world` = `all`),
/// then one per world version, then (after [`Recomputed::name_samples`]) one over the named
/// samples (`world` = `named`).
pub fn verdicts_csv(r: &Recomputed) -> String {
    let mut s = String::from("finding,world,samples,unrecorded,stouffer_z,stouffer_p,verdict\n");
    let mut row = |finding: &str, world: &str, c: &Combination| {
        let stouffer = c.combined;
        s.push_str(&format!(
            "{finding},{world},{},{},{},{},{}\n",
            c.samples.join(";"),
            c.unrecorded.join(";"),
            stouffer.map_or(String::new(), |c| super::csv_num(c.z)),
            stouffer.map_or(String::new(), |c| super::csv_num(c.p)),
            verdict_label(stouffer),
        ));
    };
    for v in &r.verdicts {
        row(&v.finding, "all", &v.all);
        for (world, c) in &v.by_world {
            row(&v.finding, &world.to_string(), c);
        }
        if let Some(c) = &v.named {
            row(&v.finding, "named", c);
        }
    }
    s
}

impl std::fmt::Display for Recomputed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = |x: Option<f64>| x.map_or("-".to_string(), super::compare::p_text);
        writeln!(
            f,
            "{:<22} {:<14} {:<24} {:>7} {:>6} {:>8} {:>8} {:>8}  reported",
            "finding", "sample", "environment", "n", "U", "p", "Holm", "mid-p"
        )?;
        for t in &self.tests {
            let check = match (t.test, t.mismatches().is_empty()) {
                (None, _) => "U not recorded",
                (Some(_), true) => "ok",
                (Some(_), false) => "MISMATCH",
            };
            writeln!(
                f,
                "{:<22} {:<14} {:<24} {:>7} {:>6} {:>8} {:>8} {:>8}  p {} Holm {}: {check}",
                t.finding,
                t.sample,
                t.environment,
                t.n.map_or("-".into(), |(a, b)| format!("{a}/{b}")),
                t.test.map_or("-".into(), |t| format!("{:.1}", t.u)),
                p(t.test.map(|t| t.p)),
                p(t.holm),
                p(t.mid_p),
                if t.reported.0.is_empty() {
                    "-"
                } else {
                    &t.reported.0
                },
                if t.reported.1.is_empty() {
                    "-"
                } else {
                    &t.reported.1
                },
            )?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "combined (Stouffer, one-sided mid-p, weights sqrt(runs)):"
        )?;
        // One combination's line, after `head` (the finding, or the world indented under it).
        let line = |f: &mut std::fmt::Formatter<'_>, head: &str, c: &Combination, note: &str| {
            let stouffer = c.combined;
            writeln!(
                f,
                "{head} Z = {:>6} p = {:>8} {:<15} over {}{}{note}",
                stouffer.map_or("-".into(), |c| format!("{:.2}", c.z)),
                p(stouffer.map(|c| c.p)),
                verdict_label(stouffer),
                if c.samples.is_empty() {
                    "-".to_string()
                } else {
                    c.samples.join(", ")
                },
                if c.unrecorded.is_empty() {
                    String::new()
                } else {
                    format!(" (U not recorded: {})", c.unrecorded.join(", "))
                }
            )
        };
        for v in &self.verdicts {
            // The stored before-learning measure is best-of-8 against one trial for BO
            // (docs/REPLICATION.md, "The fair analysis"): its label is not a finding's verdict.
            let unequal = self.tests.iter().any(|t| {
                t.finding == v.finding && t.measure == Measure::Before.as_str() && t.independent
            });
            let note = if unequal {
                " [unequal by construction: descriptive]"
            } else {
                ""
            };
            line(f, &format!("{:<22}", v.finding), &v.all, note)?;
            for (world, c) in &v.by_world {
                line(f, &format!("{:>22}", format!("world {world}")), c, "")?;
            }
            if let Some(c) = &v.named {
                line(f, &format!("{:>22}", "named samples"), c, "")?;
            }
        }
        Ok(())
    }
}

/// The numbered lines after `text`'s header, which must be `header` (else an error naming
/// the file and what it should have been).
fn body<'a>(
    path: &Path,
    text: &'a str,
    header: &str,
    what: &str,
) -> Result<impl Iterator<Item = (usize, &'a str)>, ReportError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h == header => Ok(lines),
        other => Err(ReportError::Usage(format!(
            "{}: the first line is {:?}, not the header {header:?} of {what}",
            path.display(),
            other.map_or("", |(_, h)| h)
        ))),
    }
}

fn read(path: &Path) -> Result<String, ReportError> {
    std::fs::read_to_string(path)
        .map_err(|e| ReportError::Usage(format!("cannot read {}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reported_number_matches_at_its_own_precision() {
        assert!(rounds_to(0.0183, "0.018"));
        assert!(!rounds_to(0.0186, "0.018"));
        assert!(rounds_to(6.04e-5, "6.0e-5"));
        assert!(rounds_to(2.04e-9, "2e-9"));
        assert!(rounds_to(1.0, "1.0"));
        assert!(rounds_to(2.0 / 252.0, "0.008"));
        assert!(!rounds_to(2.0 / 252.0, "0.0080"));
    }

    #[test]
    fn declared_tests_give_p_holm_and_the_combined_verdict() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tests.csv");
        // Two 5-run samples of one finding, complete separation in the predicted direction
        // (U = 25) and U = 21 (p = 0.095), one Holm family over both.
        std::fs::write(
            &path,
            format!(
                "{TESTS_HEADER}\n\
                 f,one,fam,yes,fitness,env,h,l,,5,5,25,0.008,0.016,,3,5 runs\n\
                 f,two,fam,yes,fitness,env,h,l,,5,5,21,0.095,0.095,,4,5 runs\n\
                 f,old,,yes,fitness,env,h,l,,5,5,,0.69,,,2,\n\
                 f,copy,,no,fitness,env,h,l,,5,5,10,0.69,,,4,\n"
            ),
        )
        .unwrap();
        let r = recompute_tests(&path).unwrap();
        assert!(r.mismatches().is_empty(), "{:?}", r.mismatches());
        assert_eq!(r.tests[0].holm, Some(2.0 * 2.0 / 252.0));
        assert_eq!(r.tests[2].test, None);
        let v = &r.verdicts[0];
        assert_eq!(v.all.samples, vec!["one", "two"]);
        assert_eq!(v.all.unrecorded, vec!["old"]);
        // Stouffer over the two recorded samples' mid-p (U = 25: 1/504), weights √10 each.
        let mid = |u: f64| u_test_p(u, 5, 5, Alternative::GreaterMidP).unwrap().p;
        let want = stouffer(&[mid(25.0), mid(21.0)], &[10f64.sqrt(), 10f64.sqrt()]).unwrap();
        assert_eq!(v.all.combined, Some(want));
        assert!((mid(25.0) - 1.0 / 504.0).abs() < 1e-15);
        assert_eq!(verdict_label(v.all.combined), "reproduced");
        fn names(s: &[String]) -> Vec<&str> {
            s.iter().map(String::as_str).collect()
        }
        // Per world: each recorded independent sample alone here; world 2 has only the
        // unrecorded one, so it is untested; world 4's "copy" is not independent.
        let worlds: Vec<(u32, Vec<&str>, Vec<&str>)> = v
            .by_world
            .iter()
            .map(|(w, c)| (*w, names(&c.samples), names(&c.unrecorded)))
            .collect();
        assert_eq!(
            worlds,
            [
                (2, vec![], vec!["old"]),
                (3, vec!["one"], vec![]),
                (4, vec!["two"], vec![])
            ]
        );
        assert_eq!(verdict_label(v.by_world[0].1.combined), "untested");
        let alone = stouffer(&[mid(21.0)], &[10f64.sqrt()]).unwrap();
        assert_eq!(v.by_world[2].1.combined, Some(alone));
        assert_eq!(r.tests[1].scale, "5 runs");
        assert!(verdicts_csv(&r).contains("\nf,4,two,,"));
        // Named samples: their own combination beside the others; "copy" (not independent)
        // enters none, and a name the file does not have is refused with the file's names.
        let mut r = r;
        assert_eq!(r.verdicts[0].named, None);
        r.name_samples(&["two".into(), "old".into(), "copy".into()])
            .unwrap();
        let named = r.verdicts[0].named.as_ref().unwrap();
        assert_eq!(
            (names(&named.samples), names(&named.unrecorded)),
            (vec!["two"], vec!["old"])
        );
        assert_eq!(named.combined, Some(alone));
        assert!(verdicts_csv(&r).contains("\nf,named,two,old,"));
        assert!(r.to_string().contains("named samples"));
        let e = r.name_samples(&["three".into()]).unwrap_err().to_string();
        assert!(
            e.contains("\"three\"") && e.contains("copy, old, one, two"),
            "{e}"
        );
        // A wrong reported value is caught (here in a file of the header of before `world`
        // and `scale`, which is still read).
        std::fs::write(
            &path,
            format!("{TESTS_HEADER_V1}\nf,one,,yes,fitness,env,h,l,,5,5,25,0.0079,,\nf,two,,yes,fitness,env,h,l,,5,5,24,0.0079,,\n"),
        )
        .unwrap();
        let r = recompute_tests(&path).unwrap();
        assert_eq!(r.mismatches().len(), 1, "{:?}", r.mismatches());
        // Bad input names the file and line.
        std::fs::write(
            &path,
            format!("{TESTS_HEADER}\nf,one,,maybe,fitness,env,h,l,,5,5,25,,,,4,\n"),
        )
        .unwrap();
        let e = recompute_tests(&path).unwrap_err().to_string();
        assert!(e.contains("tests.csv:2") && e.contains("maybe"), "{e}");
        std::fs::write(
            &path,
            format!("{TESTS_HEADER}\nf,one,,yes,fitness,env,h,l,,5,5,25,,,\n"),
        )
        .unwrap();
        let e = recompute_tests(&path).unwrap_err().to_string();
        assert!(e.contains("15 fields where the header has 17"), "{e}");
        for bad in ["w4", "", "0", "99"] {
            std::fs::write(
                &path,
                format!("{TESTS_HEADER}\nf,one,,yes,fitness,env,h,l,,5,5,25,,,,{bad},\n"),
            )
            .unwrap();
            let e = recompute_tests(&path).unwrap_err().to_string();
            assert!(
                e.contains("tests.csv:2") && e.contains("world") && e.contains("1 to"),
                "{e}"
            );
        }
        std::fs::write(&path, "finding,sample\n").unwrap();
        let e = recompute_tests(&path).unwrap_err().to_string();
        assert!(e.contains("15-column header"), "{e}");
        // A reported p or Holm value that is no probability is bad input, not a mismatch.
        for bad in ["nan", "2.5", "-0.1", "p"] {
            std::fs::write(
                &path,
                format!("{TESTS_HEADER}\nf,one,,yes,fitness,env,h,l,,5,5,25,{bad},,,4,\n"),
            )
            .unwrap();
            let e = recompute_tests(&path).unwrap_err().to_string();
            assert!(
                e.contains("tests.csv:2") && e.contains("not a probability"),
                "{e}"
            );
        }
    }

    /// Writes a runs CSV of `rows` (db, run id, condition, value).
    fn runs_file(dir: &Path, name: &str, rows: &[(&str, i64, &str, &str)]) -> PathBuf {
        let mut text = format!("{RUNS_HEADER}\n");
        for (db, id, condition, value) in rows {
            text.push_str(&format!(
                "{db},{id},0,{condition},env,fitness,all,6;7;8;9,{value}\n"
            ));
        }
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    #[test]
    fn a_runs_file_with_a_value_that_is_no_number_or_a_run_twice_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        for bad in ["NaN", "inf", "-inf", "x"] {
            let p = runs_file(
                dir.path(),
                "r.csv",
                &[("a.db", 1, "h", "1.0"), ("a.db", 2, "l", bad)],
            );
            let e = read_runs(&[p]).unwrap_err().to_string();
            assert!(
                e.contains("r.csv:3") && e.contains("not a finite number"),
                "{e}"
            );
        }
        let p = runs_file(
            dir.path(),
            "r.csv",
            &[("a.db", 1, "h", "1"), ("a.db", 1, "h", "2")],
        );
        let e = read_runs(&[p]).unwrap_err().to_string();
        assert!(
            e.contains("r.csv:3") && e.contains("first is on line 2"),
            "{e}"
        );
        // The same run id of another database is another run.
        let p = runs_file(
            dir.path(),
            "r.csv",
            &[("a.db", 1, "h", "1"), ("b.db", 1, "h", "2")],
        );
        assert_eq!(read_runs(&[p]).unwrap().len(), 2);
    }

    #[test]
    fn counts_written_beside_a_runs_file_must_be_the_files() {
        let dir = tempfile::tempdir().unwrap();
        let rows: Vec<(&str, i64, &str, &str)> = vec![
            ("a.db", 1, "h", "3"),
            ("a.db", 2, "h", "4"),
            ("a.db", 3, "l", "1"),
            ("a.db", 4, "l", "2"),
        ];
        runs_file(dir.path(), "runs.csv", &rows);
        let path = dir.path().join("tests.csv");
        let row = |n_h: &str, n_l: &str, u: &str| {
            format!("{TESTS_HEADER}\nf,one,,yes,fitness,env,h,l,runs.csv,{n_h},{n_l},{u},,,,4,\n")
        };
        for ok in [row("", "", ""), row("2", "2", "4")] {
            std::fs::write(&path, ok).unwrap();
            let r = recompute_tests(&path).unwrap();
            assert_eq!(r.tests[0].n, Some((2, 2)));
        }
        for (bad, field) in [
            (row("7", "", ""), "n_higher"),
            (row("", "9", ""), "n_lower"),
            (row("", "", "1"), "u_higher"),
        ] {
            std::fs::write(&path, bad).unwrap();
            let e = recompute_tests(&path).unwrap_err().to_string();
            assert!(
                e.contains("tests.csv:2") && e.contains(field) && e.contains("runs.csv gives"),
                "{e}"
            );
        }
        // A runs file that cannot be read is named with the line that names it.
        std::fs::write(&path, row("", "", "").replace("runs.csv", "nope.csv")).unwrap();
        let e = recompute_tests(&path).unwrap_err().to_string();
        assert!(e.contains("tests.csv:2") && e.contains("nope.csv"), "{e}");
    }
}
