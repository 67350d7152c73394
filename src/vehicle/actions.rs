//! The actions a ground station asks of the vehicle beyond arming and a mode change: takeoff,
//! reposition, orbit, region of interest, the mission's start, current item and landing; the
//! motor test on the ground; failure injection.
//!
//! Part of the autopilot (they act on [`Autopilot`]); domain types only, never MAVLink. Each
//! refusal is a [`Refusal`] the users are told.

use super::failsafe::{Decision, Reason};
use super::failure::{self, FailureKind, FailureUnit};
use super::geo::GeoPoint;
use super::mission::MissionItem;
use super::navigator::Navigator;
use super::navigator::orbit::{OrbitRequest, OrbitYaw};
use super::{AutoMode, Autopilot, FlightMode, Outcome, Refusal, Severity, TargetPoint};
use crate::control::wrap_pi;

/// The longest motor test, s (PX4's).
const MOTOR_TEST_MAX_S: f64 = 3.0;

/// A motor spinning for a test: which, how hard, until when.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct MotorTest {
    /// The motor, 0-based.
    pub motor: usize,
    /// Its thrust, N.
    pub thrust_n: f64,
    /// Time left, s.
    pub remaining_s: f64,
}

impl Autopilot {
    pub(super) fn takeoff(&mut self, alt_amsl_m: Option<f64>, yaw_rad: Option<f64>) -> Outcome {
        let (rel, notice) =
            match Navigator::takeoff_altitude(alt_amsl_m, &self.commander.home(), &self.params) {
                Ok(found) => found,
                Err(why) => return self.deny(why),
            };
        if let Some((text, warning)) = notice.map(|n| n.text()) {
            let severity = if warning {
                Severity::Critical
            } else {
                Severity::Info
            };
            self.say(severity, text);
        }
        if let Some(y) = yaw_rad {
            self.nav.target.yaw_rad = wrap_pi(y);
        }
        if !self.commander.armed() {
            if !self.landed() {
                return self.deny(Refusal::TakeoffDisarmedInAir);
            }
            // As PX4 (and QGroundControl, which arms only after this is accepted): the vehicle
            // waits in AUTO.TAKEOFF and climbs to this altitude as soon as it is armed.
            self.nav.takeoff_alt_m = rel;
            self.commander.enter(FlightMode::Auto(AutoMode::Takeoff));
            self.say(Severity::Info, format!("Takeoff to {rel:.1} m once armed"));
            return Outcome::Accepted;
        }
        // In the air a takeoff never descends: already higher, the vehicle climbs no more
        // and holds its altitude (as PX4, in its words).
        let rel = if !self.landed() && rel < self.alt_above_home_m() {
            self.say(Severity::Critical, "Already higher than takeoff altitude");
            self.alt_above_home_m()
        } else {
            rel
        };
        self.start_takeoff(rel);
        Outcome::Accepted
    }

    /// Climbs to `alt_rel_m` above home where the vehicle is, in AUTO.TAKEOFF.
    pub(super) fn start_takeoff(&mut self, alt_rel_m: f64) {
        let text = self.nav.start_takeoff(alt_rel_m, &self.place());
        self.commander.enter(FlightMode::Auto(AutoMode::Takeoff));
        self.say(Severity::Info, text);
    }

    /// Applies MAV_CMD_INJECT_FAILURE (when SYS_FAILURE_EN allows it) and reacts at once.
    pub(super) fn inject_failure(&mut self, unit: FailureUnit, kind: FailureKind) -> Outcome {
        if self.params.failure_en != 1 {
            return self.deny(Refusal::FailureInjectionDisabled);
        }
        let at = self.state().plate_pos_m;
        let sensors = self
            .flight
            .sensing_mut()
            .map(|s| &mut s.sensors as &mut dyn failure::SensorSink);
        match self.failures.inject(unit, kind, [at.x, at.y], sensors) {
            Ok((severity, text)) => {
                self.flight.set_failed_motors(self.failures.motor_off);
                self.say(severity, text);
                let motor_off = matches!((unit, kind), (FailureUnit::Motor(_), FailureKind::Off));
                if motor_off && self.commander.armed() && !self.landed() {
                    self.apply_failsafe(Decision {
                        reason: Reason::MotorFailure,
                        action: self.failsafe.actions().motor_failure,
                    });
                }
                Outcome::Accepted
            }
            Err(failure::InjectError::Unsupported(text)) => self.unsupported(text),
            Err(failure::InjectError::NoSuchUnit(text)) => self.deny(Refusal::NoSuchUnit(text)),
        }
    }

