//! The scenario file format (TOML): parsing, validation and the typed [`Scenario`].
//!
//! Parsing keeps the byte span of every value that a later check may reject, so that each
//! error names its `file:line:column`. Depends on the parameter declaration and the control
//! setpoint types only; knows nothing of the runner or of output files.

use super::raw::*;
use super::rules;
use super::trace::{DECIMALS, MAX_DECIMALS, step_at_or_after};
use super::{Location, ScenarioError};
use crate::control::PlateMode;
use crate::model::Variant;
use crate::params::{ParamFileError, ParamSet, ParamValue, index_of, parse_lines};
use std::ops::Range;
use toml::Spanned;

/// Rows per second written when the file does not say.
pub const DEFAULT_OUTPUT_RATE_HZ: f64 = 50.0;

/// The longest run a scenario may ask for, s (about 32 years): far beyond any flight, and
/// short enough that every step's time, a whole number of steps times the step, is exact.
pub const MAX_DURATION_S: f64 = 1e9;

/// A validated scenario: where the vehicle starts, what it is told and when.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Name used in messages (usually the file's path).
    pub origin: String,
    /// Simulated time to run, s.
    pub duration_s: f64,
    /// Where `duration_s` is written.
    pub duration_at: Location,
    /// Trace rows per second, Hz.
    pub output_rate_hz: f64,
    /// Where `output_rate_hz` is written (the file, when it is left at its default).
    pub output_rate_at: Location,
    /// Decimal places of the trace's reals (0 to [`MAX_DECIMALS`]).
    pub output_decimals: u32,
    /// Plant variant, overriding `SIM_MODEL` when given.
    pub model: Option<Variant>,
    /// Parameter overrides from the `[params]` table, applied in name order.
    pub params: Vec<ParamOverride>,
    /// Initial state.
    pub start: Start,
    /// Events in time order.
    pub events: Vec<Event>,
    /// The file's text, for the snippets of errors found once the parameters are known.
    text: String,
}

/// One `NAME = value` line of the `[params]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamOverride {
    /// Parameter name, as declared in `params/`.
    pub name: String,
    /// Value as written (checked against the declaration when the scenario is run).
    pub value: ParamValue,
    /// Where the value is written.
    pub at: Location,
}

/// The initial state of the vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct Start {
    /// Altitude above home, m; 0 = resting on the ground.
    pub altitude_m: f64,
    /// North of home, m.
    pub north_m: f64,
    /// East of home, m.
    pub east_m: f64,
    /// Heading, rad (positive clockwise seen from above).
    pub yaw_rad: f64,
    /// EP1 and EP2 positions at the start, m (also their initial setpoints).
    pub plates_m: [f64; 2],
    /// Where each plate's position is written (or the `[start]` table), for the travel check.
    pub plates_at: [Location; 2],
}

impl Start {
    /// A start given in code rather than in a file (its locations name `origin`).
    pub fn new(
        north_m: f64,
        east_m: f64,
        altitude_m: f64,
        yaw_rad: f64,
        plates_m: [f64; 2],
        origin: &str,
    ) -> Start {
        Start {
            altitude_m,
            north_m,
            east_m,
            yaw_rad,
            plates_m,
            plates_at: [Location::file(origin), Location::file(origin)],
        }
    }
}

impl Default for Start {
    /// On the ground at home, heading north, the plates centred.
    fn default() -> Start {
        Start::new(0.0, 0.0, 0.0, 0.0, [0.0; 2], "start")
    }
}

/// Something that happens to the vehicle at a given time.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Time, s; applied at the first step whose start time is at or after it.
    pub t_s: f64,
    /// What happens.
    pub action: EventAction,
    /// Where the action is written.
    pub at: Location,
    /// Where its time is written.
    pub t_at: Location,
}

