//! The vehicle's side of its estimator: starting the sensors and the estimator when EKF2_EN
//! asks for them, the commander's estimator checks once a step (what the failsafes and the
//! arming checks read), and waiting for the estimate to converge.

use super::commander::FusionEvent;
use super::geo::GeoPoint;
use super::{Autopilot, Severity};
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
    /// Converged here means what arming needs: the commander's checks pass too (their
    /// position validity counts only after it has held a second).
    pub fn settle(&mut self, max_s: f64) {
        let steps = (max_s / self.flight.dt_s()).ceil() as u64;
        for _ in 0..steps {
            if self.flight.sensing().is_none() || self.estimator_ready() {
                return;
            }
            self.step();
        }
    }

    /// True when the estimator has converged and the commander's checks pass (always on the
    /// truth).
    pub fn estimator_ready(&self) -> bool {
        match self.flight.sensing() {
            None => true,
            Some(s) => {
                s.estimator.status().converged()
                    && self
                        .commander
                        .estimator_check()
                        .is_some_and(|c| c.position_valid())
            }
        }
    }

    /// The commander's estimator checks, once a step before the failsafes look: what they
    /// and the arming checks read. While armed, GNSS fusion stopping and starting is told as
    /// PX4 tells it.
    pub(super) fn check_estimate(&mut self) {
        let now_s = self.time_s();
        let Some(sensing) = self.flight.sensing() else {
            return;
        };
        let event = self.commander.check_estimator(
            now_s,
            sensing.estimator.status(),
            sensing.latest().gps.as_ref(),
            &self.params,
        );
        match event {
            Some(FusionEvent::GnssStopped) => {
                self.say(Severity::Warning, "GNSS data fusion stopped")
            }
            Some(FusionEvent::GnssStarted) => self.say(Severity::Info, "GNSS data fusion started"),
            None => {}
        }
    }

    /// The vehicle knows its position: on the estimate, the commander's checks find its
    /// position and velocity valid (COM_POS_FS_EPH, COM_VEL_FS_EVH); on the truth, the GPS
    /// has not been failed off.
    pub(super) fn knows_position(&self) -> bool {
        if self.flight.sensing().is_none() {
            return !self.failures.gps_off;
        }
        self.commander
            .estimator_check()
            .is_some_and(|c| c.position_valid())
    }

    /// The attitude estimate is valid (always on the truth).
    pub(super) fn knows_attitude(&self) -> bool {
        if self.flight.sensing().is_none() {
            return true;
        }
        let now_s = self.time_s();
        self.commander
            .estimator_check()
            .is_none_or(|c| c.attitude_valid(now_s))
    }

    /// Why the estimator is not ready for a position mode, if it is not (none on the truth).
    pub(super) fn estimator_not_ready(&self) -> Option<super::commander::EstimatorFailure> {
        self.flight.sensing()?;
        match self.commander.estimator_check() {
            Some(c) => c.not_ready(),
            None => Some(super::commander::EstimatorFailure::MissingData),
        }
    }
}
