//! The autopilot: one vehicle's flight software, stepped at the fixed rate on simulation time.
//!
//! [`Autopilot`] holds the parts, dispatches commands to them, carries out what they decide
//! and runs the step in its order; each job has its own room, after PX4's seams, and the
//! parts own their state and return decisions:
//!
//! - [`commander`]: the mode, arming and its pre-arm checks, mode transitions and their
//!   refusals, what a failsafe's decision comes to, and home; the typed refusals
//!   ([`Refusal`], [`PrearmFailure`]);
//! - [`navigator`]: takeoff, hold, goto, return, land, and the mission executor
//!   ([`mission`]);
//! - [`land`]: the land detector;
//! - [`failsafe`]: one typed action per cause, decoded from the parameters, and the order in
//!   which causes are acted on;
//! - [`setpoint`]: the controller's setpoint for each mode;
//! - [`inputs`]: what is heard from outside, and the two clocks ([`Moment`]);
//! - `actions`: what a ground station asks beyond arming and a mode change (takeoff,
//!   reposition, orbit, the mission's start, the motor test, failure injection); `uploads`:
//!   the mission, geofence and rally points it stores; `status`: what the outside reads;
//! - [`plates`], [`battery`], [`failure`] (injected failures), [`fence`] and [`geo`].
//!
//! May depend on the flight loop ([`crate::flight`]) and everything below it (control laws,
//! plant, parameters); speaks domain types ([`Command`], [`FlightMode`], [`OffboardSetpoint`])
//! and never MAVLink, which translates to and from them above.
//!
//! Depends on: params, model, control, flight, sensors, estimator.

mod actions;
mod battery;
mod calibration;
pub mod commander;
mod estimation;
pub mod failsafe;
mod failure;
pub mod fence;
pub mod geo;
pub mod inputs;
pub mod land;
pub mod navigator;
mod plates;
pub mod px4_mode;
mod setpoint;
mod status;
mod types;
mod uploads;

pub use battery::{Battery, rotor_power_w};
pub use calibration::{CalibrationKind, CalibrationRequest};
pub use commander::{PlateError, PrearmFailure, Refusal};
pub use failure::{FailureKind, FailureUnit, Failures};
pub use inputs::{Moment, SetpointError};
pub use navigator::mission;
pub use types::*;

use crate::control::{PlateMode, PlateSetpoint, Setpoint};
use crate::flight::{FlightLoop, asks_to_leave_ground, down};
use crate::params::ParamSet;
use commander::{Armed, Commander, Disarmed, ModeChange, Readiness, Response};
use failsafe::{Decision, Failsafe};
use fence::Fence;
use geo::{GeoPoint, LocalFrame};
use inputs::Inputs;
use land::{LandDetector, LandEvent};
use mission::{Effect, RallyPoint, Situation};
use nalgebra::Vector3;
use navigator::{NavEvent, Navigator, Place, Target};
use setpoint::{Flying, latch_stick_holds};

/// The simulated autopilot and the vehicle it flies.
#[derive(Clone, Debug)]
pub struct Autopilot {
    params: ParamSet,
    flight: FlightLoop,
    /// The local frame's origin: where the vehicle booted (PX4's EKF origin). Fixed.
    frame: LocalFrame,
    /// The mode, arming and home.
    commander: Commander,
    landed_state: LandedState,
    land: LandDetector,
    nav: Navigator,
    plates: PlateSetpoint,
    inputs: Inputs,
    failsafe: Failsafe,
    battery: Battery,
    events: Vec<StatusEvent>,
    last_ctrl: [f64; 4],
    fence: Fence,
    rally: Vec<RallyPoint>,
    /// Injected failures.
    failures: Failures,
    /// The wall time, s, as last told ([`Autopilot::set_wall_time`]); none in a purely
    /// simulated run.
    wall_s: Option<f64>,
    /// Reboots since svquad started.
    reboots: u32,
    /// The motor test running, if any.
    motor_test: Option<actions::MotorTest>,
    /// The sensor calibration running, if any.
    calibration: Option<calibration::Calibration>,
    /// Parameters the vehicle changed itself (a calibration's results), not yet announced.
    param_changes: Vec<usize>,
}

