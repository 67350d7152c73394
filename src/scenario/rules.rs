//! The limits a command's values must keep, and the words that refuse them: one place for the
//! scenario file (which adds where in the file) and for the research interface ([`crate::lab`]).
//!
//! Depends on the model variants and the control limits only.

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

/// Why a command's value is refused: the words a scenario file's error (with where in the
/// file) and the research interface's both say.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RuleError {
    /// A value that must be a finite number is not.
    #[error("{what} must be a finite number, got {got}")]
    NotFinite {
        /// The value's name.
        what: String,
        /// What was given.
        got: f64,
    },
    /// One of several values that must be finite numbers is not.
    #[error("{what} must be finite numbers, got {got}")]
    NotAllFinite {
        /// The values' name.
        what: String,
        /// The first one that is not finite.
        got: f64,
    },
    /// A name that is none of the choices.
    #[error("{what} must be {choices}, got {got}")]
    NotAChoice {
        /// What the name is of.
        what: String,
        /// The choices, quoted, joined by "or".
        choices: String,
        /// The wrong value, as shown.
        got: String,
    },
    /// An altitude setpoint below home.
    #[error("altitude_m (above home) must not be below the ground, got {0}")]
    BelowGround(f64),
    /// A yaw rate beyond what any setpoint may ask.
    #[error(
        "yaw_rate_radps = {0} is beyond ±{limit} rad/s, the most any setpoint may ask",
        limit = YAW_RATE_LIMIT_RADPS
    )]
    YawRateBeyondLimit(f64),
    /// A plate position beyond its travel.
    #[error(
        "plate position {position_m} m is beyond the travel of ±{travel_m} m (SV_PLATE_TRAVEL)"
    )]
    PlateBeyondTravel {
        /// The position asked for, m.
        position_m: f64,
        /// `SV_PLATE_TRAVEL`, m.
        travel_m: f64,
    },
    /// A motor thrust outside the motors' range.
    #[error(
        "{what} reaches {thrust_n} N on motor {number} but a motor gives {lo} … {hi} N \
         (SV_THR_MIN … SV_THR_MAX; the plant would clamp it; widen the range in [params] to \
         command it)",
        number = motor + 1,
        lo = range_n.0,
        hi = range_n.1
    )]
    ThrustOutOfRange {
        /// The command's name.
        what: String,
        /// The motor, from 0.
        motor: usize,
        /// The thrust asked for, N.
        thrust_n: f64,
        /// `SV_THR_MIN … SV_THR_MAX`, N.
        range_n: (f64, f64),
    },
    /// `SIM_MODEL` given beside a `model` that says otherwise.
    #[error(
        "SIM_MODEL = {sim_model} contradicts model = \"{name}\"; give only one of them",
        name = model_name(*model)
    )]
    ModelContradiction {
        /// The `SIM_MODEL` value, as written.
        sim_model: String,
        /// The model named.
        model: Variant,
    },
}

/// `x`, if it is a finite number.
pub fn finite(what: &str, x: f64) -> Result<f64, RuleError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(RuleError::NotFinite {
            what: what.to_string(),
            got: x,
        })
    }
}

/// Whether every one of `xs` is a finite number.
pub fn all_finite(what: &str, xs: &[f64]) -> Result<(), RuleError> {
    match xs.iter().find(|x| !x.is_finite()) {
        Some(&x) => Err(RuleError::NotAllFinite {
            what: what.to_string(),
            got: x,
        }),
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
) -> Result<T, RuleError> {
    if let Some((_, value)) = choices.iter().find(|(n, _)| Some(*n) == name) {
        return Ok(*value);
    }
    let names: Vec<String> = choices.iter().map(|(n, _)| format!("\"{n}\"")).collect();
    Err(RuleError::NotAChoice {
        what: what.to_string(),
        choices: names.join(" or "),
        got: got.to_string(),
    })
}

/// The name of a model variant.
pub fn model_name(v: Variant) -> &'static str {
    MODELS
        .iter()
        .find(|(_, m)| *m == v)
        .map_or("paper", |(n, _)| n)
}

/// An altitude setpoint above home, m.
pub fn altitude(alt: f64) -> Result<f64, RuleError> {
    if alt < 0.0 {
        Err(RuleError::BelowGround(alt))
    } else {
        Ok(alt)
    }
}

/// A yaw rate setpoint, rad/s.
pub fn yaw_rate(rate: f64) -> Result<f64, RuleError> {
    if rate.abs() > YAW_RATE_LIMIT_RADPS {
        Err(RuleError::YawRateBeyondLimit(rate))
    } else {
        Ok(rate)
    }
}

/// A plate position within the travel `travel_m` (`SV_PLATE_TRAVEL`).
pub fn plate(r: f64, travel_m: f64) -> Result<(), RuleError> {
    if r.abs() > travel_m {
        Err(RuleError::PlateBeyondTravel {
            position_m: r,
            travel_m,
        })
    } else {
        Ok(())
    }
}

/// A motor thrust `t` of `what` on motor `motor` (from 0) within `lo … hi` N (`SV_THR_MIN …
/// SV_THR_MAX`).
pub fn thrust(what: &str, motor: usize, t: f64, range_n: (f64, f64)) -> Result<(), RuleError> {
    let (lo, hi) = range_n;
    if t < lo || t > hi {
        Err(RuleError::ThrustOutOfRange {
            what: what.to_string(),
            motor,
            thrust_n: t,
            range_n,
        })
    } else {
        Ok(())
    }
}

/// `SIM_MODEL = value` given beside a `model` that says otherwise.
pub fn model_contradiction(sim_model: &str, model: Variant) -> RuleError {
    RuleError::ModelContradiction {
        sim_model: sim_model.to_string(),
        model,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_refusal_says_what_and_why_in_the_scenario_formats_words() {
        assert_eq!(
            finite("yaw_rad", f64::NAN).unwrap_err().to_string(),
            "yaw_rad must be a finite number, got NaN"
        );
        let rate = -(YAW_RATE_LIMIT_RADPS + 1.0);
        assert!(yaw_rate(-YAW_RATE_LIMIT_RADPS).is_ok());
        assert_eq!(
            yaw_rate(rate).unwrap_err().to_string(),
            format!(
                "yaw_rate_radps = {rate} is beyond ±{YAW_RATE_LIMIT_RADPS} rad/s, the most any \
                 setpoint may ask"
            )
        );
        assert_eq!(
            thrust("collective", 1, 30.0, (0.5, 12.0))
                .unwrap_err()
                .to_string(),
            "collective reaches 30 N on motor 2 but a motor gives 0.5 … 12 N (SV_THR_MIN … \
             SV_THR_MAX; the plant would clamp it; widen the range in [params] to command it)"
        );
        assert_eq!(
            model_contradiction("1", Variant::Paper).to_string(),
            "SIM_MODEL = 1 contradicts model = \"paper\"; give only one of them"
        );
        assert_eq!(
            one_of("plate_mode", Some("x"), "\"x\"", &PLATE_MODES)
                .unwrap_err()
                .to_string(),
            "plate_mode must be \"manual\" or \"assist\" or \"locked\", got \"x\""
        );
        assert!(altitude(0.0).is_ok() && plate(0.15, 0.15).is_ok());
    }
}
