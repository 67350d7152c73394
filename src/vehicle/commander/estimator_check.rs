//! The commander's estimator checks, as PX4's `EstimatorChecks` (HealthAndArmingChecks): whether
//! the estimate's position and velocity are valid enough to fly a position mode on
//! (COM_POS_FS_EPH, COM_VEL_FS_EVH, with PX4's hysteresis), and why arming waits for the
//! estimator ("Preflight Fail: …", in PX4's words).
//!
//! Reads the estimator's [`Status`] and the latest GPS sample, and nothing else; depends on
//! the estimator's and the sensors' types and on the parameters.

use crate::estimator::Status;
use crate::params::ParamSet;
use crate::sensors::{FixType, GpsSample};

/// A validity that has failed must pass this long before it counts again, s (PX4's
/// `checkPosVelValidity` probation, fixed at 1 s since PX4 v1.14; PX4 ≤ 1.13 called it
/// COM_POS_FS_DELAY with the same default).
pub const PROBATION_S: f64 = 1.0;
/// Once valid, an accuracy may grow this many times its threshold before it fails (PX4's
/// hysteresis: the position-loss failsafe fires at 2.5 × COM_POS_FS_EPH).
pub const VALID_ACCURACY_FACTOR: f64 = 2.5;
/// The IMU may be silent this long before the attitude counts as invalid, s (PX4: an
/// attitude or angular velocity older than 1 s).
pub const ATTITUDE_TIMEOUT_S: f64 = 1.0;

/// Why the estimator is not ready for a position mode, in PX4's words (estimatorCheck.cpp).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum EstimatorFailure {
    /// The filter has not started (PX4: no estimator status yet).
    #[error("ekf2 missing data")]
    MissingData,
    /// No heading source has aligned the yaw.
    #[error("no heading reference")]
    NoHeading,
    /// The receiver has no 3D fix.
    #[error("GPS fix too low")]
    GpsFix,
    /// Fewer satellites than EKF2_REQ_NSATS.
    #[error("not enough GPS Satellites")]
    GpsSatellites,
    /// EPH above EKF2_REQ_EPH.
    #[error("GPS Horizontal Pos Error too high")]
    GpsHorizontalError,
    /// EPV above EKF2_REQ_EPV.
    #[error("GPS Vertical Pos Error too high")]
    GpsVerticalError,
    /// Speed accuracy above EKF2_REQ_SACC.
    #[error("GPS Speed Accuracy too low")]
    GpsSpeedAccuracy,
    /// The GPS passes its checks (or gives nothing) but is not fused yet (EKF2_REQ_GPS_H).
    #[error("Estimator not using GPS")]
    NotUsingGps,
}

/// One validity with PX4's hysteresis in level and time.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Validity {
    valid: bool,
    last_fail_s: f64,
}

impl Validity {
    /// Failed at `now_s` (PX4 starts every validity failed at boot).
    fn failed_at(now_s: f64) -> Validity {
        Validity {
            valid: false,
            last_fail_s: now_s,
        }
    }

    /// PX4's `checkPosVelValidity`: valid data whose accuracy is below `required` (2.5 times
    /// it while valid) for [`PROBATION_S`] becomes valid; anything else fails at once.
    fn update(&mut self, now_s: f64, data_valid: bool, accuracy: f64, required: f64) {
        let limit = if self.valid {
            required * VALID_ACCURACY_FACTOR
        } else {
            required
        };
        if data_valid && accuracy < limit {
            if !self.valid && now_s > self.last_fail_s + PROBATION_S {
                self.valid = true;
            }
        } else {
            self.valid = false;
            self.last_fail_s = now_s;
        }
    }
}

/// What the estimator checks found at the last update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorCheck {
    local_position: Validity,
    local_velocity: Validity,
    /// When the IMU last gave both gyro and accelerometer samples, s.
    imu_ok_at_s: f64,
    /// GPS was being fused at the last update (for "GNSS data fusion stopped").
    gps_fused: bool,
    /// The position has been aided since the estimator last held a fake position: only then
    /// is dead-reckoning a position at all.
    aided: bool,
    /// Why a position mode would not arm now, if it would not.
    not_ready: Option<EstimatorFailure>,
}

