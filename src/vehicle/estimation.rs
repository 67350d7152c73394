//! The vehicle's side of its estimator: starting the sensors and the estimator when EKF2_EN
//! asks for them, and waiting for the estimate to converge.

use super::Autopilot;
use super::geo::GeoPoint;
use crate::flight::FlightLoop;
use crate::params::ParamSet;

/// Starts `flight`'s sensors and estimator, cold, when `params` ask for them (EKF2_EN = 1),
/// its local frame centred on `home`; otherwise it flies on the truth.
pub(super) fn start(flight: &mut FlightLoop, params: &ParamSet, home: GeoPoint) {
    if params.ekf2_en == 1 {
        flight.start_sensing(params, home.into());
    } else {
        flight.stop_sensing();
    }
}

impl Autopilot {
    /// Runs the vehicle where it booted, disarmed, until its estimator has converged (at most
    /// `max_s` of simulation time): a vehicle that has been powered on a while, as a ground
    /// station usually meets a PX4 SITL. On the truth there is nothing to wait for.
    pub fn settle(&mut self, max_s: f64) {
        let steps = (max_s / self.flight.dt_s()).ceil() as u64;
        for _ in 0..steps {
            match self.flight.sensing() {
                Some(s) if !s.estimator.status().converged() => self.step(),
                _ => return,
            }
        }
    }
}
