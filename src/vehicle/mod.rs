//! The autopilot: one vehicle's flight software, stepped at the fixed rate on simulation time.
//!
//! [`Autopilot`] keeps the mode, dispatches commands and runs the step in its order; each job
//! has its own room, after PX4's seams:
//!
//! - [`commander`]: arming, pre-arm checks, mode transitions, home, reboots, and the typed
//!   refusals ([`Refusal`], [`PrearmFailure`]);
//! - [`navigator`]: takeoff, hold, goto, return, land, and the mission executor
//!   ([`mission`]);
//! - [`land`]: the land detector;
//! - [`failsafe`]: one typed action per cause, decoded from the parameters, and the order in
//!   which causes are acted on;
//! - [`setpoint`]: the controller's setpoint for each mode;
//! - [`inputs`]: what is heard from outside, and the two clocks ([`Moment`]);
//! - [`plates`], [`battery`], [`failure`] (injected failures), [`fence`] and [`geo`].
//!
//! May depend on the flight loop ([`crate::flight`]) and everything below it (control laws,
//! plant, parameters); speaks domain types ([`Command`], [`FlightMode`], [`OffboardSetpoint`])
//! and never MAVLink, which translates to and from them above.
//!
//! Depends on: params, model, control, flight.

mod actions;
mod battery;
pub mod commander;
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

pub use battery::{Battery, rotor_power_w};
pub use commander::{PlateError, PrearmFailure, Refusal};
pub use failure::{FailureKind, FailureUnit, Failures};
pub use inputs::{Moment, SetpointError};
pub use navigator::mission;
pub use types::*;

use crate::control::{PlateMode, PlateSetpoint, Setpoint, wrap_pi};
use crate::flight::{FlightLoop, asks_to_leave_ground, down};
use crate::params::ParamSet;
use commander::Arming;
use failsafe::{Decision, Failsafe, Reason};
use fence::{Fence, FenceZone};
use geo::{GeoPoint, LocalFrame};
use inputs::{Inputs, StickInput};
use land::{LandDetector, LandEvent};
use mission::{Effect, Executor, Mission, Progress, RallyPoint, Situation};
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
    home: GeoPoint,
    home_ned: Vector3<f64>,
    home_yaw_rad: f64,
    mode: FlightMode,
    landed_state: LandedState,
    land: LandDetector,
    arming: Arming,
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
}

