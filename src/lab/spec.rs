//! The sweep file format (TOML): one scenario, the values to try, the metrics to report.
//!
//! A run is the scenario's own TOML document with some of its values replaced, then read by
//! [`Scenario::from_toml_str`] as if a user had written it, so that a swept value meets the
//! same checks (and the same messages) as one written in a scenario file. Depends on the
//! scenario format and the parameter declaration only.

use super::metrics::{Metric, MetricKind};
use crate::params::{ParamSet, index_of};
use crate::scenario::{COLUMNS, Location, Scenario, ScenarioError, SourceText};
use rand::{RngExt, SeedableRng};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// A validated sweep: the scenario document and every run's values.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The sweep file's name, for messages.
    pub origin: String,
    /// The scenario file, as the sweep names it (relative to the sweep file).
    pub scenario_path: PathBuf,
    scenario_origin: String,
    document: toml::Table,
    /// The keys that vary, in column order: the grid's, then the random draws'.
    pub keys: Vec<String>,
    /// Each run's values, one per key.
    pub runs: Vec<Vec<toml::Value>>,
    /// The metrics, in column order.
    pub metrics: Vec<(String, Metric)>,
    /// The plots to draw.
    pub plots: Vec<PlotSpec>,
    /// Whether each run's trace and plot are written too.
    pub traces: bool,
}

/// One plot of a metric against a varied key.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotSpec {
    /// The varied key along x (its values must be numbers).
    pub x: String,
    /// The metric along y.
    pub y: String,
    /// A varied key whose values each get a line of their own.
    pub series: Option<String>,
    /// The SVG's file name in the output folder (default `Y_vs_X.svg`).
    pub file: Option<String>,
}

/// Why a sweep file is not valid.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Something in the sweep file is wrong.
    #[error("{origin}: {message}")]
    Invalid {
        /// The sweep file (and line and column, when known).
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// The scenario itself is not valid.
    #[error(transparent)]
    Scenario(Box<ScenarioError>),
    /// A run's values make a scenario that is not valid.
    #[error("{origin}: run {run} ({values}): {}", reason(.source))]
    Run {
        /// The sweep file.
        origin: String,
        /// The run's number.
        run: usize,
        /// The run's values, `key = value, …`.
        values: String,
        /// What the scenario reader said.
        source: Box<ScenarioError>,
    },
}

impl From<ScenarioError> for SpecError {
    fn from(e: ScenarioError) -> SpecError {
        SpecError::Scenario(Box::new(e))
    }
}

/// What the scenario reader said of a run, without the place in the run's generated text.
fn reason(e: &ScenarioError) -> String {
    match e {
        ScenarioError::Invalid { message, .. } => message.clone(),
        other => other.to_string(),
    }
}

/// Most runs a sweep may ask for: far beyond any study, and few enough to be listed.
pub const MAX_RUNS: usize = 1_000_000;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    scenario: String,
    #[serde(default)]
    grid: toml::Table,
    random: Option<RawRandom>,
    metrics: BTreeMap<String, RawMetric>,
    #[serde(default)]
    plot: Vec<PlotSpec>,
    #[serde(default)]
    traces: bool,
}

#[derive(Deserialize)]
struct RawRandom {
    count: usize,
    seed: u64,
    #[serde(flatten)]
    draws: BTreeMap<String, toml::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMetric {
    kind: MetricKind,
    column: Option<String>,
    t_s: Option<f64>,
    from_s: Option<f64>,
    to_s: Option<f64>,
    radius_m: Option<f64>,
}

/// How one random key is drawn.
#[derive(Clone, Debug)]
enum Draw {
    Uniform(f64, f64),
    Int(i64, i64),
    Choice(Vec<toml::Value>),
}

impl Sweep {
    /// Reads the sweep at `path` and the scenario it names.
    pub fn from_path(path: &Path) -> Result<Sweep, SpecError> {
        let read = |p: &Path| {
            crate::textfile::read(p).map_err(|source| SpecError::Read {
                path: p.to_path_buf(),
                source,
            })
        };
        let text = read(path)?;
        let origin = path.display().to_string();
        let scenario_rel = scenario_of(&text, &origin)?;
        let scenario_path = path.parent().unwrap_or(Path::new("")).join(&scenario_rel);
        let scenario_text = read(&scenario_path)?;
        Sweep::from_texts(
            &text,
            &origin,
            &scenario_text,
            &scenario_path.display().to_string(),
        )
    }