impl Autopilot {
    /// A disarmed vehicle on the ground at `home`, heading `home_yaw_rad`, in POSCTL.
    pub fn new(params: ParamSet, home: GeoPoint, home_yaw_rad: f64) -> Autopilot {
        let mut flight = FlightLoop::new(&params);
        flight.plant.place(Vector3::zeros(), home_yaw_rad);
        estimation::start(&mut flight, &params, home);
        let plates = PlateSetpoint {
            mode: PlateMode::from_index(params.plate_mode),
            pos_m: [0.0; 2],
        };
        let battery = Battery::new(
            params.bat_capacity,
            params.bat_n_cells.max(1) as u32,
            params.bat_v_charged,
            params.bat_v_empty,
        );
        Autopilot {
            failsafe: Failsafe::new(&params),
            params,
            flight,
            frame: LocalFrame { origin: home },
            commander: Commander::new(home, home_yaw_rad),
            landed_state: LandedState::OnGround,
            land: LandDetector::default(),
            nav: Navigator::new(home_yaw_rad),
            plates,
            inputs: Inputs::default(),
            battery,
            events: Vec::new(),
            last_ctrl: [0.0; 4],
            fence: Fence::default(),
            rally: Vec::new(),
            failures: Failures::default(),
            wall_s: None,
            reboots: 0,
            motor_test: None,
            calibration: None,
            param_changes: Vec::new(),
        }
    }

    /// Runs the mission one step (AUTO.MISSION, armed) and applies what it did.
    fn mission_step(&mut self, dt_s: f64) {
        if self.commander.mode() != FlightMode::Auto(AutoMode::Mission) || !self.commander.armed() {
            self.nav.guidance = None;
            return;
        }
        let s = self.state();
        let situation = Situation {
            pos_ned: s.pos_ned,
            yaw_rad: s.euler().2,
            landed: self.landed(),
            frame: self.frame,
            home: self.commander.home(),
            nav_acc_rad_m: self.params.nav_acc_rad,
            takeoff_alt_m: self.params.takeoff_alt,
            cruise_mps: self.nav.cruise_speed(&self.params),
            yaw_err_rad: self.params.yaw_err.to_radians(),
            dt_s,
        };
        let (effects, rtl) = self.nav.fly_mission(&situation);
        for e in effects {
            match e {
                // A refusal is told to the user; the mission goes on.
                Effect::SetPlates { ep1_m, ep2_m, mode } => {
                    self.set_plates(ep1_m, ep2_m, mode);
                }
                Effect::Warn(text) => self.say(Severity::Warning, text),
                Effect::Roi(at) => self.nav.roi_ned = at,
                Effect::Reached(_) => {}
            }
        }
        if rtl {
            self.say(Severity::Info, "Mission: returning to launch");
            self.enter_mode(FlightMode::Auto(AutoMode::Rtl));
        }
    }

    // ----- Where the vehicle is -----

    /// True when the land detector says the vehicle is on the ground.
    fn landed(&self) -> bool {
        self.land.landed()
    }

    /// The current position and heading as a hold target.
    fn here(&self) -> Target {
        let s = self.state();
        Target {
            pos_ned: s.pos_ned,
            yaw_rad: s.euler().2,
            speed_mps: None,
        }
    }

    fn place(&self) -> Place {
        Navigator::place(
            self.here(),
            self.commander.home_ned(),
            self.alt_above_home_m(),
        )
    }

    // ----- Commands -----