    pub(super) fn start_mission(&mut self, first: Option<u16>) -> Outcome {
        if self.nav.mission().mission().is_empty() {
            return self.deny(Refusal::MissionStartNoMission);
        }
        if let Some(seq) = first
            && let Err(e) = self.nav.start_mission_at(seq)
        {
            return self.deny(Refusal::MissionStartItem(e));
        }
        if !self.commander.armed() {
            if let Outcome::Denied(why) = self.set_mode(FlightMode::Auto(AutoMode::Mission)) {
                return Outcome::Denied(why);
            }
            return self.arm(false);
        }
        self.set_mode(FlightMode::Auto(AutoMode::Mission))
    }

    pub(super) fn set_mission_current(&mut self, seq: u16, reset_jumps: bool) -> Outcome {
        match self.nav.set_mission_current(seq, reset_jumps) {
            Ok(()) => Outcome::Accepted,
            // The command's definition: FAILED when the item is out of range.
            Err(e) => {
                let why = Refusal::MissionCurrent(e);
                self.say(Severity::Critical, why.to_string());
                Outcome::Failed(why)
            }
        }
    }

    /// Flies to `target` and holds there (AUTO.LOITER).
    pub(super) fn reposition(
        &mut self,
        target: TargetPoint,
        speed_mps: Option<f64>,
        yaw_rad: Option<f64>,
    ) -> Outcome {
        if !self.commander.armed() || self.landed() {
            return self.deny(Refusal::RepositionNotFlying);
        }
        let cruise = self.nav.cruise_speed(&self.params);
        let s = *self.state();
        match self
            .nav
            .reposition(&self.frame, &s, target, speed_mps, yaw_rad, cruise)
        {
            Ok(()) => {
                self.commander.enter(FlightMode::Auto(AutoMode::Loiter));
                Outcome::Accepted
            }
            Err(why) => self.deny(why),
        }
    }

    /// Circles a point (ORBIT); a new orbit while orbiting changes what it gives.
    pub(super) fn start_orbit(
        &mut self,
        radius_m: Option<f64>,
        speed_mps: Option<f64>,
        yaw: Option<OrbitYaw>,
        center: TargetPoint,
    ) -> Outcome {
        if !self.commander.armed() || self.landed() {
            return self.deny(Refusal::OrbitNotFlying);
        }
        if !self.has_position() {
            return self.deny(Refusal::ModeNeedsPosition(FlightMode::Orbit));
        }
        let here = self.here();
        let geo_here = self.frame.to_geo(&here.pos_ned);
        let center_ne = match (center.lat_deg, center.lon_deg) {
            (Some(lat), Some(lon)) => {
                let point = GeoPoint {
                    lat_deg: lat,
                    lon_deg: lon,
                    alt_amsl_m: geo_here.alt_amsl_m,
                };
                let ned = self.frame.to_ned(&point);
                if !point.is_valid() || ned.xy().norm() > 100_000.0 {
                    return self.deny(Refusal::OrbitOutOfReach);
                }
                Some(ned.xy())
            }
            _ => None,
        };
        let down_m = match center.alt_amsl_m {
            Some(alt) => {
                let down = self.frame.origin.alt_amsl_m - alt;
                // The ground is flat at the local origin's height (down = 0).
                if !(-10_000.0..=0.0).contains(&down) {
                    return self.deny(Refusal::OrbitOutOfReach);
                }
                Some(down)
            }
            None => None,
        };
        let req = OrbitRequest {
            radius_m,
            speed_mps,
            yaw,
            center_ne,
            down_m,
        };
        self.nav
            .orbit(self.commander.mode(), &req, &here, &self.params);
        self.commander.enter(FlightMode::Orbit);
        Outcome::Accepted
    }

    /// Faces `point` in the AUTO modes from now on, or no longer (None).
    pub(super) fn set_roi(&mut self, point: Option<GeoPoint>) -> Outcome {
        match point {
            Some(p) if !p.is_valid() => self.deny(Refusal::RoiInvalid),
            Some(p) => {
                self.nav.roi_ned = Some(self.frame.to_ned(&p));
                Outcome::Accepted
            }
            None => {
                self.nav.roi_ned = None;
                Outcome::Accepted
            }
        }
    }

