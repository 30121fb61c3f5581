//! The two readings of the study (issue 11): where the authors' code differs from the paper's
//! text, a scenario field chooses; `profile = "authors-code"` sets all of them at once, and a
//! `[[condition]]` may override any section for itself. See docs/FIDELITY.md.
//!
//! Every field added for a reading is left out of the canonical text at its default, so a
//! scenario written before these fields keeps exactly its canonical text and hash.

use super::{Condition, EnvironmentKind, Inheritance, LearnerKind, Scenario, ScenarioError};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// A named reading of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Profile {
    /// The paper's text: every default (the same as no profile).
    PaperText,
    /// The authors' code (egedebruin/evogym-bayesian-optimization, branch alife2026).
    AuthorsCode,
}

impl Profile {
    /// `(section, field, value)` of every field the profile sets.
    pub fn values(self) -> Vec<(&'static str, &'static str, toml::Value)> {
        use toml::Value::{Boolean, Float, Integer, String as Str};
        match self {
            Profile::PaperText => Vec::new(),
            Profile::AuthorsCode => vec![
                ("bo", "length_scale", Float(20.0)),
                ("bo", "lbfgsb_starts", Str("random-only".into())),
                ("bo", "lbfgsb_unconverged", Str("drop".into())),
                ("evolution", "genome_sigma", Float(0.2)),
                ("evolution", "body_mutation", Str("retry-each".into())),
                ("sensing", "direction_encoding", Str("one-zero".into())),
                ("sensing", "velocity_scale", Float(0.3)),
                ("sensing", "touch_tolerance", Float(0.0005)),
                ("sensing", "area_mode", Str("edges".into())),
                ("episode", "placement", Str("grid".into())),
                ("world", "merge_diagonal_corners", Boolean(false)),
                ("terrain", "flat_start", Integer(11)),
                ("ddpg", "optimise", Str("weights".into())),
                ("ddpg", "batch_draw", Str("per-transition".into())),
                ("ddpg", "transition_steps", Integer(4)),
                ("learn", "shared_generation_rng", Boolean(true)),
            ],
        }
    }

    /// Sets every field of the profile that the scenario table does not set itself.
    pub(super) fn fill(self, table: &mut toml::Table) {
        for (section, key, value) in self.values() {
            let t = table
                .entry(section)
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let Some(t) = t.as_table_mut() {
                t.entry(key).or_insert(value);
            }
        }
    }
}

/// Terrain-generator settings (section `[terrain]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainConfig {
    /// Leading flat columns of a rugged profile: the paper says 10, the authors' generator
    /// (`worlds/random_environment_creator.py:make`) makes 11.
    pub flat_start: usize,
}

impl Default for TerrainConfig {
    fn default() -> Self {
        TerrainConfig {
            flat_start: crate::terrain::FLAT_START,
        }
    }
}

/// World-topology settings (section `[world]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Whether two voxels that meet only at a corner (both cells beside that corner empty)
    /// share one corner mass there (default true, SPEC §2) or get one each (false, EvoGym's
    /// `ObjectCreator.cpp: read_object_from_array`, the authors' simulator).
    pub merge_diagonal_corners: bool,
}

impl Default for WorldConfig {
    fn default() -> Self {
        WorldConfig {
            merge_diagonal_corners: true,
        }
    }
}

/// Lifetime-learning settings common to both learners (section `[learn]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnConfig {
    /// Every robot of a generation gets the same learning stream, and every generation-0
    /// Lamarckian robot the same random first genome (default false). The authors'
    /// `learn.py: learn_individuals` pickles one generator into every robot's process, so all
    /// draw the same BO candidates and random starts.
    pub shared_generation_rng: bool,
}