    /// Carries out `cmd` and says how it went.
    pub fn command(&mut self, cmd: Command) -> Outcome {
        match cmd {
            Command::Arm { force } => self.arm(force),
            Command::Disarm { force } => self.disarm(force),
            Command::Takeoff {
                alt_amsl_m,
                yaw_rad,
            } => self.takeoff(alt_amsl_m, yaw_rad),
            Command::Land { yaw_rad } => {
                if let Some(y) = yaw_rad {
                    self.nav.target.yaw_rad = y;
                }
                self.set_mode(FlightMode::Auto(AutoMode::Land))
            }
            Command::ReturnToLaunch => self.set_mode(FlightMode::Auto(AutoMode::Rtl)),
            Command::SetMode(mode) => self.set_mode(mode),
            Command::Reposition {
                target,
                speed_mps,
                yaw_rad,
            } => self.reposition(target, speed_mps, yaw_rad),
            Command::Orbit {
                radius_m,
                speed_mps,
                yaw,
                center,
            } => self.start_orbit(radius_m, speed_mps, yaw, center),
            Command::SetRoi(point) => self.set_roi(point),
            Command::LandStart => self.land_start(),
            Command::MotorTest {
                motor,
                fraction,
                duration_s,
            } => self.motor_test(motor, fraction, duration_s),
            Command::ChangeSpeed { speed_mps } => {
                self.nav.change_speed(self.commander.mode(), speed_mps);
                Outcome::Accepted
            }
            Command::SetHome { use_current, point } => self.set_home(use_current, point),
            Command::SetPlates { ep1_m, ep2_m, mode } => self.set_plates(ep1_m, ep2_m, mode),
            Command::StartMission { first } => self.start_mission(first),
            Command::InjectFailure { unit, kind } => self.inject_failure(unit, kind),
            Command::SetMissionCurrent { seq, reset_jumps } => {
                self.set_mission_current(seq, reset_jumps)
            }
            Command::Reboot => self.reboot(),
            Command::Calibrate(request) => self.calibrate(request),
        }
    }

    /// Refuses a request that the vehicle cannot even express as a [`Command`] (a bad mode
    /// number, say), telling the user why.
    pub fn refuse(&mut self, text: String) -> Outcome {
        self.deny(Refusal::Request(text))
    }

    /// Refuses a request the vehicle does not simulate, telling the user why.
    pub fn unsupported(&mut self, text: String) -> Outcome {
        self.say(Severity::Warning, text);
        Outcome::Unsupported
    }

    // ----- The commander's decisions, carried out -----

    /// Why the vehicle would refuse to arm now without force, if it would: the pre-arm
    /// checks, also what SYS_STATUS reports as MAV_SYS_STATUS_PREARM_CHECK.
    pub fn prearm_check(&self) -> Result<(), PrearmFailure> {
        self.commander.prearm_check(&self.readiness())
    }

    /// What the commander's checks look at, now.
    fn readiness(&self) -> Readiness {
        let mission = self.nav.mission();
        Readiness {
            landed: self.landed(),
            has_position: self.has_position(),
            estimator: self.estimator_not_ready(),
            sticks_fresh: self.sticks_fresh(),
            offboard_fresh: self.offboard_fresh(),
            battery_remaining: self.battery.remaining(),
            mission_empty: mission.mission().is_empty(),
            mission_can_start_on_ground: mission.can_start_on_ground(),
        }
    }

    fn arm(&mut self, force: bool) -> Outcome {
        let (r, now, pos_ned) = (self.readiness(), self.moment(), self.state().pos_ned);
        match self.commander.arm(force, &r, now, pos_ned, &self.frame) {
            Ok(Armed::Already) => {}
            Ok(Armed::Now { takeoff }) => {
                self.flight.controller.reset();
                if r.landed {
                    self.nav.target = self.here();
                }
                self.say(Severity::Info, "Armed");
                if takeoff {
                    // The altitude of a takeoff command sent before arming, or MIS_TAKEOFF_ALT.
                    self.start_takeoff(self.nav.takeoff_alt_m);
                }
            }
            Err(why) => return self.deny(why),
        }
        Outcome::Accepted
    }

    fn disarm(&mut self, force: bool) -> Outcome {
        match self.commander.check_disarm(force, self.landed()) {
            Ok(Disarmed::Already) => Outcome::Accepted,
            Ok(Disarmed::Now) => {
                self.do_disarm("Disarmed");
                Outcome::Accepted
            }
            Err(why) => self.deny(why),
        }
    }

    /// Stops the motors, saying `why`.
    fn do_disarm(&mut self, why: &str) {
        self.commander.disarm_now();
        self.flight.controller.reset();
        self.say(Severity::Info, why.to_string());
        // A mission flown to the end and landed starts over next time (as PX4).
        if self.landed() {
            self.nav.rewind_completed_mission();
        }
    }

