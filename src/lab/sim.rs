//! One vehicle for a program to fly (what Python's `svquad.Sim` is), and the checks every
//! command from a program meets before a vehicle holds it.
//!
//! The checks and their messages are the scenario format's: a plate beyond its travel, a
//! parameter out of range, a yaw rate beyond the controller's limit are refused with the same
//! words as in a scenario file, and nothing changes.

use super::batch::STATE_COLUMNS;
use crate::control::{PlateMode, YAW_RATE_LIMIT_RADPS};
use crate::model::Divergence;
use crate::params::{ParamSet, ParamValue, index_of};
use crate::scenario::{Action, Craft, Start};

/// The parameters of a vehicle: the defaults, then `model` (`paper` or `multibody`, as a
/// scenario's `model`), then `overrides` by name, then `seed` as `SIM_SEED`.
pub fn params_from(
    model: Option<&str>,
    overrides: &[(String, ParamValue)],
    seed: Option<i64>,
) -> Result<ParamSet, String> {
    let mut p = ParamSet::default();
    if let Some(m) = model {
        let index = match m {
            "paper" => 0,
            "multibody" => 1,
            other => {
                return Err(format!(
                    "model = \"{other}\" is not a model; expected \"paper\" or \"multibody\""
                ));
            }
        };
        p.set_by_name("SIM_MODEL", ParamValue::Int(index))
            .map_err(|e| e.to_string())?;
    }
    for (name, value) in overrides {
        if model.is_some() && name == "SIM_MODEL" {
            return Err(format!(
                "SIM_MODEL = {value} contradicts model = \"{}\"; give only one of them",
                model.unwrap_or_default()
            ));
        }
        p.set_by_name(name, *value).map_err(|e| e.to_string())?;
    }
    if let Some(s) = seed {
        let s = i32::try_from(s).map_err(|_| format!("seed {s} is outside 0 … 2147483647"))?;
        p.set_by_name("SIM_SEED", ParamValue::Int(s))
            .map_err(|e| e.to_string())?;
    }
    if let Some(c) = p.conflict() {
        return Err(c.to_string());
    }
    Ok(p)
}

/// Whether `start` suits `params` (its plates within their travel, its values finite).
pub fn check_start(params: &ParamSet, start: &Start) -> Result<(), String> {
    let values = [
        ("north_m", start.north_m),
        ("east_m", start.east_m),
        ("altitude_m", start.altitude_m),
        ("yaw_rad", start.yaw_rad),
    ];
    for (name, v) in values {
        finite(name, v)?;
    }
    if start.altitude_m < 0.0 {
        return Err(format!(
            "altitude_m = {} is below the ground (0 m)",
            start.altitude_m
        ));
    }
    for r in start.plates_m {
        plate(params, r)?;
    }
    Ok(())
}

/// Whether a vehicle flying `params` may be told `action`.
pub fn check_action(params: &ParamSet, action: &Action) -> Result<(), String> {
    let all = |pairs: &[(&str, f64)]| pairs.iter().try_for_each(|(n, v)| finite(n, *v));
    match *action {
        Action::Attitude {
            roll_rad,
            pitch_rad,
        } => all(&[("roll_rad", roll_rad), ("pitch_rad", pitch_rad)]),
        Action::Rates {
            roll_radps,
            pitch_radps,
        } => all(&[("roll_radps", roll_radps), ("pitch_radps", pitch_radps)]),
        Action::Position { north_m, east_m } => all(&[
            ("north_m", north_m.unwrap_or(0.0)),
            ("east_m", east_m.unwrap_or(0.0)),
        ]),
        Action::Velocity {
            north_mps,
            east_mps,
        } => all(&[("north_mps", north_mps), ("east_mps", east_mps)]),
        Action::Altitude(a) => finite("altitude_m", a),
        Action::ClimbRate(c) => finite("climb_rate_mps", c),
        Action::Collective(t) => {
            finite("thrust_n", t)?;
            if t < 0.0 {
                return Err(format!(
                    "thrust_n = {t} is negative: rotors push, they do not pull"
                ));
            }
            Ok(())
        }
        Action::Yaw(y) => finite("yaw_rad", y),
        Action::YawRate(r) => {
            finite("yaw_rate_radps", r)?;
            if r.abs() > YAW_RATE_LIMIT_RADPS {
                return Err(format!(
                    "yaw_rate_radps = {r} is beyond ±{YAW_RATE_LIMIT_RADPS} rad/s, the \
                     controller's yaw rate limit"
                ));
            }
            Ok(())
        }
        Action::Plates { ep1_m, ep2_m } => {
            for r in [ep1_m, ep2_m].into_iter().flatten() {
                finite("plate position", r)?;
                plate(params, r)?;
            }
            Ok(())
        }
        Action::PlateMode(_) | Action::ClosedLoop => Ok(()),
        Action::Thrusts(t) => {
            for v in t {
                finite("motor thrust", v)?;
            }
            Ok(())
        }
        Action::ThrustsSine { .. } => Ok(()),
    }
}