/// Whether a value is its type's default (for `skip_serializing_if`).
pub(super) fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// Checks the reading fields of the top-level sections: `(table, field, message)`.
pub(super) fn validate_sections(s: &Scenario) -> Result<(), (&'static str, &'static str, String)> {
    let v = s.sensing.velocity_scale;
    if !(v > 0.0 && v.is_finite()) {
        return Err((
            "sensing",
            "velocity_scale",
            format!("is {v}, must be a number > 0 (m/s)"),
        ));
    }
    let t = s.sensing.touch_tolerance;
    if !(t >= 0.0 && t.is_finite()) {
        return Err((
            "sensing",
            "touch_tolerance",
            format!("is {t}, must be a number ≥ 0 (metres beyond the corner ball's surface)"),
        ));
    }
    let f = s.terrain.flat_start;
    let lo = crate::terrain::FLAT_START;
    let hi = crate::terrain::COLUMNS - 1;
    if !(lo..=hi).contains(&f) {
        return Err((
            "terrain",
            "flat_start",
            format!("is {f}, must be {lo} to {hi} (columns)"),
        ));
    }
    Ok(())
}

/// A section with an override table merged over it; the error names the offending key.
fn merged<T: Serialize + DeserializeOwned>(
    base: &T,
    over: &toml::Table,
) -> Result<T, (String, String)> {
    let mut table = toml::Table::try_from(base).map_err(|e| (String::new(), e.to_string()))?;
    // One key at a time first, so an error names its field.
    for (k, v) in over {
        let mut one = table.clone();
        one.insert(k.clone(), v.clone());
        if let Err(e) = T::deserialize(one) {
            return Err((k.clone(), e.to_string().trim_end().to_string()));
        }
    }
    table.extend(over.clone());
    T::deserialize(table).map_err(|e| (String::new(), e.to_string()))
}

/// The sections a condition may override, with their tables.
fn overrides(c: &Condition) -> [(&'static str, Option<&toml::Table>); 8] {
    [
        ("world", c.world.as_ref()),
        ("learn", c.learn.as_ref()),
        ("evolution", c.evolution.as_ref()),
        ("episode", c.episode.as_ref()),
        ("sensing", c.sensing.as_ref()),
        ("terrain", c.terrain.as_ref()),
        ("bo", c.bo.as_ref()),
        ("ddpg", c.ddpg.as_ref()),
    ]
}

/// Why a field makes no sense for a condition, if it does not.
fn misplaced(c: &Condition, section: &str, key: &str) -> Option<String> {
    let learner = match c.learner {
        LearnerKind::Bo => "bo",
        LearnerKind::Rl => "rl",
    };
    match (section, key) {
        ("bo", _) if c.learner != LearnerKind::Bo => Some(format!(
            "a `bo` override on a {learner} condition has no effect; it applies to BO conditions only"
        )),
        ("ddpg", _) if c.learner != LearnerKind::Rl => Some(format!(
            "a `ddpg` override on a {learner} condition has no effect; it applies to RL conditions only"
        )),
        ("terrain", _) if c.environment != EnvironmentKind::Rugged => {
            Some("applies to rugged conditions only".into())
        }
        ("sensing", "direction_encoding") if !c.sensor() => {
            Some("applies to bidirectional-sensor conditions only".into())
        }
        ("evolution", "population" | "generations") => {
            Some("must be the same for every condition; set it in the top-level [evolution]".into())
        }
        ("evolution", "genome_sigma") if c.inheritance != Inheritance::Darwinian => {
            Some("applies to Darwinian conditions only".into())
        }
        ("evolution", "inherited_samples")
            if c.inheritance != Inheritance::Lamarckian || c.learner != LearnerKind::Bo =>
        {
            Some("applies to Lamarckian BO conditions only".into())
        }
        _ => None,
    }
}

/// 1-based line of `key` in the `index`-th `[[condition]]`'s `[condition.section]`, else that
/// condition's header line, else 1.
fn condition_line(text: &str, index: usize, section: &str, key: &str) -> usize {
    let mut seen = 0usize;
    let mut header = None;
    let mut current = String::new();
    let want = if section.is_empty() {
        "condition".to_string()
    } else {
        format!("condition.{section}")
    };
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with("[[condition]]") {
            seen += 1;
            current = "condition".into();
            if seen == index + 1 {
                header = Some(i + 1);
            }
            continue;
        }
        if line.starts_with('[') {
            current = line
                .trim_matches(|c| c == '[' || c == ']')
                .trim()
                .to_string();
            continue;
        }
        if seen == index + 1
            && current == want
            && let Some((k, _)) = line.split_once('=')
            && k.trim() == key
        {
            return i + 1;
        }
    }
    header.unwrap_or(1)
}