    /// A sweep from its text and its scenario's text (each named by its origin in
    /// messages): what a machine that has neither file is given.
    pub fn from_texts(
        text: &str,
        origin: &str,
        scenario_text: &str,
        scenario_origin: &str,
    ) -> Result<Sweep, SpecError> {
        let raw: RawSpec = toml::from_str(text).map_err(|e| invalid_at(text, origin, &e))?;
        // The scenario as written must be valid before any value of it is swept.
        Scenario::from_toml_str(scenario_text, scenario_origin)?
            .resolve_params(&ParamSet::headless())?;
        let document: toml::Table =
            toml::from_str(scenario_text).map_err(|e| SpecError::Invalid {
                origin: scenario_origin.to_string(),
                message: e.message().to_string(),
            })?;
        let bad = |message: String| SpecError::Invalid {
            origin: origin.to_string(),
            message,
        };

        let mut keys = Vec::new();
        let mut axes: Vec<Vec<toml::Value>> = Vec::new();
        for (key, values) in &raw.grid {
            let toml::Value::Array(values) = values else {
                return Err(bad(format!(
                    "grid.{key}: expected a list of values, as `{key} = [0.0, 0.1]`"
                )));
            };
            if values.is_empty() {
                return Err(bad(format!("grid.{key}: the list of values is empty")));
            }
            keys.push(canonical_key(key));
            axes.push(values.clone());
        }
        let mut draws = Vec::new();
        let (count, seed) = match &raw.random {
            None => (1, 0),
            Some(r) => {
                if r.count == 0 {
                    return Err(bad("random.count: must be at least 1".into()));
                }
                for (key, how) in &r.draws {
                    keys.push(canonical_key(key));
                    draws.push(draw_of(origin, key, how)?);
                }
                (r.count, r.seed)
            }
        };
        if let Some(dup) = keys
            .iter()
            .enumerate()
            .find_map(|(i, k)| keys[..i].contains(k).then_some(k))
        {
            return Err(bad(format!("{dup} is varied twice")));
        }
        let grid_points: usize = axes
            .iter()
            .map(Vec::len)
            .try_fold(1usize, |a, n| a.checked_mul(n))
            .unwrap_or(usize::MAX);
        let total = grid_points.saturating_mul(count);
        if total > MAX_RUNS {
            return Err(bad(format!("{total} runs asked for; at most {MAX_RUNS}")));
        }

        // The grid's points in order, the last key varying fastest; each point then takes
        // `count` draws, all from one seeded generator in run order, so the runs do not
        // depend on how they are later shared out.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut runs = Vec::with_capacity(total);
        for point in 0..grid_points {
            let mut rest = point;
            let mut values = vec![toml::Value::Integer(0); axes.len()];
            for (slot, axis) in values.iter_mut().zip(&axes).rev() {
                *slot = axis[rest % axis.len()].clone();
                rest /= axis.len();
            }
            for _ in 0..count {
                let mut run = values.clone();
                run.extend(draws.iter().map(|d| d.sample(&mut rng)));
                runs.push(run);
            }
        }

        let mut metrics = Vec::new();
        for (name, m) in raw.metrics {
            metrics.push((name.clone(), metric_of(origin, &name, m)?));
        }
        if metrics.is_empty() {
            return Err(bad(
                "[metrics] is empty: name at least one metric to report".into(),
            ));
        }
        for p in &raw.plot {
            for k in std::iter::once(&p.x).chain(&p.series) {
                if !keys.contains(&canonical_key(k)) {
                    return Err(bad(format!(
                        "plot: {k} is not a varied key (they are: {})",
                        keys.join(", ")
                    )));
                }
            }
            if !metrics.iter().any(|(n, _)| *n == p.y) {
                return Err(bad(format!("plot: {} is not a metric of [metrics]", p.y)));
            }
        }
        let plots = raw
            .plot
            .into_iter()
            .map(|p| PlotSpec {
                x: canonical_key(&p.x),
                series: p.series.as_deref().map(canonical_key),
                ..p
            })
            .collect();

        let sweep = Sweep {
            origin: origin.to_string(),
            scenario_path: PathBuf::from(raw.scenario),
            scenario_origin: scenario_origin.to_string(),
            document,
            keys,
            runs,
            metrics,
            plots,
            traces: raw.traces,
        };
        // Every run is read before any flies: a bad value fails the sweep at once.
        for run in 0..sweep.runs.len() {
            sweep.scenario(run)?;
        }
        Ok(sweep)
    }

