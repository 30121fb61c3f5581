//! `lamarck compare`: are two conditions different at the final generations?
//!
//! Per run, the statistic is the population's mean fitness averaged over the last `last`
//! finished generations (averaging a few generations steadies the alternating fitness of the
//! bidirectional environments without mixing in the early, still-evolving ones). Runs are
//! grouped by condition name across all the databases given, and every pair of conditions of
//! one environment is compared with a two-sided Mann-Whitney U test over the runs
//! ([`crate::stats::mann_whitney`]).

use crate::episode::Goal;
use crate::report::study::{RunCurve, curves_of, load_curves};
use crate::report::{ReportError, csv_num, open_all};
use crate::stats::{MannWhitney, mann_whitney};
use crate::store::Values;
use std::collections::{BTreeMap, HashMap};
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

/// What a run's value measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Measure {
    /// The population's mean fitness (after learning).
    Fitness,
    /// The stored before-learning fitness (SPEC §5): a Lamarckian BO robot's best inherited
    /// trial, a Darwinian robot's trial 0, an RL robot's first episode. Between the BO
    /// inheritances it is unequal by construction: the best of `inherited_samples`
    /// re-evaluations against one evaluation.
    Before,
    /// Every robot's trial 0, one evaluation each: a Darwinian robot's own genome, a Lamarckian
    /// BO robot's first inherited trial (its parent's best trial re-evaluated on its body), an
    /// RL robot's first episode. Equal by construction between the inheritances.
    BeforeTrial0,
}

impl Measure {
    /// Every measure, in output order.
    pub const ALL: [Measure; 3] = [Measure::Fitness, Measure::Before, Measure::BeforeTrial0];

    /// The name in the runs CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            Measure::Fitness => "fitness",
            Measure::Before => "before-best-inherited",
            Measure::BeforeTrial0 => "before-trial0",
        }
    }

    /// The measure named `s` in a runs CSV.
    pub fn parse(s: &str) -> Option<Measure> {
        Measure::ALL.into_iter().find(|m| m.as_str() == s)
    }

    /// What the table's heading says about it.
    pub fn describe(self) -> &'static str {
        match self {
            Measure::Fitness => "fitness",
            Measure::Before => {
                "before learning, stored (Lamarckian BO: best inherited trial; Darwinian: \
                 trial 0; unequal by construction between the BO inheritances)"
            }
            Measure::BeforeTrial0 => {
                "before learning, trial 0 (one evaluation each: equal by construction)"
            }
        }
    }
}

/// Which of the final generations a run's value averages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Goals {
    /// The last `last` finished generations, whatever their goal.
    All,
    /// The last `last` finished generations with the goal at +x.
    Right,
    /// The last `last` finished generations with the goal at −x.
    Left,
}

impl Goals {
    /// The name in the runs CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            Goals::All => "all",
            Goals::Right => "right",
            Goals::Left => "left",
        }
    }

    /// The goals named `s` in a runs CSV.
    pub fn parse(s: &str) -> Option<Goals> {
        [Goals::All, Goals::Right, Goals::Left]
            .into_iter()
            .find(|g| g.as_str() == s)
    }

    fn admits(self, goal: Goal) -> bool {
        match self {
            Goals::All => true,
            Goals::Right => goal == Goal::Right,
            Goals::Left => goal == Goal::Left,
        }
    }
}

/// How `compare` reads each run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Options {
    /// How many final generations each value averages (of the goal chosen, with `by_goal`).
    pub last: usize,
    /// What is measured.
    pub measure: Measure,
    /// One value per goal direction (the last `last` generations with the goal at +x, and
    /// those at −x) instead of one over the last `last` generations: in the bidirectional
    /// environments, whose goal alternates, an odd `last` weighs one goal more.
    pub by_goal: bool,
}

/// One run's value: a row of `compare --runs`, what its tests used.
#[derive(Clone, Debug, PartialEq)]
pub struct RunValue {
    /// The database's file name.
    pub db: String,
    /// The run's id there.
    pub run_id: i64,
    /// Its repetition.
    pub repetition: u32,
    /// Its condition.
    pub condition: String,
    /// Its environment.
    pub environment: String,
    /// What `value` measures.
    pub measure: Measure,
    /// Which goal's generations it averages.
    pub goals: Goals,
    /// The generations averaged.
    pub generations: Vec<u32>,
    /// The mean of `measure` over `generations`.
    pub value: f64,
}

