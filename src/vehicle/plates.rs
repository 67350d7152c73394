//! The plates as the autopilot commands them: the user's setpoint and mode, checked against
//! the travel, and what the plate controllers follow when a plate is stuck.
//!
//! Part of the autopilot; the plate control laws themselves live in [`crate::control`].

use super::{Autopilot, Outcome, PlateError, Refusal};
use crate::control::{PlateMode, PlateSetpoint};

/// How far past the plate travel a setpoint may be and still mean the stop (f32 rounding), m.
const TRAVEL_TOLERANCE_M: f64 = 1e-6;

impl Autopilot {
    /// Why plate setpoints `ep1`, `ep2` (m, None = keep) cannot be applied, if they cannot:
    /// not finite, or beyond the plates' travel.
    pub fn plate_setpoint_error(&self, ep1: Option<f64>, ep2: Option<f64>) -> Option<PlateError> {
        let travel = self.params.plate_travel;
        [("EP1", ep1), ("EP2", ep2)]
            .into_iter()
            .find_map(|(plate, v)| match v {
                Some(value) if !value.is_finite() => Some(PlateError::NotFinite { plate, value }),
                // A value sent as f32 may sit a hair beyond the stop it names.
                Some(value) if value.abs() > travel + TRAVEL_TOLERANCE_M => {
                    Some(PlateError::BeyondTravel {
                        plate,
                        value,
                        travel,
                    })
                }
                _ => None,
            })
    }

    pub(super) fn set_plates(
        &mut self,
        ep1: Option<f64>,
        ep2: Option<f64>,
        mode: Option<PlateMode>,
    ) -> Outcome {
        if let Some(why) = self.plate_setpoint_error(ep1, ep2) {
            return self.deny(Refusal::Plates(why));
        }
        let travel = self.params.plate_travel;
        if let Some(v) = ep1 {
            self.plates.pos_m[0] = v.clamp(-travel, travel);
        }
        if let Some(v) = ep2 {
            self.plates.pos_m[1] = v.clamp(-travel, travel);
        }
        if let Some(m) = mode {
            self.plates.mode = m;
        }
        Outcome::Accepted
    }

    /// The plate setpoint the plate controllers follow: the user's, except that a stuck plate
    /// is held where it stuck, and while one is stuck plate assist and locking are suspended
    /// (the free plate is held retracted; in MANUAL it keeps following its setpoint).
    pub(super) fn followed_plates(&self) -> PlateSetpoint {
        let stuck = self.failures.plate_stuck_m;
        if stuck.iter().all(Option::is_none) {
            return self.plates;
        }
        let free = |k: usize| match self.plates.mode {
            PlateMode::Manual => self.plates.pos_m[k],
            PlateMode::Assist | PlateMode::Locked => 0.0,
        };
        PlateSetpoint {
            mode: PlateMode::Manual,
            pos_m: [stuck[0].unwrap_or(free(0)), stuck[1].unwrap_or(free(1))],
        }
    }
}

#[cfg(test)]
mod tests;
