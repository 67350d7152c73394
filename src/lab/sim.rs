//! One vehicle for a program to fly (what Python's `svquad.Sim` is), and the checks every
//! command from a program meets before a vehicle holds it.
//!
//! The checks and their words are the scenario format's ([`crate::scenario::rules`]): a plate
//! beyond its travel, a parameter out of range, a yaw rate beyond the limit are refused as in a
//! scenario file, and nothing changes.

use super::LabError;
use super::batch::STATE_COLUMNS;
use crate::control::PlateMode;
use crate::model::Divergence;
use crate::params::ParamError;
use crate::params::{ParamSet, ParamValue};
use crate::scenario::rules::{self, MODELS, PLATE_MODES, RuleError};
use crate::scenario::{Craft, EventAction, Start};

/// `params` with `name` set to `value`, checked against its range and the rules between
/// parameters.
pub fn with_param(params: &ParamSet, name: &str, value: ParamValue) -> Result<ParamSet, LabError> {
    let mut next = params.clone();
    next.set_by_name(name, value)?;
    match next.conflict() {
        Some(c) => Err(c.into()),
        None => Ok(next),
    }
}

/// `params` with `seed` as `SIM_SEED`.
pub fn with_seed(params: &ParamSet, seed: i64) -> Result<ParamSet, LabError> {
    let s = i32::try_from(seed).map_err(|_| LabError::SeedOutOfRange(seed))?;
    with_param(params, "SIM_SEED", ParamValue::Int(s))
}

/// The parameters of a vehicle: the defaults, then `model` (`paper` or `multibody`, as a
/// scenario's `model`), then `overrides` by name, then `seed` as `SIM_SEED`.
pub fn params_from(
    model: Option<&str>,
    overrides: &[(String, ParamValue)],
    seed: Option<i64>,
) -> Result<ParamSet, LabError> {
    let mut p = ParamSet::headless();
    let variant = model
        .map(|m| rules::one_of("model", Some(m), &format!("\"{m}\""), &MODELS))
        .transpose()?;
    if let Some(v) = variant {
        p = with_param(&p, "SIM_MODEL", ParamValue::Int(v.index()))?;
    }
    for (name, value) in overrides {
        if let Some(v) = variant
            && name == "SIM_MODEL"
            && value.as_f64() != f64::from(v.index())
        {
            return Err(rules::model_contradiction(&value.to_string(), v).into());
        }
        p = with_param(&p, name, *value)?;
    }
    match seed {
        Some(s) => with_seed(&p, s),
        None => Ok(p),
    }
}

/// Whether `start` suits `params` (its values finite, above the ground, its plates within
/// their travel).
pub fn check_start(params: &ParamSet, start: &Start) -> Result<(), RuleError> {
    rules::finite("start.north_m", start.north_m)?;
    rules::finite("start.east_m", start.east_m)?;
    rules::altitude(rules::finite("start.altitude_m", start.altitude_m)?)?;
    rules::finite("start.yaw_rad", start.yaw_rad)?;
    rules::all_finite("start plates", &start.plates_m)?;
    for r in start.plates_m {
        rules::plate(r, params.plate_travel)?;
    }
    Ok(())
}

/// Whether a vehicle flying `params` may be told `action`.
pub fn check_action(params: &ParamSet, action: &EventAction) -> Result<(), RuleError> {
    let motors = (params.thrust_min, params.thrust_max);
    let thrusts = |what: &str, t: &[f64; 4]| {
        rules::all_finite(what, t)?;
        t.iter()
            .enumerate()
            .try_for_each(|(i, &t)| rules::thrust(what, i, t, motors))
    };
    match *action {
        EventAction::Attitude {
            roll_rad,
            pitch_rad,
        } => rules::all_finite("attitude", &[roll_rad, pitch_rad]),
        EventAction::Rates {
            roll_radps,
            pitch_radps,
        } => rules::all_finite("rates", &[roll_radps, pitch_radps]),
        EventAction::Position { north_m, east_m } => {
            let given: Vec<f64> = [north_m, east_m].into_iter().flatten().collect();
            rules::all_finite("position", &given)
        }
        EventAction::Velocity {
            north_mps,
            east_mps,
        } => rules::all_finite("velocity", &[north_mps, east_mps]),
        EventAction::Altitude(a) => rules::altitude(rules::finite("altitude_m", a)?).map(drop),
        EventAction::ClimbRate(c) => rules::finite("climb_rate_mps", c).map(drop),
        EventAction::Collective(t) => thrusts("collective", &[t; 4]),
        EventAction::Yaw(y) => rules::finite("yaw_rad", y).map(drop),
        EventAction::YawRate(r) => rules::yaw_rate(rules::finite("yaw_rate_radps", r)?).map(drop),
        EventAction::Plates { ep1_m, ep2_m } => {
            let given: Vec<f64> = [ep1_m, ep2_m].into_iter().flatten().collect();
            rules::all_finite("plates", &given)?;
            given
                .iter()
                .try_for_each(|&r| rules::plate(r, params.plate_travel))
        }
        EventAction::PlateMode(_) | EventAction::ClosedLoop => Ok(()),
        EventAction::Thrusts(t) => thrusts("thrusts_n", &t),
        EventAction::ThrustsSine {
            mean_n,
            amplitude_n,
            ..
        } => {
            let low = std::array::from_fn(|i| mean_n[i] - amplitude_n[i].abs());
            let high = std::array::from_fn(|i| mean_n[i] + amplitude_n[i].abs());
            thrusts("thrusts_sine", &low)?;
            thrusts("thrusts_sine", &high)
        }
    }
}