    /// Run `run`'s scenario and its parameters (the defaults with its overrides).
    pub fn scenario(&self, run: usize) -> Result<(Scenario, ParamSet), SpecError> {
        let run_error = |source| SpecError::Run {
            origin: self.origin.clone(),
            run,
            values: self.describe(run),
            source: Box::new(source),
        };
        let text = self.scenario_text(run)?;
        let origin = format!("{} (run {run})", self.scenario_origin);
        let scenario = Scenario::from_toml_str(&text, &origin).map_err(run_error)?;
        let params = scenario
            .resolve_params(&ParamSet::headless())
            .map_err(run_error)?;
        Ok((scenario, params))
    }

    /// Run `run`'s scenario as a TOML document (what its trace folder keeps).
    pub fn scenario_text(&self, run: usize) -> Result<String, SpecError> {
        let mut doc = self.document.clone();
        for (key, value) in self.keys.iter().zip(&self.runs[run]) {
            set_path(&self.origin, &mut doc, key, value.clone())?;
        }
        Ok(toml::to_string(&doc).expect("a TOML table always serialises"))
    }

    /// `key = value, …` of run `run`.
    pub fn describe(&self, run: usize) -> String {
        self.keys
            .iter()
            .zip(&self.runs[run])
            .map(|(k, v)| format!("{k} = {}", Shown(v)))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// A TOML value as a table cell or a message shows it: strings bare.
pub struct Shown<'a>(pub &'a toml::Value);

impl fmt::Display for Shown<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            toml::Value::String(s) => f.write_str(s),
            toml::Value::Float(x) => write!(f, "{x}"),
            other => write!(f, "{other}"),
        }
    }
}

/// The `scenario = "…"` line alone, to find the scenario before the rest is read.
fn scenario_of(text: &str, origin: &str) -> Result<String, SpecError> {
    #[derive(Deserialize)]
    struct Only {
        scenario: Option<String>,
    }
    let only: Only = toml::from_str(text).map_err(|e| invalid_at(text, origin, &e))?;
    only.scenario.ok_or_else(|| SpecError::Invalid {
        origin: origin.to_string(),
        message: "missing `scenario = \"path/to/scenario.toml\"` (relative to this file)".into(),
    })
}

fn invalid_at(text: &str, origin: &str, e: &toml::de::Error) -> SpecError {
    let at = match e.span() {
        Some(span) => SourceText::new(origin, text).at(span.start),
        None => Location::file(origin),
    };
    SpecError::Invalid {
        origin: at.to_string(),
        message: e.message().trim_end().to_string(),
    }
}

/// Something wrong in the sweep file `origin`.
fn invalid(origin: &str, message: String) -> SpecError {
    SpecError::Invalid {
        origin: origin.to_string(),
        message,
    }
}

/// A bare parameter name (`SV_ASSIST_R`) stands for `params.SV_ASSIST_R`.
fn canonical_key(key: &str) -> String {
    if !key.contains('.') && index_of(key).is_some() {
        format!("params.{key}")
    } else {
        key.to_string()
    }
}

/// How `random.key = how` draws its values.
fn draw_of(origin: &str, key: &str, how: &toml::Value) -> Result<Draw, SpecError> {
    let bad = |message: String| invalid(origin, message);
    let expected = || {
        format!(
            "random.{key}: expected {{ uniform = [low, high] }}, {{ int = [low, high] }} or \
             {{ choice = [a, b, …] }}"
        )
    };
    let toml::Value::Table(t) = how else {
        return Err(bad(expected()));
    };
    let (kind, range) = match t.iter().next() {
        Some((k, v)) if t.len() == 1 => (k.as_str(), v),
        _ => return Err(bad(expected())),
    };
    let pair = |v: &toml::Value| -> Option<(f64, f64)> {
        let a = v.as_array()?;
        let num = |x: &toml::Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
        match a.as_slice() {
            [lo, hi] => Some((num(lo)?, num(hi)?)),
            _ => None,
        }
    };
    match kind {
        "uniform" => match pair(range) {
            Some((lo, hi)) if lo.is_finite() && hi.is_finite() && lo <= hi => {
                Ok(Draw::Uniform(lo, hi))
            }
            _ => Err(bad(format!(
                "random.{key}: uniform takes [low, high], two finite numbers, low ≤ high"
            ))),
        },
        "int" => match range.as_array().map(Vec::as_slice) {
            Some([toml::Value::Integer(lo), toml::Value::Integer(hi)]) if lo <= hi => {
                Ok(Draw::Int(*lo, *hi))
            }
            _ => Err(bad(format!(
                "random.{key}: int takes [low, high], two integers, low ≤ high"
            ))),
        },
        "choice" => match range.as_array() {
            Some(a) if !a.is_empty() => Ok(Draw::Choice(a.clone())),
            _ => Err(bad(format!(
                "random.{key}: choice takes a non-empty list of values"
            ))),
        },
        _ => Err(bad(expected())),
    }
}