/// What an event tells the vehicle to fly from its time on (and what a program applies to a
/// `lab::Sim`); not to be confused with the failsafe's action (`vehicle::failsafe::Action`).
#[derive(Clone, Debug, PartialEq)]
pub enum EventAction {
    /// Hold a roll and pitch angle (the position loop is off, the vehicle drifts), rad.
    Attitude {
        /// Roll setpoint, rad (positive = right side down).
        roll_rad: f64,
        /// Pitch setpoint, rad (positive = nose up).
        pitch_rad: f64,
    },
    /// Fly roll and pitch body rates, rad/s (the attitude target integrates them); not
    /// written in scenario files, flown from the Python package.
    Rates {
        /// Roll rate, rad/s.
        roll_radps: f64,
        /// Pitch rate, rad/s.
        pitch_radps: f64,
    },
    /// Go to and hold a horizontal position; a missing axis keeps its last target, m.
    Position {
        /// North target, m.
        north_m: Option<f64>,
        /// East target, m.
        east_m: Option<f64>,
    },
    /// Fly a horizontal velocity, m/s.
    Velocity {
        /// North velocity, m/s.
        north_mps: f64,
        /// East velocity, m/s.
        east_mps: f64,
    },
    /// Hold an altitude above home, m.
    Altitude(f64),
    /// Fly a climb rate, m/s (positive up).
    ClimbRate(f64),
    /// Command each motor's collective thrust directly, N (no tilt compensation); not
    /// written in scenario files, flown from the Python package.
    Collective(f64),
    /// Hold a heading, rad.
    Yaw(f64),
    /// Turn at a yaw rate, rad/s.
    YawRate(f64),
    /// Move the plates to these setpoints and switch to manual plate mode; a missing plate
    /// keeps its setpoint, m.
    Plates {
        /// EP1 setpoint, m.
        ep1_m: Option<f64>,
        /// EP2 setpoint, m.
        ep2_m: Option<f64>,
    },
    /// Switch the plate mode.
    PlateMode(PlateMode),
    /// Open loop from now on: these motor thrusts, N (motors 1 front, 2 right, 3 rear, 4 left).
    Thrusts([f64; 4]),
    /// Open loop from now on: T_i = mean_i + amplitude_i·sin(2π·f·(t − t_event) + phase_i).
    ThrustsSine {
        /// Mean thrust per motor, N.
        mean_n: [f64; 4],
        /// Amplitude per motor, N.
        amplitude_n: [f64; 4],
        /// Frequency, Hz.
        freq_hz: f64,
        /// Phase per motor, rad.
        phase_rad: [f64; 4],
    },
    /// Give the motors back to the controller (its integrators restart from zero).
    ClosedLoop,
}

impl Scenario {
    /// Parses and checks a scenario written in TOML; `origin` names it in error messages
    /// (`origin:line:column: what is wrong`).
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        let src = SourceText::new(origin, text);
        let raw: RawScenario = toml::from_str(text).map_err(|e| {
            let mut message = plain_types(e.message());
            match e.span() {
                Some(span) => {
                    if text[span.clone()].trim_start().starts_with("[event]") {
                        message.push_str(
                            "; each event is a table of its own, written [[event]] (two brackets)",
                        );
                    }
                    src.error(span, message)
                }
                None => ScenarioError::Invalid {
                    at: Location::file(origin),
                    message,
                },
            }
        })?;

        let duration_s = finite(&src, &raw.duration_s, "duration_s")?;
        if duration_s <= 0.0 {
            return Err(src.error(
                raw.duration_s.span(),
                format!("duration_s must be positive, got {duration_s}"),
            ));
        }
        if duration_s > MAX_DURATION_S {
            return Err(src.error(
                raw.duration_s.span(),
                format!(
                    "duration_s must be at most {MAX_DURATION_S:e} s (about 32 years), got \
                     {duration_s}"
                ),
            ));
        }
        let output_rate_at = raw
            .output_rate_hz
            .as_ref()
            .map_or_else(|| Location::file(origin), |v| src.at(v.span().start));
        let output_rate_hz = match &raw.output_rate_hz {
            None => DEFAULT_OUTPUT_RATE_HZ,
            Some(v) => {
                let hz = finite(&src, v, "output_rate_hz")?;
                if hz <= 0.0 {
                    return Err(src.error(
                        v.span(),
                        format!("output_rate_hz must be positive, got {hz}"),
                    ));
                }
                hz
            }
        };