    /// Flies the mission from its first DO_LAND_START item on (AUTO.MISSION).
    pub(super) fn land_start(&mut self) -> Outcome {
        if !self.commander.armed() || self.landed() {
            return self.deny(Refusal::LandStartNotFlying);
        }
        let Some(seq) = self
            .nav
            .mission()
            .mission()
            .items()
            .iter()
            .position(|i| *i == MissionItem::LandStart)
        else {
            return self.deny(Refusal::LandStartNone);
        };
        if let Err(why) = self.nav.set_mission_current(seq as u16, false) {
            return self.deny(Refusal::MissionCurrent(why));
        }
        if self.commander.mode() != FlightMode::Auto(AutoMode::Mission) {
            self.enter_mode(FlightMode::Auto(AutoMode::Mission));
        }
        self.say(Severity::Info, format!("Landing: mission from item {seq}"));
        Outcome::Accepted
    }

    /// Spins `motor` at `fraction` of SV_THR_MAX for `duration_s` (at most 3 s), disarmed on
    /// the ground and with COM_MOT_TEST_EN; a `fraction` of None stops the test.
    pub(super) fn motor_test(
        &mut self,
        motor: usize,
        fraction: Option<f64>,
        duration_s: f64,
    ) -> Outcome {
        let Some(fraction) = fraction else {
            self.motor_test = None;
            return Outcome::Accepted;
        };
        if self.params.mot_test_en == 0 {
            return self.deny(Refusal::MotorTestDisabled);
        }
        if self.commander.armed() || !self.landed() {
            return self.deny(Refusal::MotorTestArmed);
        }
        if motor >= 4 {
            return self.deny(Refusal::MotorTestNoMotor(motor + 1));
        }
        let duration = duration_s.clamp(0.0, MOTOR_TEST_MAX_S);
        self.motor_test = (duration > 0.0).then(|| MotorTest {
            motor,
            thrust_n: fraction.clamp(0.0, 1.0) * self.params.thrust_max,
            remaining_s: duration,
        });
        Outcome::Accepted
    }

    /// The motor thrusts of a running motor test this step, N, counting its time down; none
    /// when no test runs (arming stops one).
    pub(super) fn motor_test_thrusts(&mut self, dt_s: f64) -> Option<[f64; 4]> {
        if self.commander.armed() {
            self.motor_test = None;
        }
        let t = self.motor_test.as_mut()?;
        t.remaining_s -= dt_s;
        let (motor, thrust_n) = (t.motor, t.thrust_n);
        if t.remaining_s <= 0.0 {
            self.motor_test = None;
        }
        let mut thrusts = [self.params.thrust_min; 4];
        thrusts[motor] = thrust_n.max(self.params.thrust_min);
        Some(thrusts)
    }
}

impl Autopilot {
    /// Starts the vehicle again as a reboot of a real autopilot in SITL would: on the ground
    /// where it booted, disarmed, in POSCTL, battery full, nothing broken, no failsafe, and the
    /// physics running again if it had diverged. What a real autopilot keeps in its storage
    /// is kept: the parameters, the mission (to be flown from its first item), the fence and
    /// the rally points. The simulation clock runs on. Denied while armed, as PX4 does.
    pub(super) fn reboot(&mut self) -> Outcome {
        if let Err(why) = self.commander.check_reboot() {
            return self.deny(why);
        }
        let yaw = self.commander.home_yaw_rad();
        let mut fresh = Autopilot::new(self.params.clone(), self.frame.origin, yaw);
        // The old flight loop carries the clock and the wind's noise sequence on.
        std::mem::swap(&mut fresh.flight, &mut self.flight);
        fresh.flight.plant.place(nalgebra::Vector3::zeros(), yaw);
        // The sensors and the estimator start again too, cold, with the parameters in force.
        super::estimation::start(&mut fresh.flight, &fresh.params, fresh.frame.origin);
        fresh.flight.controller.reset();
        fresh.flight.controller.reset_plates();
        fresh.flight.set_failed_motors([false; 4]);
        fresh.nav.keep_mission_from(&self.nav);
        fresh.fence = std::mem::take(&mut self.fence);
        fresh.rally = std::mem::take(&mut self.rally);
        fresh.events = std::mem::take(&mut self.events);
        fresh.reboots = self.reboots + 1;
        fresh.wall_s = self.wall_s;
        *self = fresh;
        self.say(Severity::Notice, "Rebooted: disarmed at the boot position");
        // The simulation's step is the process's, shared by every vehicle it runs and by the
        // clock that paces them: a new SIM_RATE_HZ waits for svquad itself to start again.
        let running_hz = (1.0 / self.flight.dt_s()).round();
        if f64::from(self.params.rate_hz) != running_hz {
            self.say(
                Severity::Warning,
                format!(
                    "SIM_RATE_HZ {} applies when svquad restarts; the simulation runs on at {running_hz} Hz",
                    self.params.rate_hz
                ),
            );
        }
        Outcome::Accepted
    }
}

#[cfg(test)]
mod tests;