/// What changed at an update that the users are told of while armed (PX4's estimatorCheck).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FusionEvent {
    /// "GNSS data fusion stopped".
    GnssStopped,
    /// "GNSS data fusion started".
    GnssStarted,
}

impl EstimatorCheck {
    /// Checks that start failed at `now_s`, as PX4's at boot.
    pub fn new(now_s: f64) -> EstimatorCheck {
        EstimatorCheck {
            local_position: Validity::failed_at(now_s),
            local_velocity: Validity::failed_at(now_s),
            imu_ok_at_s: now_s,
            gps_fused: false,
            aided: false,
            not_ready: Some(EstimatorFailure::MissingData),
        }
    }

    /// Looks at the estimator's `status` and the latest GPS sample `gps` at `now_s`.
    pub fn update(
        &mut self,
        now_s: f64,
        status: &Status,
        gps: Option<&GpsSample>,
        params: &ParamSet,
    ) -> Option<FusionEvent> {
        // EKF2's local position is valid while aided, or dead-reckoning within
        // EKF2_NOAID_TOUT of the last aiding; once it holds a fake position it is not.
        let holding = status.fake_pos_fused || !status.tilt_aligned || !status.initialised;
        self.aided = (self.aided || status.gps_fused) && !holding;
        let xy_valid = !holding && (status.gps_fused || (self.aided && status.dead_reckoning));
        let eph_limit = if params.pos_fs_eph < 0.0 {
            f64::INFINITY
        } else {
            params.pos_fs_eph
        };
        self.local_position
            .update(now_s, xy_valid, status.pos_horiz_accuracy_m, eph_limit);
        self.local_velocity.update(
            now_s,
            xy_valid,
            status.vel_horiz_accuracy_m_s,
            params.vel_fs_evh,
        );
        if status.imu_ok {
            self.imu_ok_at_s = now_s;
        }
        self.not_ready = Self::readiness(status, gps, params);
        let event = match (self.gps_fused, status.gps_fused) {
            (true, false) => Some(FusionEvent::GnssStopped),
            (false, true) => Some(FusionEvent::GnssStarted),
            _ => None,
        };
        self.gps_fused = status.gps_fused;
        event
    }

    /// The estimate's horizontal position and velocity are valid (PX4's failsafe flags
    /// local_position_invalid and local_velocity_invalid both clear).
    pub fn position_valid(&self) -> bool {
        self.local_position.valid && self.local_velocity.valid
    }

    /// The attitude estimate is valid: the IMU has been heard within
    /// [`ATTITUDE_TIMEOUT_S`].
    pub fn attitude_valid(&self, now_s: f64) -> bool {
        now_s - self.imu_ok_at_s <= ATTITUDE_TIMEOUT_S
    }

    /// Why a position mode would not arm now (the first of PX4's reasons that applies).
    pub fn not_ready(&self) -> Option<EstimatorFailure> {
        if self.position_valid() {
            None
        } else {
            self.not_ready.or(Some(EstimatorFailure::NotUsingGps))
        }
    }