/// The header of the runs CSV ([`runs_csv`]).
pub const RUNS_HEADER: &str =
    "db,run_id,repetition,condition,environment,measure,goals,generations,value";

/// The per-run values as CSV (full precision; generations joined by `;`).
pub fn runs_csv(values: &[RunValue]) -> String {
    let mut s = format!("{RUNS_HEADER}\n");
    for v in values {
        let generations: Vec<String> = v.generations.iter().map(u32::to_string).collect();
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{}\n",
            v.db,
            v.run_id,
            v.repetition,
            v.condition,
            v.environment,
            v.measure.as_str(),
            v.goals.as_str(),
            generations.join(";"),
            csv_num(v.value)
        ));
    }
    s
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

/// Every finished run's value as `options` asks, from the databases: the rows of
/// `compare --runs`, which [`group`] turns into the compared samples. The notes name the
/// conditions whose window weighs the two goal directions unequally (an odd `last` in a
/// bidirectional environment without `by_goal`).
pub async fn run_values(
    dbs: &[PathBuf],
    options: Options,
) -> Result<(Vec<RunValue>, Vec<String>), ReportError> {
    let stores = open_all(dbs).await?;
    let (curves, _) = curves_of(&stores, dbs).await?;
    let mut extra: HashMap<(PathBuf, i64), Vec<GenerationExtra>> = HashMap::new();
    for (store, db) in stores.iter().zip(dbs) {
        for (run_id, per) in generation_extras(store, options.measure).await? {
            extra.insert((db.clone(), run_id), per);
        }
    }
    let goals: &[Goals] = if options.by_goal {
        &[Goals::Right, Goals::Left]
    } else {
        &[Goals::All]
    };
    let mut out = Vec::new();
    let mut notes = pooled_scenarios(&curves);
    for run in &curves {
        let per = extra.get(&(run.db.clone(), run.run_id));
        let series: Vec<Option<f64>> = match options.measure {
            Measure::Fitness => run.mean.iter().copied().map(Some).collect(),
            Measure::Before => run.before.clone(),
            Measure::BeforeTrial0 => (0..run.mean.len())
                .map(|g| per.and_then(|p| p.get(g)).and_then(|(_, t)| *t))
                .collect(),
        };
        let goal_of = |g: usize| per.and_then(|p| p.get(g)).map(|(goal, _)| *goal);
        for &which in goals {
            let chosen = final_generations(run, &series, options.last, |g| {
                goal_of(g).is_some_and(|goal| which.admits(goal))
            });
            let Some(generations) = chosen else { continue };
            let right = generations
                .iter()
                .filter(|&&g| goal_of(g as usize) == Some(Goal::Right))
                .count();
            let left = generations.len() - right;
            let condition = run.condition.name();
            if which == Goals::All && right != left && right.min(left) > 0 {
                let note = format!(
                    "{condition}: the last {} generations hold {right} with the goal at +x and \
                     {left} at -x, so the goals weigh unequally (an even --last, or --by-goal, \
                     weighs them equally)",
                    generations.len()
                );
                if !notes.contains(&note) {
                    notes.push(note);
                }
            }
            let value = generations
                .iter()
                .map(|&g| series[g as usize].unwrap_or(f64::NAN))
                .sum::<f64>()
                / generations.len() as f64;
            out.push(RunValue {
                db: file_name(&run.db),
                run_id: run.run_id,
                repetition: run.repetition,
                condition,
                environment: run.condition.environment_name(),
                measure: options.measure,
                goals: which,
                generations,
                value,
            });
        }
    }
    Ok((out, notes))
}