/// The plate mode a name gives (`manual`, `assist`, `locked`).
pub fn plate_mode(name: &str) -> Result<PlateMode, RuleError> {
    rules::one_of(
        "plate_mode",
        Some(name),
        &format!("\"{name}\""),
        &PLATE_MODES,
    )
}

/// One vehicle and its parameters.
#[derive(Clone, Debug)]
pub struct Sim {
    params: ParamSet,
    start: Start,
    craft: Craft,
    diverged: Option<Divergence>,
}

impl Sim {
    /// A vehicle at `start` flying `params`.
    pub fn new(params: ParamSet, start: Start) -> Result<Sim, LabError> {
        check_start(&params, &start)?;
        let craft = Craft::new(&params, &start);
        Ok(Sim {
            params,
            start,
            craft,
            diverged: None,
        })
    }

    /// Starts over from `start` (or the last start), with `seed` as `SIM_SEED` if given.
    pub fn reset(&mut self, start: Option<Start>, seed: Option<i64>) -> Result<(), LabError> {
        let params = match seed {
            Some(s) => with_seed(&self.params, s)?,
            None => self.params.clone(),
        };
        let start = start.unwrap_or_else(|| self.start.clone());
        check_start(&params, &start)?;
        self.craft = Craft::new(&params, &start);
        self.params = params;
        self.start = start;
        self.diverged = None;
        Ok(())
    }

    /// The parameters.
    pub fn params(&self) -> &ParamSet {
        &self.params
    }

    /// The vehicle.
    pub fn craft(&self) -> &Craft {
        &self.craft
    }

    /// The parameter called `name`, as a number.
    pub fn param(&self, name: &str) -> Result<f64, LabError> {
        self.params
            .get_by_name(name)
            .map(ParamValue::as_f64)
            .ok_or_else(|| ParamError::Unknown(name.to_string()).into())
    }

    /// Sets a parameter (`SIM_RATE_HZ` and the start-up ones such as `SV_PLATE_MODE` take
    /// effect at the next reset); nothing changes on error.
    pub fn set_param(&mut self, name: &str, value: ParamValue) -> Result<f64, LabError> {
        self.params = with_param(&self.params, name, value)?;
        self.craft.reconfigure(&self.params);
        self.param(name)
    }

    /// Holds `action` from the next step on, once checked.
    pub fn apply(&mut self, action: &EventAction) -> Result<(), LabError> {
        check_action(&self.params, action)?;
        self.craft.apply(action);
        Ok(())
    }

    /// The fixed step, s (the vehicle's own: a new `SIM_RATE_HZ` waits for the next reset).
    pub fn dt_s(&self) -> f64 {
        self.craft.flight_loop().dt_s()
    }

    /// Steps in `seconds` of simulated time (rounded to the nearest step).
    pub fn steps_in(&self, seconds: f64) -> Result<u64, LabError> {
        if !(seconds.is_finite() && seconds >= 0.0) {
            return Err(LabError::BadDuration(seconds));
        }
        Ok((seconds / self.dt_s()).round() as u64)
    }

    /// `n` fixed steps; stops at a divergence, which every later step reports again.
    pub fn step(&mut self, n: u64) -> Result<(), Divergence> {
        if let Some(d) = self.diverged {
            return Err(d);
        }
        for _ in 0..n {
            if let Err(d) = self.craft.step() {
                self.diverged = Some(d);
                return Err(d);
            }
        }
        Ok(())
    }

    /// The state: the trace row's [`STATE_COLUMNS`] values.
    pub fn state(&self) -> [f64; STATE_COLUMNS] {
        self.craft.row().values()
    }

    /// What the vehicle knows of its state, in the same columns: its estimate when it flies
    /// on sensors and an estimator (EKF2_EN = 1), else the truth.
    pub fn estimate(&self) -> [f64; STATE_COLUMNS] {
        self.craft.estimated_row().values()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_are_refused_with_the_scenario_formats_words() {
        let p = params_from(Some("paper"), &[], Some(3)).unwrap();
        assert_eq!(p.seed, 3);
        let e = check_action(
            &p,
            &EventAction::Plates {
                ep1_m: Some(0.2),
                ep2_m: None,
            },
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            e,
            "plate position 0.2 m is beyond the travel of ±0.15 m (SV_PLATE_TRAVEL)"
        );
        let e = params_from(Some("toy"), &[], None).unwrap_err().to_string();
        assert_eq!(e, "model must be \"paper\" or \"multibody\", got \"toy\"");
        let e = params_from(
            None,
            &[("SV_PLATE_TRAVEL".into(), ParamValue::Real(9.0))],
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("SV_PLATE_TRAVEL: 9 is outside"), "{e}");
    }

    #[test]
    fn a_vehicle_hovers_where_it_starts_and_a_bad_parameter_changes_nothing() {
        let start = Start::new(0.0, 0.0, 10.0, 0.0, [0.0; 2], "test");
        let mut sim = Sim::new(params_from(Some("paper"), &[], None).unwrap(), start).unwrap();
        sim.step(sim.steps_in(2.0).unwrap()).unwrap();
        let s = sim.state();
        assert!(
            (s[0] - 2.0).abs() < 1e-9 && (s[21] - 10.0).abs() < 1e-3,
            "{s:?}"
        );
        let before = sim.params().clone();
        assert!(
            sim.set_param("SV_PLATE_TRAVEL", ParamValue::Real(-1.0))
                .is_err()
        );
        assert_eq!(sim.params(), &before);
        assert!(
            sim.set_param("NOPE", ParamValue::Real(1.0))
                .unwrap_err()
                .to_string()
                .contains("unknown")
        );
    }
}
