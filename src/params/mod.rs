//! Parameters: declared once, with name, type, default, range, unit and description.
//!
//! Everything else — the files in `params/`, the MAVLink parameter table, the typed
//! [`ParamSet`] that the simulator reads — comes from the one table in [`table`].
//! The values a user sets persist in a state directory ([`StateDir`]).
//! This module knows nothing of MAVLink or of the simulation.
//!
//! Depends on: none.

mod file;
mod store;
mod table;

pub use file::{ParamFileError, defaults_file_text, parse_entries, parse_lines, parse_overlay};
pub use store::{MemoryStore, ParamStore, STATE_FILE, StateDir, StoreError, default_state_dir};
pub use table::{DEFS, ParamSet};

use std::fmt;

/// Longest parameter name MAVLink's PARAM_* messages can carry.
pub const MAX_NAME_LEN: usize = 16;

/// The two wire types a parameter can have (MAVLink REAL32 and INT32).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamType {
    /// A real number, carried as `f32` on the wire and as `f64` inside.
    Real,
    /// A signed 32-bit integer.
    Int,
}

/// A parameter value of either type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamValue {
    /// A real value.
    Real(f64),
    /// An integer value.
    Int(i32),
}

impl ParamValue {
    /// The value as a real number, whatever its type.
    pub fn as_f64(self) -> f64 {
        match self {
            ParamValue::Real(v) => v,
            ParamValue::Int(v) => f64::from(v),
        }
    }

    /// The type of this value.
    pub fn kind(self) -> ParamType {
        match self {
            ParamValue::Real(_) => ParamType::Real,
            ParamValue::Int(_) => ParamType::Int,
        }
    }
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Real(v) => write!(f, "{v}"),
            ParamValue::Int(v) => write!(f, "{v}"),
        }
    }
}

/// The declaration of one parameter.
#[derive(Debug)]
pub struct ParamDef {
    /// Name, at most [`MAX_NAME_LEN`] ASCII characters.
    pub name: &'static str,
    /// Wire type.
    pub kind: ParamType,
    /// Default value.
    pub default: f64,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// Unit, empty when dimensionless.
    pub unit: &'static str,
    /// What it does; says so when a change needs a restart.
    pub description: &'static str,
    pub(crate) get: fn(&ParamSet) -> ParamValue,
    pub(crate) set: fn(&mut ParamSet, ParamValue),
}

/// Why a value was not accepted for a parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No parameter has this name.
    #[error("unknown parameter '{0}'")]
    Unknown(String),
    /// The value is not a finite number.
    #[error("{name}: value {value} is not a finite number")]
    NotFinite {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
    },
    /// An integer parameter was given a fractional value, or the wire type differs.
    #[error("{name}: expected an {expected} value, got {value}")]
    WrongType {
        /// Parameter name.
        name: &'static str,
        /// The type the parameter has.
        expected: &'static str,
        /// Offending value.
        value: String,
    },
    /// The value is outside the declared range.
    #[error("{name}: {value} is outside {min} … {max}")]
    OutOfRange {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
}

impl ParamDef {
    /// Checks `value` against this parameter's type and range, returning the typed value.
    pub fn validate(&self, value: ParamValue) -> Result<ParamValue, ParamError> {
        let v = value.as_f64();
        if !v.is_finite() {
            return Err(ParamError::NotFinite {
                name: self.name,
                value: v,
            });
        }
        let typed = match (self.kind, value) {
            (ParamType::Real, _) => ParamValue::Real(v),
            (ParamType::Int, ParamValue::Int(i)) => ParamValue::Int(i),
            (ParamType::Int, ParamValue::Real(r)) => {
                if r.fract() != 0.0 || r < f64::from(i32::MIN) || r > f64::from(i32::MAX) {
                    return Err(ParamError::WrongType {
                        name: self.name,
                        expected: "integer",
                        value: r.to_string(),
                    });
                }
                ParamValue::Int(r as i32)
            }
        };
        if v < self.min || v > self.max {
            return Err(ParamError::OutOfRange {
                name: self.name,
                value: v,
                min: self.min,
                max: self.max,
            });
        }
        Ok(typed)
    }

