//! The land detector: from the vehicle's state, when it has touched down and when it has
//! lifted off.
//!
//! Depends only on the plant's state and the flight loop's airborne altitude; knows nothing
//! of modes or arming beyond the flag it is given.

use crate::flight::AIRBORNE_ALT_M;
use crate::model::PlantState;

/// Time on the ground before a touchdown counts as a landing, s.
pub const TOUCHDOWN_CONFIRM_S: f64 = 0.3;
/// Climb rate above which an armed vehicle off the ground counts as flying, m/s.
const LIFTOFF_CLIMB_MPS: f64 = 0.1;

/// A change of the landed state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LandEvent {
    /// The vehicle left the ground.
    Liftoff,
    /// The vehicle has rested on the ground for [`TOUCHDOWN_CONFIRM_S`].
    Touchdown,
}

/// Whether the vehicle is landed, with the memory the detection needs.
#[derive(Clone, Debug)]
pub struct LandDetector {
    landed: bool,
    /// Time on the ground since the last touchdown began, s.
    ground_time_s: f64,
}

impl Default for LandDetector {
    /// Landed, as a vehicle boots.
    fn default() -> LandDetector {
        LandDetector {
            landed: true,
            ground_time_s: 0.0,
        }
    }
}

impl LandDetector {
    /// True when the vehicle is landed.
    pub fn landed(&self) -> bool {
        self.landed
    }

    /// One step of `dt_s` with the vehicle in `state`, its motors `armed` or not: a liftoff
    /// when the vehicle rises above [`AIRBORNE_ALT_M`] (or climbs off the ground armed), a
    /// touchdown once it has rested on the ground for [`TOUCHDOWN_CONFIRM_S`].
    pub fn update(&mut self, state: &PlantState, armed: bool, dt_s: f64) -> Option<LandEvent> {
        let (on_ground, alt_m, climb_mps) = (state.on_ground, -state.pos_ned.z, -state.vel_ned.z);
        if on_ground {
            self.ground_time_s += dt_s;
        } else {
            self.ground_time_s = 0.0;
        }
        if self.landed {
            // Off the ground first: on the estimate, a vehicle standing still can read a few
            // decimetres up.
            if !on_ground && (alt_m > AIRBORNE_ALT_M || (armed && climb_mps > LIFTOFF_CLIMB_MPS)) {
                self.landed = false;
                return Some(LandEvent::Liftoff);
            }
        } else if self.ground_time_s >= TOUCHDOWN_CONFIRM_S {
            self.landed = true;
            return Some(LandEvent::Touchdown);
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn state(alt_m: f64, climb_mps: f64, on_ground: bool) -> PlantState {
        let resting = *crate::flight::FlightLoop::new(&crate::params::ParamSet::default()).state();
        PlantState {
            pos_ned: Vector3::new(0.0, 0.0, -alt_m),
            vel_ned: Vector3::new(0.0, 0.0, -climb_mps),
            on_ground,
            ..resting
        }
    }

    #[test]
    fn an_armed_climb_off_the_ground_is_a_liftoff_and_a_disarmed_one_is_not() {
        let mut d = LandDetector::default();
        let rising = state(0.05, 0.5, false);
        assert_eq!(d.update(&rising, false, 0.001), None);
        assert_eq!(d.update(&rising, true, 0.001), Some(LandEvent::Liftoff));
        assert!(!d.landed());
        let mut high = LandDetector::default();
        assert_eq!(
            high.update(&state(AIRBORNE_ALT_M + 0.01, 0.0, false), false, 0.001),
            Some(LandEvent::Liftoff)
        );
    }

    #[test]
    fn a_touchdown_counts_after_its_confirmation_time_on_the_ground() {
        let mut d = LandDetector::default();
        d.update(&state(5.0, 0.0, false), true, 0.001);
        let ground = state(0.0, 0.0, true);
        let dt = 0.001;
        let steps = (TOUCHDOWN_CONFIRM_S / dt).round() as usize;
        for _ in 0..steps - 1 {
            assert_eq!(d.update(&ground, true, dt), None);
        }
        // A bounce starts the count again.
        d.update(&state(0.01, 0.0, false), true, dt);
        for _ in 0..steps - 1 {
            assert_eq!(d.update(&ground, true, dt), None);
        }
        let events: Vec<_> = (0..3).filter_map(|_| d.update(&ground, true, dt)).collect();
        assert_eq!(events, [LandEvent::Touchdown]);
        assert!(d.landed());
    }
}