impl Draw {
    fn sample(&self, rng: &mut rand_chacha::ChaCha8Rng) -> toml::Value {
        match self {
            Draw::Uniform(lo, hi) if lo == hi => toml::Value::Float(*lo),
            Draw::Uniform(lo, hi) => toml::Value::Float(rng.random_range(*lo..*hi)),
            Draw::Int(lo, hi) => toml::Value::Integer(rng.random_range(*lo..=*hi)),
            Draw::Choice(values) => values[rng.random_range(0..values.len())].clone(),
        }
    }
}

/// The metric `metrics.name` describes.
fn metric_of(origin: &str, name: &str, m: RawMetric) -> Result<Metric, SpecError> {
    let bad = |message: String| Err(invalid(origin, message));
    let column = match (&m.column, m.kind.needs_column()) {
        (Some(c), true) => match COLUMNS.iter().position(|x| x == c) {
            Some(i) if i + 1 < COLUMNS.len() => Some(i),
            _ => {
                return bad(format!(
                    "metrics.{name}: no trace column {c} (they are: {})",
                    COLUMNS[..COLUMNS.len() - 1].join(", ")
                ));
            }
        },
        (None, true) => return bad(format!("metrics.{name}: {} needs a column", m.kind)),
        (Some(_), false) => return bad(format!("metrics.{name}: {} takes no column", m.kind)),
        (None, false) => None,
    };
    let t_s = match (m.t_s, m.kind == MetricKind::At) {
        (Some(t), true) if t.is_finite() && t >= 0.0 => Some(t),
        (None, true) => {
            return bad(format!(
                "metrics.{name}: at needs t_s, the time to read the column at"
            ));
        }
        (Some(_), true) => return bad(format!("metrics.{name}: t_s must be a time ≥ 0")),
        (Some(_), false) => {
            return bad(format!(
                "metrics.{name}: only `at` takes t_s (use from_s and to_s)"
            ));
        }
        (None, false) => None,
    };
    let radius_m = match (m.radius_m, m.kind.needs_radius()) {
        (Some(r), true) if r.is_finite() && r > 0.0 => Some(r),
        (None, true) => {
            return bad(format!(
                "metrics.{name}: {} needs radius_m, the distance that counts as there",
                m.kind
            ));
        }
        (Some(_), true) => return bad(format!("metrics.{name}: radius_m must be a distance > 0")),
        (Some(_), false) => return bad(format!("metrics.{name}: {} takes no radius_m", m.kind)),
        (None, false) => None,
    };
    let from_s = m.from_s.unwrap_or(0.0);
    let to_s = m.to_s.unwrap_or(f64::INFINITY);
    if !(from_s >= 0.0 && to_s > from_s) || from_s.is_infinite() {
        return bad(format!(
            "metrics.{name}: from_s and to_s must be times with from_s < to_s"
        ));
    }
    Ok(Metric {
        kind: m.kind,
        column,
        t_s,
        from_s,
        to_s,
        radius_m,
    })
}