    /// The declared default as a typed value.
    pub fn default_value(&self) -> ParamValue {
        match self.kind {
            ParamType::Real => ParamValue::Real(self.default),
            ParamType::Int => ParamValue::Int(self.default as i32),
        }
    }
}

/// Index of a parameter by name (exact, case-sensitive, as MAVLink clients send it).
pub fn index_of(name: &str) -> Option<usize> {
    DEFS.iter().position(|d| d.name == name)
}

impl ParamSet {
    /// The defaults the headless tools (`svquad scenario`, sweeps, `Sim`, `Batch`, the
    /// environments) start from: the table's, but flying on the plant's truth (EKF2_EN = 0),
    /// the paper's assumption, whatever the table's default. A scenario's `[params]` or a
    /// program's parameters set EKF2_EN = 1 to fly on the estimate; `svquad run` starts from
    /// the table's defaults (EKF2_EN 0 for now; PX4 SITL flies on its estimate).
    pub fn headless() -> ParamSet {
        ParamSet {
            ekf2_en: 0,
            ..ParamSet::default()
        }
    }

    /// The current value of parameter `index` (its position in [`DEFS`]).
    pub fn get(&self, index: usize) -> Option<ParamValue> {
        DEFS.get(index).map(|d| (d.get)(self))
    }

    /// The current value of the parameter called `name`.
    pub fn get_by_name(&self, name: &str) -> Option<ParamValue> {
        index_of(name).and_then(|i| self.get(i))
    }

    /// Sets parameter `index` after checking type and range; nothing changes on error.
    pub fn set(&mut self, index: usize, value: ParamValue) -> Result<ParamValue, ParamError> {
        let def = DEFS
            .get(index)
            .ok_or_else(|| ParamError::Unknown(format!("#{index}")))?;
        let typed = def.validate(value)?;
        (def.set)(self, typed);
        Ok(typed)
    }