/// The plate mode a name gives (`manual`, `assist`, `locked`).
pub fn plate_mode(name: &str) -> Result<PlateMode, String> {
    match name {
        "manual" => Ok(PlateMode::Manual),
        "assist" => Ok(PlateMode::Assist),
        "locked" => Ok(PlateMode::Locked),
        other => Err(format!(
            "plate_mode = \"{other}\" is not a plate mode; expected \"manual\", \"assist\" or \"locked\""
        )),
    }
}

fn finite(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{name} = {v} is not a finite number"))
    }
}

fn plate(params: &ParamSet, r: f64) -> Result<(), String> {
    let travel = params.plate_travel;
    if r.abs() > travel {
        Err(format!(
            "plate position {r} m is beyond the travel of ±{travel} m (SV_PLATE_TRAVEL)"
        ))
    } else {
        Ok(())
    }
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
    pub fn new(params: ParamSet, start: Start) -> Result<Sim, String> {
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
    pub fn reset(&mut self, start: Option<Start>, seed: Option<i64>) -> Result<(), String> {
        let mut params = self.params.clone();
        if let Some(s) = seed {
            let s = i32::try_from(s).map_err(|_| format!("seed {s} is outside 0 … 2147483647"))?;
            params
                .set_by_name("SIM_SEED", ParamValue::Int(s))
                .map_err(|e| e.to_string())?;
        }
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
    pub fn param(&self, name: &str) -> Result<f64, String> {
        self.params
            .get_by_name(name)
            .map(ParamValue::as_f64)
            .ok_or_else(|| format!("unknown parameter '{name}'"))
    }

    /// Sets a parameter (`SIM_RATE_HZ` and the start-up ones such as `SV_PLATE_MODE` take
    /// effect at the next reset); nothing changes on error.
    pub fn set_param(&mut self, name: &str, value: ParamValue) -> Result<f64, String> {
        index_of(name).ok_or_else(|| format!("unknown parameter '{name}'"))?;
        let mut next = self.params.clone();
        let typed = next.set_by_name(name, value).map_err(|e| e.to_string())?;
        if let Some(c) = next.conflict() {
            return Err(c.to_string());
        }
        self.params = next;
        self.craft.reconfigure(&self.params);
        Ok(typed.as_f64())
    }

    /// Holds `action` from the next step on, once checked.
    pub fn apply(&mut self, action: &Action) -> Result<(), String> {
        check_action(&self.params, action)?;
        self.craft.apply(action);
        Ok(())
    }

    /// The fixed step, s (the vehicle's own: a new `SIM_RATE_HZ` waits for the next reset).
    pub fn dt_s(&self) -> f64 {
        self.craft.flight_loop().dt_s()
    }

    /// Steps in `seconds` of simulated time (rounded to the nearest step).
    pub fn steps_in(&self, seconds: f64) -> Result<u64, String> {
        if !(seconds.is_finite() && seconds >= 0.0) {
            return Err(format!("seconds = {seconds} must be a finite time ≥ 0"));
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
            &Action::Plates {
                ep1_m: Some(0.2),
                ep2_m: None,
            },
        )
        .unwrap_err();
        assert_eq!(
            e,
            "plate position 0.2 m is beyond the travel of ±0.15 m (SV_PLATE_TRAVEL)"
        );
        let e = params_from(Some("toy"), &[], None).unwrap_err();
        assert!(e.contains("expected \"paper\" or \"multibody\""), "{e}");
        let e = params_from(
            None,
            &[("SV_PLATE_TRAVEL".into(), ParamValue::Real(9.0))],
            None,
        )
        .unwrap_err();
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
                .contains("unknown")
        );
    }
}