impl Autopilot {
    /// A disarmed vehicle on the ground at `home`, heading `home_yaw_rad`, in POSCTL.
    pub fn new(params: ParamSet, home: GeoPoint, home_yaw_rad: f64) -> Autopilot {
        let mut flight = FlightLoop::new(&params);
        flight.plant.place(Vector3::zeros(), home_yaw_rad);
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
            home,
            home_ned: Vector3::zeros(),
            home_yaw_rad,
            mode: FlightMode::PosCtl,
            landed_state: LandedState::OnGround,
            land: LandDetector::default(),
            arming: Arming::default(),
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
        }
    }

    // ----- Missions, geofence and rally points -----

    /// The mission, its current item and how far it has got.
    pub fn mission(&self) -> &Executor {
        self.nav.mission()
    }

    /// The mission's state as MISSION_CURRENT reports it.
    pub fn mission_state(&self) -> MissionState {
        match self.nav.mission().progress() {
            Progress::NoMission => MissionState::NoMission,
            Progress::NotStarted => MissionState::NotStarted,
            Progress::Complete => MissionState::Complete,
            Progress::Started if self.mode == FlightMode::Auto(AutoMode::Mission) => {
                MissionState::Active
            }
            Progress::Started => MissionState::Paused,
        }
    }

    /// Replaces the mission, starting at item `current`. In AUTO.MISSION the new mission is
    /// flown at once from where the vehicle is; an empty one there switches to AUTO.LOITER.
    pub fn set_mission(&mut self, mission: Mission, current: u16) {
        let empty = mission.is_empty();
        self.nav.set_mission(mission, current);
        if self.mode == FlightMode::Auto(AutoMode::Mission) && empty {
            self.say(Severity::Info, "Mission cleared, holding");
            self.enter_mode(FlightMode::Auto(AutoMode::Loiter));
        }
    }

    /// Replaces the geofence (an empty list removes it). As PX4's navigator, a zone that home
    /// violates (an inclusion zone without it, an exclusion zone around it) is dropped, and so
    /// is one a flying vehicle with a geofence action violates; each drop is told.
    pub fn set_fence(&mut self, zones: &[FenceZone]) {
        self.fence = Fence::new(zones, &self.frame);
        let flying = !self.landed() && self.failsafe.actions().geofence != failsafe::Action::None;
        let here = flying.then(|| self.state().pos_ned.xy());
        let (without_home, without_here) = self.fence.drop_invalid(self.home_ned.xy(), here);
        if without_home > 0 {
            self.say(
                Severity::Critical,
                "Geofence invalid, doesn't contain Home position",
            );
        }
        if without_here > 0 {
            self.say(
                Severity::Critical,
                "Geofence invalid, doesn't contain current vehicle position",
            );
        }
        self.failsafe.fence_replaced();
    }

    /// Replaces the rally points (stored only: RTL returns home).
    pub fn set_rally(&mut self, points: Vec<RallyPoint>) {
        self.rally = points;
    }

    /// The rally points.
    pub fn rally(&self) -> &[RallyPoint] {
        &self.rally
    }

    /// Takes the indices of the mission items reached since the last call, in order.
    pub fn take_mission_reached(&mut self) -> Vec<u16> {
        std::mem::take(&mut self.nav.mission_reached)
    }

    fn start_mission(&mut self, first: Option<u16>) -> Outcome {
        if self.nav.mission().mission().is_empty() {
            return self.deny(Refusal::MissionStartNoMission);
        }
        if let Some(seq) = first
            && let Err(e) = self.nav.start_mission_at(seq)
        {
            return self.deny(Refusal::MissionStartItem(e));
        }
        if !self.arming.armed {
            if let Outcome::Denied(why) = self.set_mode(FlightMode::Auto(AutoMode::Mission)) {
                return Outcome::Denied(why);
            }
            return self.arm(false);
        }
        self.set_mode(FlightMode::Auto(AutoMode::Mission))
    }

    fn set_mission_current(&mut self, seq: u16, reset_jumps: bool) -> Outcome {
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

    /// Runs the mission one step (AUTO.MISSION, armed) and applies what it did.
    fn mission_step(&mut self, dt_s: f64) {
        if self.mode != FlightMode::Auto(AutoMode::Mission) || !self.arming.armed {
            self.nav.guidance = None;
            return;
        }
        let s = self.state();
        let situation = Situation {
            pos_ned: s.pos_ned,
            yaw_rad: s.euler().2,
            landed: self.landed(),
            frame: self.frame,
            home: self.home,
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

    // ----- Parameters and inputs -----

    /// Applies a changed parameter set in flight (gains, limits, airframe, options, failsafe
    /// actions).
    pub fn set_params(&mut self, params: ParamSet) {
        self.flight.reconfigure(&params);
        self.battery.reconfigure(
            params.bat_capacity,
            params.bat_n_cells.max(1) as u32,
            params.bat_v_charged,
            params.bat_v_empty,
        );
        self.failsafe.configure(&params);
        self.params = params;
    }

    /// Notes a ground station's heartbeat (for the data-link failsafe).
    pub fn gcs_heartbeat(&mut self) {
        self.inputs.gcs_heartbeat = Some(self.moment());
        if self.failsafe.data_link_regained() {
            self.say(Severity::Info, "Data link regained");
        }
    }

    /// Takes a stick input.
    pub fn manual_control(&mut self, sticks: Sticks) {
        self.inputs.sticks = Some(StickInput {
            sticks,
            heard: self.moment(),
        });
    }

    /// Takes an offboard setpoint; a non-finite or out-of-range one is refused and changes
    /// nothing.
    pub fn offboard_setpoint(&mut self, setpoint: OffboardSetpoint) -> Result<(), SetpointError> {
        let (now, here) = (self.moment(), self.here());
        self.inputs.offboard(setpoint, now, here)
    }

    fn offboard_fresh(&self) -> bool {
        self.inputs
            .offboard_fresh(self.moment(), self.params.of_loss_t)
    }

    fn sticks_fresh(&self) -> bool {
        self.inputs
            .sticks_fresh(self.moment(), self.params.rc_loss_t)
    }

    /// Tells the autopilot the wall time, s since any fixed origin, for the timers that wait
    /// for a client (see [`inputs`] for the two clocks).
    pub fn set_wall_time(&mut self, wall_s: f64) {
        self.wall_s = Some(wall_s);
    }

    /// Now, on both clocks.
    pub fn moment(&self) -> Moment {
        Moment {
            sim_s: self.time_s(),
            wall_s: self.wall_s,
        }
    }

    /// The time since `then`, s, as the slower of the two clocks counts it.
    pub fn time_since(&self, then: Moment) -> f64 {
        self.moment().since(then)
    }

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
        Navigator::place(self.here(), self.home_ned, self.alt_above_home_m())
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
                self.nav.change_speed(self.mode, speed_mps);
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
        }
    }

    /// How many times the vehicle has been rebooted since svquad started: a reboot resets
    /// what lives outside the vehicle too, such as each link's stream rates.
    pub fn reboots(&self) -> u32 {
        self.reboots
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

    fn takeoff(&mut self, alt_amsl_m: Option<f64>, yaw_rad: Option<f64>) -> Outcome {
        let (rel, notice) = match Navigator::takeoff_altitude(alt_amsl_m, &self.home, &self.params)
        {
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
        if !self.arming.armed {
            if !self.landed() {
                return self.deny(Refusal::TakeoffDisarmedInAir);
            }
            // As PX4 (and QGroundControl, which arms only after this is accepted): the vehicle
            // waits in AUTO.TAKEOFF and climbs to this altitude as soon as it is armed.
            self.nav.takeoff_alt_m = rel;
            self.mode = FlightMode::Auto(AutoMode::Takeoff);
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
    fn start_takeoff(&mut self, alt_rel_m: f64) {
        let text = self.nav.start_takeoff(alt_rel_m, &self.place());
        self.mode = FlightMode::Auto(AutoMode::Takeoff);
        self.say(Severity::Info, text);
    }

    /// Applies MAV_CMD_INJECT_FAILURE (when SYS_FAILURE_EN allows it) and reacts at once.
    fn inject_failure(&mut self, unit: FailureUnit, kind: FailureKind) -> Outcome {
        if self.params.failure_en != 1 {
            return self.deny(Refusal::FailureInjectionDisabled);
        }
        let at = self.state().plate_pos_m;
        match self.failures.inject(unit, kind, [at.x, at.y]) {
            Ok((severity, text)) => {
                self.flight.set_failed_motors(self.failures.motor_off);
                self.say(severity, text);
                let motor_off = matches!((unit, kind), (FailureUnit::Motor(_), FailureKind::Off));
                if motor_off && self.arming.armed && !self.landed() {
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

    // ----- The step -----

    /// Advances the autopilot and the vehicle by one fixed step, in PX4's order: failsafes
    /// and geofence, navigation, setpoint, flight loop, battery, progress, land detector.
    pub fn step(&mut self) {
        let dt = self.flight.dt_s();
        self.failsafes(dt);
        self.mission_step(dt);
        let sp = self.setpoint();
        let hover_n = self.flight.plant.airframe().hover_thrust_n();
        // Landed, or settled just above the ground on a target there, it idles until asked up.
        let settled = self.landed() || down(self.state());
        let controlling = self.arming.armed && (!settled || asks_to_leave_ground(&sp, hover_n));
        let plates = self.followed_plates();
        if controlling {
            self.flight.step(&sp, &plates);
        } else if let Some(thrusts) = self.motor_test_thrusts(dt) {
            self.flight.step_motors(thrusts, &plates);
        } else {
            // Disarmed, or armed and idling on the ground.
            self.flight.step_idle(&plates);
        }
        if !self.arming.halted
            && let Some(d) = self.flight.plant.diverged()
        {
            self.halt(d.to_string());
        }
        self.last_ctrl = self.flight.last_output().thrust_cmd_n;
        let thrust_n = self.state().thrust_n;
        self.battery.step(&thrust_n, dt, self.arming.armed);
        let (cruise, landed) = (self.nav.cruise_speed(&self.params), self.landed());
        // The flight loop and the navigator are borrowed apart: the state is not copied.
        if let Some(NavEvent::TakeoffComplete) = self.nav.progress(
            self.mode,
            self.flight.state(),
            self.home_ned,
            landed,
            cruise,
        ) {
            self.mode = FlightMode::Auto(AutoMode::Loiter);
            self.say(Severity::Info, "Takeoff complete, holding");
        }
        self.detect_landing(dt);
    }

    /// The land detector's step, and what follows from it: the landed state, the hold point
    /// on touchdown, and the auto-disarm.
    fn detect_landing(&mut self, dt_s: f64) {
        match self
            .land
            .update(self.flight.state(), self.arming.armed, dt_s)
        {
            Some(LandEvent::Liftoff) => self.arming.flown_since_arming = true,
            Some(LandEvent::Touchdown) => {
                self.arming.landed_at_s = self.time_s();
                self.nav.target = self.here();
                self.say(Severity::Info, "Landing detected");
            }
            None => {}
        }
        self.landed_state = self.nav.landed_state(self.mode, self.landed());
        self.auto_disarm();
    }

    fn setpoint(&mut self) -> Setpoint {
        // The sticks move the stick modes' hold points and the orbit; the rest is read-only.
        let sticks = self.inputs.current_sticks(self.sticks_fresh());
        if matches!(self.mode, FlightMode::PosCtl | FlightMode::AltCtl) {
            let here = self.here();
            latch_stick_holds(&mut self.nav.target, self.mode, &sticks, here);
        } else if let (FlightMode::Orbit, Some(o)) = (self.mode, self.nav.orbit.as_mut()) {
            o.steer(&sticks, self.flight.dt_s(), &self.params);
        }
        self.current_setpoint()
    }

    /// The controller setpoint for the current mode and inputs.
    fn current_setpoint(&self) -> Setpoint {
        Flying {
            mode: self.mode,
            nav: &self.nav,
            state: self.state(),
            params: &self.params,
            has_position: self.has_position(),
            sticks: self.inputs.current_sticks(self.sticks_fresh()),
            offboard: self.inputs.offboard.as_ref(),
        }
        .setpoint()
    }

    /// The thrust commands of the last step, N.
    pub fn motor_commands(&self) -> [f64; 4] {
        self.last_ctrl
    }
}

#[cfg(test)]
mod tests;