    fn readiness(
        status: &Status,
        gps: Option<&GpsSample>,
        params: &ParamSet,
    ) -> Option<EstimatorFailure> {
        if !status.initialised || !status.tilt_aligned {
            return Some(EstimatorFailure::MissingData);
        }
        if !status.yaw_aligned {
            return Some(EstimatorFailure::NoHeading);
        }
        if status.gps_fused {
            return None;
        }
        // EKF2's GPS checks, in the order PX4 reports them.
        let why = gps.and_then(|g| {
            if g.fix_type != FixType::Fix3D {
                Some(EstimatorFailure::GpsFix)
            } else if i32::from(g.satellites_used) < params.ekf2_req_nsats {
                Some(EstimatorFailure::GpsSatellites)
            } else if g.eph_m > params.ekf2_req_eph {
                Some(EstimatorFailure::GpsHorizontalError)
            } else if g.epv_m > params.ekf2_req_epv {
                Some(EstimatorFailure::GpsVerticalError)
            } else if g.speed_accuracy_m_s > params.ekf2_req_sacc {
                Some(EstimatorFailure::GpsSpeedAccuracy)
            } else {
                None
            }
        });
        Some(why.unwrap_or(EstimatorFailure::NotUsingGps))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn converged() -> Status {
        Status {
            initialised: true,
            tilt_aligned: true,
            yaw_aligned: true,
            gps_checks_passed: true,
            gps_fused: true,
            pos_horiz_accuracy_m: 0.5,
            imu_ok: true,
            ..Status::default()
        }
    }

    #[test]
    fn the_position_counts_only_after_a_second_of_passing_and_fails_at_once() {
        let p = ParamSet::default();
        let mut c = EstimatorCheck::new(0.0);
        let s = converged();
        c.update(0.5, &s, None, &p);
        assert!(!c.position_valid());
        c.update(1.01, &s, None, &p);
        assert!(c.position_valid() && c.not_ready().is_none());
        // The fake position (no aiding for EKF2_NOAID_TOUT) ends it at once.
        let lost = Status {
            gps_fused: false,
            fake_pos_fused: true,
            ..s
        };
        assert_eq!(
            c.update(2.0, &lost, None, &p),
            Some(FusionEvent::GnssStopped)
        );
        assert!(!c.position_valid());
        assert_eq!(c.not_ready(), Some(EstimatorFailure::NotUsingGps));
        assert_eq!(c.update(2.5, &s, None, &p), Some(FusionEvent::GnssStarted));
        assert!(!c.position_valid());
        c.update(3.1, &s, None, &p);
        assert!(c.position_valid());
    }

    #[test]
    fn the_accuracy_fails_at_two_and_a_half_times_com_pos_fs_eph_once_valid() {
        let p = ParamSet::default();
        let mut c = EstimatorCheck::new(0.0);
        let at = |eph| Status {
            pos_horiz_accuracy_m: eph,
            ..converged()
        };
        // Above COM_POS_FS_EPH it never becomes valid...
        c.update(2.0, &at(p.pos_fs_eph + 0.1), None, &p);
        assert!(!c.position_valid());
        c.update(3.5, &at(p.pos_fs_eph - 0.1), None, &p);
        assert!(c.position_valid());
        // ...but once valid it holds up to 2.5 times it.
        c.update(4.0, &at(2.4 * p.pos_fs_eph), None, &p);
        assert!(c.position_valid());
        c.update(4.5, &at(2.6 * p.pos_fs_eph), None, &p);
        assert!(!c.position_valid());
    }

    #[test]
    fn arming_waits_with_px4s_words_for_each_stage_of_convergence() {
        let p = ParamSet::default();
        let mut c = EstimatorCheck::new(0.0);
        let cold = Status::default();
        c.update(0.1, &cold, None, &p);
        assert_eq!(
            c.not_ready().map(|e| e.to_string()).as_deref(),
            Some("ekf2 missing data")
        );
        let levelled = Status {
            yaw_aligned: false,
            gps_fused: false,
            ..converged()
        };
        c.update(0.2, &levelled, None, &p);
        assert_eq!(c.not_ready(), Some(EstimatorFailure::NoHeading));
        let waiting = Status {
            gps_fused: false,
            ..converged()
        };
        c.update(0.3, &waiting, None, &p);
        assert_eq!(
            c.not_ready().map(|e| e.to_string()).as_deref(),
            Some("Estimator not using GPS")
        );
    }

    #[test]
    fn the_attitude_is_invalid_a_second_after_the_imu_stops() {
        let p = ParamSet::default();
        let mut c = EstimatorCheck::new(0.0);
        c.update(1.0, &converged(), None, &p);
        let silent = Status {
            imu_ok: false,
            ..converged()
        };
        c.update(1.5, &silent, None, &p);
        assert!(c.attitude_valid(1.5));
        c.update(2.1, &silent, None, &p);
        assert!(!c.attitude_valid(2.1));
    }
}
