//! The limits a command's values must keep, and the words that refuse them: one place for the
//! scenario file (which adds where in the file) and for the research interface ([`crate::lab`]).
//!
//! Depends on the parameter values and the control limits only.

use crate::control::{PlateMode, YAW_RATE_LIMIT_RADPS};
use crate::model::Variant;

/// The plant models by the names a scenario's `model` and Python's `model=` take.
pub const MODELS: [(&str, Variant); 2] =
    [("paper", Variant::Paper), ("multibody", Variant::Multibody)];

/// The plate modes by their names.
pub const PLATE_MODES: [(&str, PlateMode); 3] = [
    ("manual", PlateMode::Manual),
    ("assist", PlateMode::Assist),
    ("locked", PlateMode::Locked),
];

/// `x`, if it is a finite number.
pub fn finite(what: &str, x: f64) -> Result<f64, String> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("{what} must be a finite number, got {x}"))
    }
}

/// Whether every one of `xs` is a finite number.
pub fn all_finite(what: &str, xs: &[f64]) -> Result<(), String> {
    match xs.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(format!("{what} must be finite numbers, got {x}")),
        None => Ok(()),
    }
}

/// The value `name` stands for among `choices`, or the words that list them (`got` is how
/// the wrong value is shown).
pub fn one_of<T: Copy>(
    what: &str,
    name: Option<&str>,
    got: &str,
    choices: &[(&str, T)],
) -> Result<T, String> {
    if let Some((_, value)) = choices.iter().find(|(n, _)| Some(*n) == name) {
        return Ok(*value);
    }
    let names: Vec<String> = choices.iter().map(|(n, _)| format!("\"{n}\"")).collect();
    Err(format!("{what} must be {}, got {got}", names.join(" or ")))
}

/// The name of a model variant.
pub fn model_name(v: Variant) -> &'static str {
    MODELS
        .iter()
        .find(|(_, m)| *m == v)
        .map_or("paper", |(n, _)| n)
}

/// An altitude setpoint above home, m.
pub fn altitude(alt: f64) -> Result<f64, String> {
    if alt < 0.0 {
        Err(format!(
            "altitude_m (above home) must not be below the ground, got {alt}"
        ))
    } else {
        Ok(alt)
    }
}

/// A yaw rate setpoint, rad/s.
pub fn yaw_rate(rate: f64) -> Result<f64, String> {
    if rate.abs() > YAW_RATE_LIMIT_RADPS {
        Err(format!(
            "yaw_rate_radps = {rate} is beyond ±{YAW_RATE_LIMIT_RADPS} rad/s, the most any \
             setpoint may ask"
        ))
    } else {
        Ok(rate)
    }
}

/// A plate position within the travel `travel_m` (`SV_PLATE_TRAVEL`).
pub fn plate(r: f64, travel_m: f64) -> Result<(), String> {
    if r.abs() > travel_m {
        Err(format!(
            "plate position {r} m is beyond the travel of ±{travel_m} m (SV_PLATE_TRAVEL)"
        ))
    } else {
        Ok(())
    }
}

/// A motor thrust `t` of `what` on motor `motor` (from 0) within `lo … hi` N (`SV_THR_MIN …
/// SV_THR_MAX`).
pub fn thrust(what: &str, motor: usize, t: f64, (lo, hi): (f64, f64)) -> Result<(), String> {
    if t < lo || t > hi {
        Err(format!(
            "{what} reaches {t} N on motor {} but a motor gives {lo} … {hi} N \
             (SV_THR_MIN … SV_THR_MAX; the plant would clamp it; widen the range in [params] to command it)",
            motor + 1
        ))
    } else {
        Ok(())
    }
}

/// `SIM_MODEL = value` given beside a `model` that says otherwise.
pub fn model_contradiction(sim_model: &str, model: Variant) -> String {
    format!(
        "SIM_MODEL = {sim_model} contradicts model = \"{}\"; give only one of them",
        model_name(model)
    )
}