    /// Sets the parameter called `name`; nothing changes on error.
    pub fn set_by_name(&mut self, name: &str, value: ParamValue) -> Result<ParamValue, ParamError> {
        let index = index_of(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        self.set(index, value)
    }

    /// Names and values of every parameter that differs from its default.
    pub fn changed(&self) -> Vec<(&'static str, ParamValue)> {
        DEFS.iter()
            .filter_map(|d| {
                let v = (d.get)(self);
                (v != d.default_value()).then_some((d.name, v))
            })
            .collect()
    }
}

/// Two parameters whose values must stay in order, and the values that are not.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{lower} ({lower_value}) must be {order} {upper} ({upper_value})")]
pub struct Conflict {
    /// The parameter that must be the smaller.
    pub lower: &'static str,
    /// Its value.
    pub lower_value: f64,
    /// The parameter that must be the larger.
    pub upper: &'static str,
    /// Its value.
    pub upper_value: f64,
    /// "below", or "at most" where the two may be equal.
    order: &'static str,
}

impl Conflict {
    /// The names of the two parameters.
    pub fn names(&self) -> [&'static str; 2] {
        [self.lower, self.upper]
    }
}

impl ParamSet {
    /// The first rule between parameters that these values break, if any. Each value may be
    /// within its own range and still make no sense with another: a motor's thrust range
    /// upside down, an empty cell at a higher voltage than a full one, or battery thresholds
    /// out of order (PX4 documents each threshold as below the one before it).
    pub fn conflict(&self) -> Option<Conflict> {
        let rules = [
            (
                "SV_THR_MIN",
                self.thrust_min,
                "SV_THR_MAX",
                self.thrust_max,
                true,
            ),
            (
                "BAT1_V_EMPTY",
                self.bat_v_empty,
                "BAT1_V_CHARGED",
                self.bat_v_charged,
                false,
            ),
            (
                "BAT_CRIT_THR",
                self.bat_crit_thr,
                "BAT_LOW_THR",
                self.bat_low_thr,
                false,
            ),
            (
                "BAT_EMERGEN_THR",
                self.bat_emergen_thr,
                "BAT_CRIT_THR",
                self.bat_crit_thr,
                false,
            ),
        ];
        rules
            .into_iter()
            .find_map(|(lower, lo, upper, hi, may_equal)| {
                let in_order = if may_equal { lo <= hi } else { lo < hi };
                (!in_order).then_some(Conflict {
                    lower,
                    lower_value: lo,
                    upper,
                    upper_value: hi,
                    order: if may_equal { "at most" } else { "below" },
                })
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_declared_default_is_valid_and_named_within_sixteen_chars() {
        let mut seen = std::collections::HashSet::new();
        for d in DEFS {
            assert!(
                d.name.len() <= MAX_NAME_LEN && d.name.is_ascii(),
                "{}",
                d.name
            );
            assert!(seen.insert(d.name), "duplicate {}", d.name);
            assert!(d.min <= d.default && d.default <= d.max, "{}", d.name);
            assert!(!d.description.is_empty(), "{} has no description", d.name);
            assert_eq!(d.validate(d.default_value()), Ok(d.default_value()));
        }
    }

    #[test]
    fn the_defaults_break_no_rule_and_each_rule_names_both_parameters() {
        assert_eq!(ParamSet::default().conflict(), None);
        let with = |name: &str, v: f64| {
            let mut p = ParamSet::default();
            p.set_by_name(name, ParamValue::Real(v)).unwrap();
            p.conflict()
        };
        let c = with("SV_THR_MIN", 13.0).unwrap();
        assert_eq!(c.names(), ["SV_THR_MIN", "SV_THR_MAX"]);
        assert_eq!(
            c.to_string(),
            "SV_THR_MIN (13) must be at most SV_THR_MAX (12)"
        );
        // Equal thrust limits are a fixed thrust, not a contradiction.
        assert_eq!(with("SV_THR_MIN", 12.0), None);
        let names = |n: &str, v: f64| with(n, v).map(|c| c.names());
        assert_eq!(
            names("BAT1_V_EMPTY", 4.2),
            Some(["BAT1_V_EMPTY", "BAT1_V_CHARGED"])
        );
        assert_eq!(
            names("BAT_CRIT_THR", 0.2),
            Some(["BAT_CRIT_THR", "BAT_LOW_THR"])
        );
        assert_eq!(
            names("BAT_EMERGEN_THR", 0.07),
            Some(["BAT_EMERGEN_THR", "BAT_CRIT_THR"])
        );
    }

    #[test]
    fn struct_defaults_match_the_table() {
        let p = ParamSet::default();
        for (i, d) in DEFS.iter().enumerate() {
            assert_eq!(p.get(i), Some(d.default_value()), "{}", d.name);
        }
    }

    #[test]
    fn out_of_range_and_wrong_type_change_nothing() {
        let mut p = ParamSet::default();
        let before = p.clone();
        assert!(matches!(
            p.set_by_name("SV_PLATE_TRAVEL", ParamValue::Real(99.0)),
            Err(ParamError::OutOfRange { .. })
        ));
        assert!(matches!(
            p.set_by_name("SIM_MODEL", ParamValue::Real(0.5)),
            Err(ParamError::WrongType { .. })
        ));
        assert!(matches!(
            p.set_by_name("SV_ALT_P", ParamValue::Real(f64::NAN)),
            Err(ParamError::NotFinite { .. })
        ));
        assert!(matches!(
            p.set_by_name("NO_SUCH_PARAM", ParamValue::Real(1.0)),
            Err(ParamError::Unknown(_))
        ));
        assert_eq!(p, before);
    }

    #[test]
    fn a_valid_set_is_read_back() {
        let mut p = ParamSet::default();
        p.set_by_name("SV_ALT_P", ParamValue::Real(8.0)).unwrap();
        assert_eq!(p.alt_p, 8.0);
        assert_eq!(p.get_by_name("SV_ALT_P"), Some(ParamValue::Real(8.0)));
        assert_eq!(p.changed(), vec![("SV_ALT_P", ParamValue::Real(8.0))]);
    }
}