        let max = MAX_DECIMALS;
        let output_decimals = match &raw.output_decimals {
            None => DECIMALS,
            Some(v) => match u32::try_from(*v.get_ref()) {
                Ok(d) if d <= max => d,
                _ => {
                    return Err(src.error(
                        v.span(),
                        format!(
                            "output_decimals must be a whole number from 0 to {max}, got {}",
                            v.get_ref()
                        ),
                    ));
                }
            },
        };

        let mut params = Vec::with_capacity(raw.params.len());
        for (key, value) in &raw.params {
            params.push(param_override(&src, key, value)?);
        }

        let model = match &raw.model {
            None => None,
            Some(m) => Some(one_of(&src, m, "model", &rules::MODELS)?),
        };
        if let (Some(model), Some(p)) = (model, params.iter().find(|p| p.name == "SIM_MODEL"))
            && p.value.as_f64() != f64::from(model.index())
        {
            return Err(ScenarioError::Invalid {
                at: p.at.clone(),
                message: format!(
                    "{}{}",
                    rules::model_contradiction(&p.value.to_string(), model),
                    snippet_at(text, &p.at)
                ),
            });
        }

        let start = match &raw.start {
            None => Start::new(0.0, 0.0, 0.0, 0.0, [0.0; 2], origin),
            Some(s) => start(&src, s)?,
        };

        let mut events = Vec::with_capacity(raw.event.len());
        let mut last_t = 0.0;
        for ev in &raw.event {
            let t_s = finite(&src, &ev.get_ref().t_s, "t_s")?;
            let t_span = ev.get_ref().t_s.span();
            if t_s < 0.0 {
                return Err(src.error(t_span, format!("t_s must not be negative, got {t_s}")));
            }
            if t_s < last_t {
                return Err(src.error(
                    t_span,
                    format!(
                        "events must be in time order: t_s = {t_s} comes after an event at t_s = {last_t}"
                    ),
                ));
            }
            if t_s > duration_s {
                return Err(src.error(
                    t_span,
                    format!(
                        "t_s = {t_s} is past the end of the scenario (duration_s = {duration_s})"
                    ),
                ));
            }
            last_t = t_s;
            events.push(event(&src, ev, t_s)?);
        }