/// Checks every condition's overrides: each key exists, has a valid value, and makes sense
/// for the condition; the merged scenario passes the same checks as the top level.
pub(super) fn validate_overrides(
    s: &Scenario,
    text: &str,
    origin: &str,
) -> Result<(), ScenarioError> {
    for (ci, c) in s.conditions.iter().enumerate() {
        let err = |section: &str, key: &str, message: String| ScenarioError::Invalid {
            path: origin.to_string(),
            line: condition_line(text, ci, section, key),
            field: if key.is_empty() {
                format!("condition.{section}")
            } else {
                format!("condition.{section}.{key}")
            },
            message: format!("condition {}: {message}", c.name()),
        };
        if let Some(label) = &c.label
            && (label.is_empty()
                || !label
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_' || ch == '.'))
        {
            return Err(ScenarioError::Invalid {
                path: origin.to_string(),
                line: condition_line(text, ci, "", "label"),
                field: "condition.label".into(),
                message: format!(
                    "is {label:?}, must be non-empty letters, digits, `-`, `_` or `.`"
                ),
            });
        }
        for (section, table) in overrides(c) {
            let Some(table) = table else { continue };
            for key in table.keys() {
                if let Some(m) = misplaced(c, section, key) {
                    return Err(err(section, key, m));
                }
            }
            let result = match section {
                "evolution" => merged(&s.evolution, table).map(|_| ()),
                "episode" => merged(&s.episode, table).map(|_| ()),
                "sensing" => merged(&s.sensing, table).map(|_| ()),
                "terrain" => merged(&s.terrain, table).map(|_| ()),
                "bo" => merged(&s.bo, table).map(|_| ()),
                "learn" => merged(&s.learn, table).map(|_| ()),
                "world" => merged(&s.world, table).map(|_| ()),
                _ => merged(&s.ddpg, table).map(|_| ()),
            };
            result.map_err(|(key, m)| err(section, &key, m))?;
        }
        // The merged scenario must pass the top-level checks (ranges of every value).
        let mut lone = s.for_condition(c);
        lone.conditions = vec![c.without_overrides()];
        lone.validate(text, origin).map_err(|e| match e {
            ScenarioError::Invalid { field, message, .. } => {
                let (section, key) = field.split_once('.').unwrap_or(("", field.as_str()));
                err(section, key, message)
            }
            other => other,
        })?;
    }
    Ok(())
}

impl Scenario {
    /// The scenario as one condition sees it: its override sections merged over the
    /// top-level ones (the profile is already resolved into both). A condition without
    /// overrides gets the scenario unchanged.
    pub fn for_condition(&self, c: &Condition) -> Scenario {
        let mut s = self.clone();
        let apply = |what: Result<(), (String, String)>| {
            what.unwrap_or_else(|(k, m)| {
                panic!(
                    "override {k} of condition {} was validated when parsed: {m}",
                    c.name()
                )
            })
        };
        if let Some(t) = &c.evolution {
            apply(merged(&self.evolution, t).map(|v| s.evolution = v));
        }
        if let Some(t) = &c.episode {
            apply(merged(&self.episode, t).map(|v| s.episode = v));
        }
        if let Some(t) = &c.sensing {
            apply(merged(&self.sensing, t).map(|v| s.sensing = v));
        }
        if let Some(t) = &c.terrain {
            apply(merged(&self.terrain, t).map(|v| s.terrain = v));
        }
        if let Some(t) = &c.bo {
            apply(merged(&self.bo, t).map(|v| s.bo = v));
        }
        if let Some(t) = &c.ddpg {
            apply(merged(&self.ddpg, t).map(|v| s.ddpg = v));
        }
        if let Some(t) = &c.learn {
            apply(merged(&self.learn, t).map(|v| s.learn = v));
        }
        if let Some(t) = &c.world {
            apply(merged(&self.world, t).map(|v| s.world = v));
        }
        s
    }

    /// Every field whose value differs from the paper-text default, as `section.field =
    /// value` (top level), then `condition NAME: section.field = value` for each condition's
    /// overrides that differ from the top level. This is what `lamarck check` prints.
    pub fn differences_from_paper(&self) -> Vec<String> {
        let paper = Scenario {
            profile: None,
            evolution: Default::default(),
            episode: Default::default(),
            bo: Default::default(),
            ddpg: Default::default(),
            sensing: Default::default(),
            terrain: Default::default(),
            learn: Default::default(),
            world: Default::default(),
            ..self.clone()
        };
        let mut out = section_differences(&paper, self, "", "paper text");
        for c in &self.conditions {
            out.extend(section_differences(
                self,
                &self.for_condition(c),
                &format!("condition {}: ", c.name()),
                "scenario",
            ));
        }
        out
    }
}

fn section_differences(
    base: &Scenario,
    s: &Scenario,
    prefix: &str,
    base_name: &str,
) -> Vec<String> {
    fn flat<T: Serialize>(v: &T) -> toml::Table {
        toml::Table::try_from(v).unwrap_or_default()
    }
    // `body_mutation` is left out of the serialised form at its default: put it back.
    let evolution = |e: &super::EvolutionConfig| {
        let mut t = flat(e);
        if let Ok(v) = toml::Value::try_from(e.body_mutation) {
            t.insert("body_mutation".into(), v);
        }
        t
    };
    // So are the BO and DDPG reading fields.
    let bo = |b: &crate::learn::bo::BoConfig| {
        let mut t = flat(b);
        if let Ok(v) = toml::Value::try_from(b.lbfgsb_starts) {
            t.insert("lbfgsb_starts".into(), v);
        }
        if let Ok(v) = toml::Value::try_from(b.lbfgsb_unconverged) {
            t.insert("lbfgsb_unconverged".into(), v);
        }
        t
    };
    // And the episode and sensing ones.
    let episode = |x: &super::EpisodeConfig| {
        let mut t = flat(x);
        if let Ok(v) = toml::Value::try_from(x.placement) {
            t.insert("placement".into(), v);
        }
        t
    };
    let sensing = |x: &crate::episode::Sensing| {
        let mut t = flat(x);
        t.insert(
            "touch_tolerance".into(),
            toml::Value::Float(x.touch_tolerance),
        );
        if let Ok(v) = toml::Value::try_from(x.area_mode) {
            t.insert("area_mode".into(), v);
        }
        t
    };
    let ddpg = |d: &crate::learn::ddpg::DdpgConfig| {
        let mut t = flat(d);
        if let Ok(v) = toml::Value::try_from(d.optimise) {
            t.insert("optimise".into(), v);
        }
        if let Ok(v) = toml::Value::try_from(d.batch_draw) {
            t.insert("batch_draw".into(), v);
        }
        t
    };
    // Unset `transition_steps` is the whole control period (of `s`, so a changed period alone
    // is not also reported as a changed window): show it as that number.
    let ddpg_of = |sc: &Scenario| {
        let mut t = ddpg(&sc.ddpg);
        let k = sc.ddpg.transition_steps.unwrap_or(s.episode.control_every);
        t.insert("transition_steps".into(), toml::Value::Integer(k as i64));
        t
    };
    let pairs = [
        (
            "evolution",
            evolution(&base.evolution),
            evolution(&s.evolution),
        ),
        ("episode", episode(&base.episode), episode(&s.episode)),
        ("sensing", sensing(&base.sensing), sensing(&s.sensing)),
        ("terrain", flat(&base.terrain), flat(&s.terrain)),
        ("bo", bo(&base.bo), bo(&s.bo)),
        ("ddpg", ddpg_of(base), ddpg_of(s)),
        ("learn", flat(&base.learn), flat(&s.learn)),
        ("world", flat(&base.world), flat(&s.world)),
    ];
    let mut out = Vec::new();
    for (section, b, v) in pairs {
        // Fields at their default may be left out of the serialised form: compare by key.
        let mut keys: Vec<&String> = b.keys().chain(v.keys()).collect();
        keys.sort();
        keys.dedup();
        for k in keys {
            if b.get(k) != v.get(k) {
                let show = |x: Option<&toml::Value>| {
                    x.map(|x| x.to_string())
                        .unwrap_or_else(|| "(unset)".to_string())
                };
                out.push(format!(
                    "{prefix}{section}.{k} = {} ({base_name}: {})",
                    show(v.get(k)),
                    show(b.get(k))
                ));
            }
        }
    }
    out
}