/// Puts `value` at the dotted `path` of `doc` (`event.1.plates.ep1_m`: the second event's
/// `plates` table), making the tables that are missing on the way.
fn set_path(
    origin: &str,
    doc: &mut toml::Table,
    path: &str,
    value: toml::Value,
) -> Result<(), SpecError> {
    let bad = |message: String| Err(invalid(origin, message));
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return bad(format!(
            "{path}: not a key path (write it as `table.key` or `event.0.key`)"
        ));
    }
    let (last, walk) = parts.split_last().expect("split gives at least one part");
    let mut at: &mut toml::Table = doc;
    let mut walk = walk.iter();
    while let Some(&part) = walk.next() {
        let entry = at
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        at = match entry {
            toml::Value::Table(t) => t,
            toml::Value::Array(items) => {
                let Some(&index) = walk.next() else {
                    return bad(format!(
                        "{path}: {part} is a list; name an item by its number, as `{part}.0.…`"
                    ));
                };
                let n = items.len();
                match index.parse::<usize>().ok().and_then(|k| items.get_mut(k)) {
                    Some(toml::Value::Table(t)) => t,
                    Some(_) => return bad(format!("{path}: {part}.{index} is not a table")),
                    None => {
                        return bad(format!(
                            "{path}: {part} has items 0 to {} (counted from 0), not {index}",
                            n.saturating_sub(1)
                        ));
                    }
                }
            }
            _ => return bad(format!("{path}: {part} is a value, not a table")),
        };
    }
    at.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENARIO: &str = "duration_s = 2\nmodel = \"paper\"\n[start]\naltitude_m = 10\n\
        [[event]]\nt_s = 0\nattitude = { roll_rad = 0.0, pitch_rad = 0.0 }\n\
        [[event]]\nt_s = 0.5\nplates = { ep1_m = 0.15 }\n";

    fn sweep(spec: &str) -> Result<Sweep, SpecError> {
        Sweep::from_texts(spec, "s.toml", SCENARIO, "sc.toml")
    }

    const METRICS: &str = "[metrics]\nroll = { kind = \"at\", column = \"roll_rad\", t_s = 2 }\n";

    #[test]
    fn a_grid_runs_every_point_with_the_last_key_fastest() {
        let s = sweep(&format!(
            "scenario = \"sc.toml\"\n[grid]\n\"event.1.plates.ep1_m\" = [0.0, 0.1]\n\
             SIM_GUST_STD = [0, 1, 2]\n{METRICS}"
        ))
        .unwrap();
        // The grid's keys in the order of their names as written (capitals first).
        assert_eq!(s.keys, ["params.SIM_GUST_STD", "event.1.plates.ep1_m"]);
        assert_eq!(s.runs.len(), 6);
        assert_eq!(
            s.describe(3),
            "params.SIM_GUST_STD = 1, event.1.plates.ep1_m = 0.1"
        );
        let (scenario, params) = s.scenario(3).unwrap();
        assert_eq!(
            scenario.events[1].action,
            crate::scenario::EventAction::Plates {
                ep1_m: Some(0.1),
                ep2_m: None
            }
        );
        assert_eq!(params.gust_std, 1.0);
    }

    #[test]
    fn random_draws_are_the_seeds_and_nothing_else() {
        let spec = |seed| {
            format!(
                "scenario = \"sc.toml\"\n[random]\ncount = 5\nseed = {seed}\n\
                 SIM_SEED = {{ int = [1, 1000] }}\n\"start.altitude_m\" = {{ uniform = [5, 20] }}\n{METRICS}"
            )
        };
        let a = sweep(&spec(3)).unwrap();
        assert_eq!(a.runs, sweep(&spec(3)).unwrap().runs);
        assert_ne!(a.runs, sweep(&spec(4)).unwrap().runs);
        for run in &a.runs {
            let alt = run[1].as_float().unwrap();
            assert!((5.0..20.0).contains(&alt), "{alt}");
        }
    }

    #[test]
    fn a_bad_value_names_its_run_and_the_scenario_readers_reason() {
        let e = sweep(&format!(
            "scenario = \"sc.toml\"\n[grid]\n\"event.1.plates.ep1_m\" = [0.1, 0.5]\n{METRICS}"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("s.toml: run 1 (event.1.plates.ep1_m = 0.5): "),
            "{e}"
        );
        assert!(e.contains("SV_PLATE_TRAVEL"), "{e}");
        let e = sweep(&format!(
            "scenario = \"sc.toml\"\n[grid]\n\"event.7.t_s\" = [1]\n{METRICS}"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("event has items 0 to 1 (counted from 0), not 7"),
            "{e}"
        );
        let e =
            sweep("scenario = \"sc.toml\"\n[metrics]\nr = { kind = \"mean\", column = \"rol\" }\n")
                .unwrap_err()
                .to_string();
        assert!(e.contains("no trace column rol"), "{e}");
        let e = sweep("scenario = \"sc.toml\"\nmetric = 1\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("s.toml:2:1: unknown field `metric`"), "{e}");
    }
}