        Ok(Scenario {
            origin: origin.to_string(),
            duration_s,
            duration_at: src.span(raw.duration_s.span()),
            output_rate_hz,
            output_rate_at,
            output_decimals,
            model,
            params,
            start,
            events,
            text: text.to_string(),
        })
    }

    /// `base` with this scenario's `[params]` and `model` applied, after checking every value
    /// against the parameter declaration and every commanded thrust and plate position
    /// against the resulting limits.
    pub fn resolve_params(&self, base: &ParamSet) -> Result<ParamSet, ScenarioError> {
        self.resolve(base).map_err(|e| match e {
            ScenarioError::Invalid { at, mut message } => {
                message.push_str(&snippet_at(&self.text, &at));
                ScenarioError::Invalid { at, message }
            }
            other => other,
        })
    }

    /// [`Scenario::resolve_params`], its errors without their snippets.
    fn resolve(&self, base: &ParamSet) -> Result<ParamSet, ScenarioError> {
        let mut p = base.clone();
        for o in &self.params {
            p.set_by_name(&o.name, o.value)
                .map_err(|e| ScenarioError::Invalid {
                    at: o.at.clone(),
                    message: e.to_string(),
                })?;
        }
        if let Some(model) = self.model {
            p.model = match model {
                Variant::Paper => 0,
                Variant::Multibody => 1,
            };
        }
        if let Some(c) = p.conflict() {
            // Only [params] can bring one in: the --params file was checked on its own.
            let at = self
                .params
                .iter()
                .filter(|o| c.names().contains(&o.name.as_str()))
                .max_by_key(|o| o.at.line())
                .map_or_else(|| Location::file(&self.origin), |o| o.at.clone());
            return Err(ScenarioError::Invalid {
                at,
                message: c.to_string(),
            });
        }
        let rate = f64::from(p.rate_hz);
        if self.output_rate_hz > rate {
            return Err(ScenarioError::Invalid {
                at: self.output_rate_at.clone(),
                message: format!(
                    "output_rate_hz = {} is faster than the simulation (SIM_RATE_HZ = {rate})",
                    self.output_rate_hz
                ),
            });
        }
        self.check_timing(rate)?;
        let travel = p.plate_travel;
        let plate_check = |at: &Location, r: f64| {
            rules::plate(r, travel).map_err(|e| ScenarioError::Invalid {
                at: at.clone(),
                message: e.to_string(),
            })
        };
        for (r, at) in self.start.plates_m.iter().zip(&self.start.plates_at) {
            plate_check(at, *r)?;
        }
        let (lo, hi) = (p.thrust_min, p.thrust_max);
        let thrust_check = |at: &Location, what: &str, motor: usize, t: f64| {
            rules::thrust(what, motor, t, (lo, hi)).map_err(|e| ScenarioError::Invalid {
                at: at.clone(),
                message: e.to_string(),
            })
        };
        for ev in &self.events {
            match &ev.action {
                EventAction::Plates { ep1_m, ep2_m } => {
                    for r in [ep1_m, ep2_m].into_iter().flatten() {
                        plate_check(&ev.at, *r)?;
                    }
                }
                EventAction::Thrusts(t) => {
                    for (i, &t) in t.iter().enumerate() {
                        thrust_check(&ev.at, "thrusts_n", i, t)?;
                    }
                }
                EventAction::ThrustsSine {
                    mean_n,
                    amplitude_n,
                    ..
                } => {
                    for i in 0..4 {
                        let a = amplitude_n[i].abs();
                        thrust_check(&ev.at, "thrusts_sine", i, mean_n[i] - a)?;
                        thrust_check(&ev.at, "thrusts_sine", i, mean_n[i] + a)?;
                    }
                }
                _ => {}
            }
        }
        Ok(p)
    }

    /// Checks the times against the simulation's steps at `rate` Hz: the run must have a
    /// step, every event a step that applies it, and the rows an even spacing.
    fn check_timing(&self, rate: f64) -> Result<(), ScenarioError> {
        let invalid = |at: &Location, message: String| ScenarioError::Invalid {
            at: at.clone(),
            message,
        };
        let steps = step_at_or_after(self.duration_s, rate);
        if steps == 0 {
            return Err(invalid(
                &self.duration_at,
                format!(
                    "duration_s = {} is shorter than one step (1/SIM_RATE_HZ = {} s)",
                    self.duration_s,
                    1.0 / rate
                ),
            ));
        }
        // An event applies before the first step that starts at or after its time.
        let last_start = (steps - 1) as f64 / rate;
        if let Some(ev) = self
            .events
            .iter()
            .find(|e| step_at_or_after(e.t_s, rate) >= steps)
        {
            return Err(invalid(
                &ev.t_at,
                format!(
                    "t_s = {} comes after the run's last step starts (at {last_start} s), so \
                     nothing would apply it; end the run later or move the event earlier",
                    ev.t_s
                ),
            ));
        }
        let per_row = rate / self.output_rate_hz;
        // Whole, to the rounding of a decimal rate: the rows then come every
        // `trace::steps_per_row` steps.
        if (per_row - per_row.round()).abs() > 1e-9 * per_row {
            // SIM_RATE_HZ is an integer parameter.
            let whole = rate as u32;
            let divisors: Vec<String> = (1..=whole)
                .filter(|n| whole.is_multiple_of(*n))
                .map(|n| (whole / n).to_string())
                .take(6)
                .collect();
            return Err(invalid(
                &self.output_rate_at,
                format!(
                    "output_rate_hz = {} does not divide SIM_RATE_HZ = {rate} into whole steps, \
                     so the rows would be unevenly spaced; use a rate that does ({}, …)",
                    self.output_rate_hz,
                    divisors.join(", ")
                ),
            ));
        }
        Ok(())
    }

    /// Checks a `--params` file's text against the scenario: a `SIM_MODEL` line that says
    /// another model than the scenario's `model` is an error of that line, as the same
    /// contradiction in `[params]` is, rather than a value the scenario silently overrides.
    pub fn check_overlay(&self, text: &str) -> Result<(), ParamFileError> {
        let Some(model) = self.model else {
            return Ok(());
        };
        let Some(sim_model) = index_of("SIM_MODEL") else {
            return Ok(());
        };
        let wanted = f64::from(model.index());
        for (line, index, value) in parse_lines(text)? {
            if index == sim_model && value.as_f64() != wanted {
                return Err(ParamFileError {
                    line,
                    reason: format!(
                        "SIM_MODEL {value} contradicts model = \"{}\" in {}; give only one of them",
                        rules::model_name(model),
                        self.origin
                    ),
                });
            }
        }
        Ok(())
    }
}