/// Notes for the conditions whose runs come from more than one scenario. Runs are compared by
/// condition name, so the databases of two scenarios with a condition of the same name (two
/// readings of one experiment, say) are pooled into one sample; that is right for the task
/// databases of one scenario and wrong for two experiments, so it is said, not refused.
fn pooled_scenarios(curves: &[RunCurve]) -> Vec<String> {
    let mut by: BTreeMap<String, BTreeMap<&str, Vec<String>>> = BTreeMap::new();
    for run in curves {
        let dbs = by
            .entry(run.condition.name())
            .or_default()
            .entry(&run.scenario_hash)
            .or_default();
        // The path as given: task databases of two sets often share a file name.
        let db = run.db.display().to_string();
        if !dbs.contains(&db) {
            dbs.push(db);
        }
    }
    by.into_iter()
        .filter(|(_, scenarios)| scenarios.len() > 1)
        .map(|(condition, scenarios)| {
            let sets: Vec<String> = scenarios.into_values().map(|d| d.join(" ")).collect();
            format!(
                "{condition}: its runs come from {} different scenarios ({}), pooled into one \
                 sample because runs are grouped by condition name; pass one scenario's \
                 databases at a time, or give the conditions a `label`",
                sets.len(),
                sets.join("; ")
            )
        })
        .collect()
}

/// The generations a finished run's value averages: its last `last` finished generations
/// that `admit` accepts. `None` for an unfinished run, one missing a value in `series`, or
/// one with no admitted generation.
fn final_generations(
    run: &RunCurve,
    series: &[Option<f64>],
    last: usize,
    admit: impl Fn(usize) -> bool,
) -> Option<Vec<u32>> {
    // Unfinished runs, and runs missing a value (a before-learning one), are left out.
    if run.mean.len() < run.generations as usize || series.iter().any(Option::is_none) {
        return None;
    }
    let mut chosen: Vec<u32> = (0..series.len())
        .rev()
        .filter(|&g| admit(g))
        .take(last.max(1))
        .map(|g| g as u32)
        .collect();
    chosen.reverse();
    (!chosen.is_empty()).then_some(chosen)
}

/// A finished generation's goal and, when asked for, its robots' mean trial-0 fitness.
type GenerationExtra = (Goal, Option<f64>);

/// Per run, each finished generation's goal and (for [`Measure::BeforeTrial0`]) the mean
/// fitness of its robots' trial 0, in generation order.
async fn generation_extras(
    store: &crate::store::Store,
    measure: Measure,
) -> Result<BTreeMap<i64, Vec<GenerationExtra>>, ReportError> {
    // Trial 0 through the unique (robot_id, idx) key: one lookup per robot.
    let trial0 = match measure {
        Measure::BeforeTrial0 => {
            "(SELECT avg(t.fitness) FROM robots r JOIN trials t ON t.robot_id = r.id \
             AND t.idx = 0 WHERE r.run_id = g.run_id AND r.generation = g.generation)"
        }
        _ => "NULL",
    };
    let table = store
        .select(&format!(
            "SELECT g.run_id, g.generation, g.goal, {trial0} AS trial0 FROM generations g \
             WHERE g.mean_fitness IS NOT NULL ORDER BY g.run_id, g.generation"
        ))
        .await?;
    let column = |name: &str| {
        table
            .columns
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v)
    };
    let bad = || ReportError::Data("the generations table has unexpected column types".into());
    let (Some(Values::Int(run)), Some(Values::Text(goal))) = (column("run_id"), column("goal"))
    else {
        return if table.rows == 0 {
            Ok(BTreeMap::new())
        } else {
            Err(bad())
        };
    };
    let trial0: Vec<Option<f64>> = match column("trial0") {
        Some(Values::Real(v)) => v.clone(),
        Some(Values::Int(v)) => v.iter().map(|x| x.map(|x| x as f64)).collect(),
        _ => return Err(bad()),
    };
    let mut out: BTreeMap<i64, Vec<GenerationExtra>> = BTreeMap::new();
    for i in 0..table.rows {
        let goal = match goal[i].as_deref() {
            Some("right") => Goal::Right,
            Some("left") => Goal::Left,
            other => {
                return Err(ReportError::Data(format!(
                    "generation goal {other:?} is neither right nor left"
                )));
            }
        };
        out.entry(run[i].ok_or_else(bad)?)
            .or_default()
            .push((goal, trial0[i]));
    }
    Ok(out)
}