    /// Disarms a landed vehicle once its delay has passed, unless it is asked to climb.
    fn auto_disarm(&mut self) {
        let Some(why) = self
            .commander
            .auto_disarm(self.landed(), self.moment(), &self.params)
        else {
            return;
        };
        let hover_n = self.flight.plant.airframe().hover_thrust_n();
        if !asks_to_leave_ground(&self.current_setpoint(), hover_n) {
            self.do_disarm(why);
        }
    }

    /// Switches mode if the vehicle's state allows it.
    fn set_mode(&mut self, mode: FlightMode) -> Outcome {
        match self.commander.check_mode(mode, &self.readiness()) {
            Ok(ModeChange::Already) => Outcome::Accepted,
            Ok(ModeChange::Enter) => {
                self.enter_mode(mode);
                Outcome::Accepted
            }
            Err(why) => self.deny(why),
        }
    }

    /// Enters `mode`, the navigator setting up its targets (no checks).
    fn enter_mode(&mut self, mode: FlightMode) {
        let here = self.here();
        if mode == FlightMode::Offboard {
            self.inputs.anchor_offboard(here);
        }
        let (armed, landed) = (self.commander.armed(), self.landed());
        let place = self.place();
        if let Some(text) = self.nav.enter(mode, &place, &self.params, armed, landed) {
            self.say(Severity::Info, text);
        }
        self.commander.enter(mode);
    }

    fn set_home(&mut self, use_current: bool, point: GeoPoint) -> Outcome {
        let point = if use_current {
            self.position_geo()
        } else {
            point
        };
        match self.commander.set_home(point, &self.frame) {
            Ok(()) => {
                self.say(Severity::Info, "Home position set");
                Outcome::Accepted
            }
            Err(why) => self.deny(why),
        }
    }

    /// The physics diverged: disarms, and tells the users once. The plant stays frozen at its
    /// last sane state.
    #[cold]
    fn halt(&mut self, why: String) {
        self.commander.halt();
        self.say(
            Severity::Emergency,
            format!("Simulation halted: {why}. Reboot the vehicle to fly again"),
        );
        if self.commander.armed() {
            self.do_disarm("Disarmed: simulation halted");
        }
    }

    /// The failsafes of this step, each carried out before the next is looked at.
    fn failsafes(&mut self, dt_s: f64) {
        // Nothing acts on a vehicle disarmed or on the ground (see `Failsafe::evaluate`).
        if !self.commander.armed() || self.landed() {
            return;
        }
        let (roll, pitch, _) = self.state().euler();
        let mode = self.commander.mode();
        self.failsafe.watch_attitude(mode, roll, pitch, dt_s);
        loop {
            let mode = self.commander.mode();
            // Each input's freshness is looked at only in the modes whose failsafe reads it.
            let offboard = mode == FlightMode::Offboard;
            let situation = failsafe::Situation {
                mode,
                armed: self.commander.armed(),
                landed: self.landed(),
                landing: self.nav.landing(mode),
                has_position: self.has_position(),
                attitude_valid: self.knows_attitude(),
                sticks_fresh: !(offboard || mode.needs_sticks()) || self.sticks_fresh(),
                offboard_fresh: !offboard || self.offboard_fresh(),
                data_link_lost: matches!(mode, FlightMode::Auto(_) | FlightMode::Offboard)
                    && self
                        .inputs
                        .gcs_heartbeat
                        .is_some_and(|heard| self.time_since(heard) > self.params.dl_loss_t),
                battery_remaining: self.battery.remaining(),
                inside_fence: (!self.fence.is_empty())
                    .then(|| self.fence.allows(self.state().pos_ned.xy())),
            };
            match self.failsafe.evaluate(&situation) {
                Some(decision) => self.apply_failsafe(decision),
                None => break,
            }
        }
    }

    /// Carries out a failsafe's decision as the commander answers it.
    fn apply_failsafe(&mut self, d: Decision) {
        match self.commander.respond(d, self.has_position()) {
            Some(Response::Tell(severity, text)) => self.say(severity, text),
            Some(Response::Switch {
                severity,
                text,
                mode,
            }) => {
                self.say(severity, text);
                self.enter_mode(mode);
            }
            Some(Response::Terminate { text, why }) => {
                self.say(Severity::Critical, text);
                self.do_disarm(why);
            }
            None => {}
        }
    }