fn param_override(
    src: &SourceText,
    key: &Spanned<String>,
    value: &Spanned<toml::Value>,
) -> Result<ParamOverride, ScenarioError> {
    let name = key.get_ref();
    if index_of(name).is_none() {
        return Err(src.error(
            key.span(),
            format!("unknown parameter '{name}' in [params] (`svquad params` lists them all)"),
        ));
    }
    let v = match value.get_ref() {
        toml::Value::Integer(i) => match i32::try_from(*i) {
            Ok(i) => ParamValue::Int(i),
            Err(_) => ParamValue::Real(*i as f64),
        },
        toml::Value::Float(f) => ParamValue::Real(*f),
        other => {
            return Err(src.error(
                value.span(),
                format!("{name}: expected a number, found {}", other.type_str()),
            ));
        }
    };
    Ok(ParamOverride {
        name: name.clone(),
        value: v,
        at: src.span(value.span()),
    })
}

fn start(src: &SourceText, s: &Spanned<RawStart>) -> Result<Start, ScenarioError> {
    let r = s.get_ref();
    let opt = |v: &Option<Spanned<f64>>, what: &str| -> Result<f64, ScenarioError> {
        v.as_ref().map_or(Ok(0.0), |v| finite(src, v, what))
    };
    let on_ground = r.on_ground.as_ref().map(|b| (*b.get_ref(), b.span()));
    let altitude_m = match (&r.altitude_m, on_ground) {
        (Some(a), None) => {
            let alt = finite(src, a, "start.altitude_m")?;
            if alt <= 0.0 {
                return Err(src.error(
                    a.span(),
                    format!(
                        "start.altitude_m must be above the ground, got {alt} (use on_ground = true to start on the ground)"
                    ),
                ));
            }
            alt
        }
        (None, Some((true, _))) => 0.0,
        (Some(_), Some((_, span))) => {
            return Err(src.error(
                span,
                "[start] takes either on_ground = true or altitude_m, not both",
            ));
        }
        (None, Some((false, span))) => {
            return Err(src.error(
                span,
                "on_ground = false needs an altitude: write altitude_m = … instead",
            ));
        }
        (None, None) => {
            return Err(src.error(
                s.span(),
                "[start] needs on_ground = true or altitude_m = … (hovering at that altitude)",
            ));
        }
    };
    let plates_at = [&r.ep1_m, &r.ep2_m].map(|v| {
        v.as_ref()
            .map_or_else(|| src.span(s.span()), |v| src.span(v.span()))
    });
    Ok(Start {
        altitude_m,
        north_m: opt(&r.north_m, "start.north_m")?,
        east_m: opt(&r.east_m, "start.east_m")?,
        yaw_rad: opt(&r.yaw_rad, "start.yaw_rad")?,
        plates_m: [opt(&r.ep1_m, "start.ep1_m")?, opt(&r.ep2_m, "start.ep2_m")?],
        plates_at,
    })
}

