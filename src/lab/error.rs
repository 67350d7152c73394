//! Why the research interface refuses a program's request: a parameter, a start or a command
//! that no vehicle may be given. Nothing changes when one is refused.
//!
//! The words are the parameter table's and the scenario format's ([`crate::scenario::rules`]),
//! so that a program is told what a scenario file's author would be.

use crate::params::{Conflict, ParamError};
use crate::scenario::rules::RuleError;

/// Why a request of a program was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LabError {
    /// A value a command, a start or a model name may not take.
    #[error(transparent)]
    Rule(#[from] RuleError),
    /// A parameter that does not exist, or a value it may not take.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// Parameter values that break a rule between two parameters.
    #[error(transparent)]
    Conflict(#[from] Conflict),
    /// A seed beyond `SIM_SEED`'s range.
    #[error("seed {0} is outside 0 … 2147483647")]
    SeedOutOfRange(i64),
    /// A time to fly that is not a finite time ≥ 0.
    #[error("seconds = {0} must be a finite time ≥ 0")]
    BadDuration(f64),
    /// A batch command with not one action per vehicle.
    #[error("{given} actions for {vehicles} vehicles: give one per vehicle")]
    ActionCount {
        /// Actions given.
        given: usize,
        /// Vehicles in the batch.
        vehicles: usize,
    },
    /// One vehicle's action of a batch command refused.
    #[error("vehicle {vehicle}: {source}")]
    Vehicle {
        /// The vehicle, from 0.
        vehicle: usize,
        /// Why its action was refused.
        source: RuleError,
    },
}