    /// Tells the users why `why` was refused, and answers DENIED (TEMPORARILY_REJECTED when
    /// it may succeed once what it waits for comes).
    fn deny(&mut self, why: Refusal) -> Outcome {
        self.say(Severity::Critical, why.to_string());
        if why.is_temporary() {
            Outcome::TemporarilyRejected(why)
        } else {
            Outcome::Denied(why)
        }
    }

    // ----- The step -----

    /// Advances the autopilot and the vehicle by one fixed step, in PX4's order: failsafes
    /// and geofence, navigation, setpoint, flight loop, battery, progress, land detector.
    pub fn step(&mut self) {
        let dt = self.flight.dt_s();
        self.check_estimate();
        self.failsafes(dt);
        self.mission_step(dt);
        let sp = self.setpoint();
        let hover_n = self.flight.plant.airframe().hover_thrust_n();
        // Landed, or settled just above the ground on a target there, it idles until asked up.
        let settled = self.landed() || down(self.state());
        let controlling =
            self.commander.armed() && (!settled || asks_to_leave_ground(&sp, hover_n));
        let plates = self.followed_plates();
        if controlling {
            self.flight.step(&sp, &plates);
        } else if let Some(thrusts) = self.motor_test_thrusts(dt) {
            self.flight.step_motors(thrusts, &plates);
        } else {
            // Disarmed, or armed and idling on the ground.
            self.flight.step_idle(&plates);
        }
        if !self.commander.halted()
            && let Some(d) = self.flight.plant.diverged()
        {
            self.halt(d.to_string());
        }
        self.last_ctrl = self.flight.last_output().thrust_cmd_n;
        let thrust_n = self.state().thrust_n;
        self.battery.step(&thrust_n, dt, self.commander.armed());
        let (cruise, landed) = (self.nav.cruise_speed(&self.params), self.landed());
        // The flight loop and the navigator are borrowed apart: the state is not copied.
        if let Some(NavEvent::TakeoffComplete) = self.nav.progress(
            self.commander.mode(),
            self.flight.state(),
            self.commander.home_ned(),
            landed,
            cruise,
        ) {
            self.commander.enter(FlightMode::Auto(AutoMode::Loiter));
            self.say(Severity::Info, "Takeoff complete, holding");
        }
        self.detect_landing(dt);
        self.calibration_step();
    }

    /// The land detector's step, and what follows from it: the landed state, the hold point
    /// on touchdown, and the auto-disarm.
    fn detect_landing(&mut self, dt_s: f64) {
        let event = self
            .land
            .update(self.flight.state(), self.commander.armed(), dt_s);
        if let Some(e) = event {
            self.commander.land_event(e, self.time_s());
        }
        if event == Some(LandEvent::Touchdown) {
            self.nav.target = self.here();
            self.say(Severity::Info, "Landing detected");
        }
        self.landed_state = self.nav.landed_state(self.commander.mode(), self.landed());
        self.auto_disarm();
    }

    fn setpoint(&mut self) -> Setpoint {
        // The sticks move the stick modes' hold points and the orbit; the rest is read-only.
        let sticks = self.inputs.current_sticks(self.sticks_fresh());
        if matches!(
            self.commander.mode(),
            FlightMode::PosCtl | FlightMode::AltCtl
        ) {
            let here = self.here();
            latch_stick_holds(&mut self.nav.target, self.commander.mode(), &sticks, here);
        } else if let (FlightMode::Orbit, Some(o)) =
            (self.commander.mode(), self.nav.orbit.as_mut())
        {
            o.steer(&sticks, self.flight.dt_s(), &self.params);
        }
        self.current_setpoint()
    }

    /// The controller setpoint for the current mode and inputs.
    fn current_setpoint(&self) -> Setpoint {
        Flying {
            mode: self.commander.mode(),
            nav: &self.nav,
            state: self.state(),
            params: &self.params,
            has_position: self.has_position(),
            sticks: self.inputs.current_sticks(self.sticks_fresh()),
            offboard: self.inputs.offboard.as_ref(),
        }
        .setpoint()
    }
}

#[cfg(test)]
mod test_support;
#[cfg(test)]
mod tests;