fn event(src: &SourceText, ev: &Spanned<RawEvent>, t_s: f64) -> Result<Event, ScenarioError> {
    let e = ev.get_ref();
    let present: [Option<Range<usize>>; 12] = [
        e.attitude.as_ref().map(Spanned::span),
        e.position.as_ref().map(Spanned::span),
        e.velocity.as_ref().map(Spanned::span),
        e.altitude_m.as_ref().map(Spanned::span),
        e.climb_rate_mps.as_ref().map(Spanned::span),
        e.yaw_rad.as_ref().map(Spanned::span),
        e.yaw_rate_radps.as_ref().map(Spanned::span),
        e.plates.as_ref().map(Spanned::span),
        e.plate_mode.as_ref().map(Spanned::span),
        e.thrusts_n.as_ref().map(Spanned::span),
        e.thrusts_sine.as_ref().map(Spanned::span),
        e.closed_loop.as_ref().map(Spanned::span),
    ];
    let mut given: Vec<(&str, Range<usize>)> = ACTION_KEYS
        .iter()
        .zip(present)
        .filter_map(|(k, s)| s.map(|s| (*k, s)))
        .collect();
    // In the order written, so that "the second" is the second in the file.
    given.sort_by_key(|(_, s)| s.start);
    let span = match given.as_slice() {
        [(_, span)] => span.clone(),
        [] => {
            return Err(src.error(
                ev.span(),
                format!(
                    "event at t_s = {t_s} has no action; give one of: {}",
                    ACTION_KEYS.join(", ")
                ),
            ));
        }
        [_, (second, span), ..] => {
            let names: Vec<&str> = given.iter().map(|(k, _)| *k).collect();
            return Err(src.error(
                span.clone(),
                format!(
                    "event at t_s = {t_s} has {} actions ({}); give one per [[event]] \
                     (several events may share a time), '{second}' is the second",
                    names.len(),
                    names.join(", ")
                ),
            ));
        }
    };
    let f = |v: &Spanned<f64>, what: &str| finite(src, v, what);
    let action = if let Some(a) = &e.attitude {
        let a_ref = a.get_ref();
        all_finite(
            src,
            a.span(),
            "attitude",
            &[a_ref.roll_rad, a_ref.pitch_rad],
        )?;
        EventAction::Attitude {
            roll_rad: a_ref.roll_rad,
            pitch_rad: a_ref.pitch_rad,
        }
    } else if let Some(p) = &e.position {
        let r = p.get_ref();
        let xs: Vec<f64> = [r.north_m, r.east_m].into_iter().flatten().collect();
        all_finite(src, p.span(), "position", &xs)?;
        EventAction::Position {
            north_m: r.north_m,
            east_m: r.east_m,
        }
    } else if let Some(v) = &e.velocity {
        let r = v.get_ref();
        all_finite(src, v.span(), "velocity", &[r.north_mps, r.east_mps])?;
        EventAction::Velocity {
            north_mps: r.north_mps,
            east_mps: r.east_mps,
        }
    } else if let Some(v) = &e.altitude_m {
        let alt = rules::altitude(f(v, "altitude_m")?).map_err(|m| src.error(v.span(), m))?;
        EventAction::Altitude(alt)
    } else if let Some(v) = &e.climb_rate_mps {
        EventAction::ClimbRate(f(v, "climb_rate_mps")?)
    } else if let Some(v) = &e.yaw_rad {
        EventAction::Yaw(f(v, "yaw_rad")?)
    } else if let Some(v) = &e.yaw_rate_radps {
        let rate = rules::yaw_rate(f(v, "yaw_rate_radps")?).map_err(|m| src.error(v.span(), m))?;
        EventAction::YawRate(rate)
    } else if let Some(p) = &e.plates {
        let r = p.get_ref();
        if r.ep1_m.is_none() && r.ep2_m.is_none() {
            return Err(src.error(p.span(), "plates needs ep1_m, ep2_m or both"));
        }
        let xs: Vec<f64> = [r.ep1_m, r.ep2_m].into_iter().flatten().collect();
        all_finite(src, p.span(), "plates", &xs)?;
        EventAction::Plates {
            ep1_m: r.ep1_m,
            ep2_m: r.ep2_m,
        }
    } else if let Some(m) = &e.plate_mode {
        EventAction::PlateMode(one_of(src, m, "plate_mode", &rules::PLATE_MODES)?)
    } else if let Some(t) = &e.thrusts_n {
        all_finite(src, t.span(), "thrusts_n", t.get_ref())?;
        EventAction::Thrusts(*t.get_ref())
    } else if let Some(s) = &e.thrusts_sine {
        let r = s.get_ref();
        all_finite(src, s.span(), "thrusts_sine.mean_n", &r.mean_n)?;
        all_finite(src, s.span(), "thrusts_sine.amplitude_n", &r.amplitude_n)?;
        all_finite(src, s.span(), "thrusts_sine.phase_rad", &r.phase_rad)?;
        if !(r.freq_hz.is_finite() && r.freq_hz >= 0.0) {
            return Err(src.error(
                s.span(),
                format!(
                    "thrusts_sine.freq_hz must be a non-negative number, got {}",
                    r.freq_hz
                ),
            ));
        }
        EventAction::ThrustsSine {
            mean_n: r.mean_n,
            amplitude_n: r.amplitude_n,
            freq_hz: r.freq_hz,
            phase_rad: r.phase_rad,
        }
    } else if let Some(c) = &e.closed_loop {
        if !*c.get_ref() {
            return Err(src.error(
                c.span(),
                "closed_loop = false means nothing: open the loop with thrusts_n or thrusts_sine",
            ));
        }
        EventAction::ClosedLoop
    } else {
        // `given` has exactly one entry, so one branch above matched.
        return Err(src.error(span, "unrecognised action"));
    };
    Ok(Event {
        t_s,
        action,
        at: src.span(span),
        t_at: src.span(e.t_s.span()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locations_count_lines_and_characters_from_one() {
        let src = SourceText::new("f", "ab\ncdé\nx");
        assert_eq!(src.at(0), Location::at("f", 1, 1));
        assert_eq!(src.at(4), Location::at("f", 2, 2));
        assert_eq!(src.at(6), Location::at("f", 2, 3));
        assert_eq!(src.at(8), Location::at("f", 3, 1));
    }

    #[test]
    fn a_minimal_scenario_starts_on_the_ground_with_defaults() {
        let s = Scenario::from_toml_str("duration_s = 2\n", "x").unwrap();
        assert_eq!(s.duration_s, 2.0);
        assert_eq!(s.output_rate_hz, DEFAULT_OUTPUT_RATE_HZ);
        assert_eq!(s.start.altitude_m, 0.0);
        assert!(s.events.is_empty());
    }

    #[test]
    fn two_actions_in_one_event_are_rejected_at_the_second() {
        let text = "duration_s = 5\n[start]\naltitude_m = 5\n[[event]]\nt_s = 1\nyaw_rad = 1\naltitude_m = 3\n";
        let e = Scenario::from_toml_str(text, "x").unwrap_err().to_string();
        assert!(e.starts_with("x:"), "{e}");
        assert!(e.contains("2 actions"), "{e}");
    }

    #[test]
    fn model_and_a_contradicting_sim_model_are_rejected() {
        let text = "duration_s = 1\nmodel = \"paper\"\n[params]\nSIM_MODEL = 1\n";
        let e = Scenario::from_toml_str(text, "x").unwrap_err().to_string();
        assert!(e.starts_with("x:4:"), "{e}");
    }

    #[test]
    fn thrust_beyond_the_motor_limit_names_the_limit() {
        let text = "duration_s = 2\n[start]\naltitude_m = 5\n[[event]]\nt_s = 0\nthrusts_n = [13, 5, 5, 5]\n";
        let s = Scenario::from_toml_str(text, "x").unwrap();
        let e = s
            .resolve_params(&ParamSet::default())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("x:6:") && e.contains("SV_THR_MAX"), "{e}");
        let text = text.replace(
            "duration_s = 2\n",
            "duration_s = 2\n[params]\nSV_THR_MAX = 15\n",
        );
        let s = Scenario::from_toml_str(&text, "x").unwrap();
        assert_eq!(
            s.resolve_params(&ParamSet::default()).unwrap().thrust_max,
            15.0
        );
    }
}