fn file_name(db: &std::path::Path) -> String {
    db.file_name().map_or_else(
        || db.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// The compared samples of per-run values: one per measure, goal and condition, the values
/// in the given order, so `compare` and `recompute` (which reads them back from the runs CSV)
/// compare the same samples in the same order. With goals split, the environment is named
/// with its goal (`bidirectional +x`, `bidirectional -x`), so each goal's conditions are
/// paired.
pub fn group(values: &[RunValue]) -> Vec<(Measure, ConditionRuns)> {
    let mut by: BTreeMap<(Measure, Goals, String), ConditionRuns> = BTreeMap::new();
    for v in values {
        let environment = match v.goals {
            Goals::All => v.environment.clone(),
            Goals::Right => format!("{} +x", v.environment),
            Goals::Left => format!("{} -x", v.environment),
        };
        let n = v.generations.len();
        by.entry((v.measure, v.goals, v.condition.clone()))
            .and_modify(|c| c.shortest = c.shortest.min(n))
            .or_insert_with(|| ConditionRuns {
                condition: v.condition.clone(),
                environment,
                shortest: n,
                values: Vec::new(),
            })
            .values
            .push(v.value);
    }
    by.into_iter().map(|((m, _, _), c)| (m, c)).collect()
}

/// [`collect`]'s values from curves already read (`lamarck serve`'s compare view reads them
/// once for its figures and its table).
pub fn condition_runs(curves: &[RunCurve], last: usize, before: bool) -> Vec<ConditionRuns> {
    let mut by: BTreeMap<String, ConditionRuns> = BTreeMap::new();
    for run in curves {
        let series: Vec<Option<f64>> = if before {
            run.before.clone()
        } else {
            run.mean.iter().copied().map(Some).collect()
        };
        let Some(generations) = final_generations(run, &series, last, |_| true) else {
            continue;
        };
        let value = generations
            .iter()
            .map(|&g| series[g as usize].unwrap_or(f64::NAN))
            .sum::<f64>()
            / generations.len() as f64;
        let condition = run.condition.name();
        by.entry(condition.clone())
            .and_modify(|c| c.shortest = c.shortest.min(run.mean.len()))
            .or_insert_with(|| ConditionRuns {
                condition,
                environment: run.condition.environment_name(),
                shortest: run.mean.len(),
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

/// One field of a comparison: its CSV column, its value, and how the table shows it (`None`:
/// shown with the field before it). The CSV and the web page's download both take the value
/// from here.
pub(crate) struct Field {
    pub(crate) name: &'static str,
    pub(crate) value: Cell,
    shown: Option<Shown>,
}

/// A field's value, typed, so a table that keeps types (the web page's JSON) keeps them.
pub(crate) enum Cell {
    Text(String),
    Real(f64),
    Count(usize),
    Flag(bool),
}

impl Cell {
    /// The CSV text: floats at full precision ([`csv_num`]).
    fn csv(&self) -> String {
        match self {
            Cell::Text(t) => t.clone(),
            Cell::Real(x) => csv_num(*x),
            Cell::Count(n) => n.to_string(),
            Cell::Flag(b) => b.to_string(),
        }
    }
}

/// A table column: heading, width, alignment, text, and what follows the padded text.
struct Shown {
    head: &'static str,
    width: usize,
    left: bool,
    text: String,
    suffix: &'static str,
}

impl Shown {
    fn new(head: &'static str, width: usize, left: bool, text: String) -> Shown {
        Shown {
            head,
            width,
            left,
            text,
            suffix: "",
        }
    }

    fn pad(&self, text: &str) -> String {
        match self.left {
            true => format!("{text:<w$}", w = self.width),
            false => format!("{text:>w$}", w = self.width),
        }
    }
}

impl Comparison {
    /// The comparison's fields, in [`CSV_HEADER`]'s order: the one place the text table, the
    /// CSV and the web page take them from.
    pub(crate) fn fields(&self) -> [Field; 11] {
        let field = |name, value, shown| Field { name, value, shown };
        let name = |head, text: &str| Some(Shown::new(head, 36, true, text.to_string()));
        let median = |head, x: f64| Some(Shown::new(head, 9, false, format!("{x:.3}")));
        [
            field(
                "environment",
                Cell::Text(self.environment.clone()),
                Some(Shown::new(
                    "environment",
                    22,
                    true,
                    self.environment.clone(),
                )),
            ),
            field(
                "condition_a",
                Cell::Text(self.a.0.clone()),
                name("a", &self.a.0),
            ),
            field(
                "median_a",
                Cell::Real(self.a.1),
                median("median a", self.a.1),
            ),
            field(
                "condition_b",
                Cell::Text(self.b.0.clone()),
                name("b", &self.b.0),
            ),
            field(
                "median_b",
                Cell::Real(self.b.1),
                median("median b", self.b.1),
            ),
            field(
                "runs_a",
                Cell::Count(self.n.0),
                Some(Shown::new(
                    "n",
                    5,
                    false,
                    format!("{:>2}/{:<2}", self.n.0, self.n.1),
                )),
            ),
            field("runs_b", Cell::Count(self.n.1), None),
            field(
                "u",
                Cell::Real(self.test.u),
                Some(Shown::new("U", 6, false, format!("{:.1}", self.test.u))),
            ),
            field(
                "p_a_beats_b",
                Cell::Real(self.superiority()),
                Some(Shown::new(
                    "P(a>b)",
                    7,
                    false,
                    format!("{:.2}", self.superiority()),
                )),
            ),
            field(
                "p",
                Cell::Real(self.test.p),
                Some(Shown {
                    suffix: if self.test.exact { "" } else { " (approx.)" },
                    ..Shown::new("p", 8, false, p_text(self.test.p))
                }),
            ),
            field("exact", Cell::Flag(self.test.exact), None),
        ]
    }
}

/// The comparisons as a text table.
pub fn table(comparisons: &[Comparison]) -> String {
    let shown = |c: &Comparison| c.fields().into_iter().filter_map(|f| f.shown);
    // The headings do not depend on the values: any comparison's give them.
    let blank = Comparison {
        environment: String::new(),
        a: (String::new(), 0.0),
        b: (String::new(), 0.0),
        test: MannWhitney {
            u: 0.0,
            p: 1.0,
            exact: true,
        },
        n: (0, 0),
    };
    let head: Vec<String> = shown(&blank).map(|s| s.pad(s.head)).collect();
    let mut out = head.join(" ") + "\n";
    for c in comparisons {
        let row: Vec<String> = shown(c).map(|s| s.pad(&s.text) + s.suffix).collect();
        out.push_str(&row.join(" "));
        out.push('\n');
    }
    out
}

/// The CSV header of [`csv`].
pub const CSV_HEADER: &str =
    "environment,condition_a,median_a,condition_b,median_b,runs_a,runs_b,u,p_a_beats_b,p,exact";

/// The comparisons as CSV (full precision), for analysis elsewhere.
pub fn csv(comparisons: &[Comparison]) -> String {
    let mut s = format!("{CSV_HEADER}\n");
    for c in comparisons {
        let fields = c.fields();
        debug_assert!(fields.iter().map(|f| f.name).eq(CSV_HEADER.split(',')));
        let row: Vec<String> = fields.iter().map(|f| f.value.csv()).collect();
        s.push_str(&row.join(","));
        s.push('\n');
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
    use crate::scenario::{Condition, EnvironmentKind, Inheritance, LearnerKind};

    #[test]
    fn runs_of_one_condition_name_from_two_scenarios_are_noted_once_per_condition() {
        let run = |db: &str, hash: &str, inheritance| RunCurve {
            db: PathBuf::from(db),
            run_id: 1,
            scenario_hash: hash.into(),
            condition: Condition::new(
                LearnerKind::Rl,
                inheritance,
                EnvironmentKind::Bidirectional,
                0.0,
            ),
            repetition: 0,
            generations: 1,
            mean: vec![0.0],
            before: vec![None],
        };
        // Task databases of one scenario: pooled as they should be, nothing to say.
        let one = [
            run("t0.db", "h1", Inheritance::Darwinian),
            run("t1.db", "h1", Inheritance::Darwinian),
        ];
        assert!(pooled_scenarios(&one).is_empty());
        // Two readings whose conditions share a name: one note naming both scenarios' files.
        let two = [
            run("paper.db", "h1", Inheritance::Darwinian),
            run("authors.db", "h2", Inheritance::Darwinian),
            run("authors-2.db", "h2", Inheritance::Darwinian),
            run("paper.db", "h1", Inheritance::Lamarckian),
        ];
        let notes = pooled_scenarios(&two);
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(notes[0].starts_with("rl-darwinian-bidirectional: its runs come from 2"));
        assert!(notes[0].contains("paper.db") && notes[0].contains("authors.db authors-2.db"));
    }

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
