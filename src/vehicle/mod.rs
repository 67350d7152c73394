//! The autopilot: arming, modes, takeoff, land, return, hold, offboard, sticks, failsafes,
//! missions ([`mission`]) and the geofence ([`fence`]).
//!
//! Speaks domain types ([`Command`], [`FlightMode`], [`OffboardSetpoint`]) and never MAVLink
//! enums. Owns the [`FlightLoop`] and turns the current mode into the controller's setpoint
//! each fixed step. Every timer runs on simulation time, so a speed-up changes nothing.

mod battery;
mod failure;
pub mod fence;
pub mod geo;
pub mod navigator;
pub use navigator::mission;
mod types;

pub use battery::Battery;
pub use failure::{FailureKind, FailureUnit, Failures};
pub use types::*;

use crate::control::{Heading, Horizontal, PlateMode, PlateSetpoint, Setpoint, Vertical, wrap_pi};
use crate::flight::{AIRBORNE_ALT_M, FlightLoop, asks_to_leave_ground, down};
use crate::model::PlantState;
use crate::params::ParamSet;
use fence::{Fence, FenceZone};
use geo::{GeoPoint, LocalFrame};
use mission::{Effect, Executor, Guidance, Mission, Progress, RallyPoint, Situation};
use nalgebra::{Vector2, Vector3};

/// Time on the ground before a touchdown counts as a landing, s.
const TOUCHDOWN_CONFIRM_S: f64 = 0.3;
/// Stick deflection below which a stick counts as centred.
const STICK_DEADBAND: f64 = 0.05;
/// Largest yaw rate the yaw stick commands, rad/s (PX4's MPC_MAN_Y_MAX, 150 °/s).
const STICK_YAW_RATE_MAX: f64 = 2.618;
/// Largest body rate the ACRO sticks command, rad/s.
const STICK_ACRO_RATE_MAX: f64 = 3.5;
/// A takeoff is complete within this distance of its altitude, m.
const TAKEOFF_DONE_M: f64 = 0.2;
/// How far past the plate travel a setpoint may be and still mean the stop (f32 rounding), m.
const TRAVEL_TOLERANCE_M: f64 = 1e-6;
/// An RTL climb or return leg is complete within this distance, m.
const RTL_LEG_DONE_M: f64 = 1.0;
/// How long the attitude must stay beyond FD_FAIL_R / FD_FAIL_P to count as lost, s (PX4's
/// FD_FAIL_R_TTRI).
const ATTITUDE_FAIL_TRIGGER_S: f64 = 0.3;

/// The phases of a return.
#[derive(Clone, Copy, Debug, PartialEq)]
enum RtlPhase {
    Climb,
    Return,
    Land,
}

/// What the vehicle is flying toward in the position-holding modes.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Target {
    /// Position NED, m.
    pos_ned: Vector3<f64>,
    /// Heading, rad.
    yaw_rad: f64,
    /// Horizontal speed limit, m/s.
    speed_mps: Option<f64>,
}

/// A moment on both clocks: simulation time, and wall time when the autopilot is told it
/// ([`Autopilot::set_wall_time`]). The timers that wait for a client start at one
/// ([`Autopilot::moment`]) and measure from it with [`Autopilot::time_since`].
#[derive(Clone, Copy, Debug)]
pub struct Moment {
    sim_s: f64,
    wall_s: Option<f64>,
}

/// The last offboard setpoint and when it came.
#[derive(Clone, Copy, Debug)]
struct OffboardInput {
    setpoint: OffboardSetpoint,
    heard: Moment,
    /// Where "keep" axes hold, captured when the setpoint kind started.
    anchor: Target,
}

/// The last stick input and when it came.
#[derive(Clone, Copy, Debug)]
struct StickInput {
    sticks: Sticks,
    heard: Moment,
}

/// The simulated autopilot and the vehicle it flies.
#[derive(Clone, Debug)]
pub struct Autopilot {
    params: ParamSet,
    flight: FlightLoop,
    /// The local frame's origin: where the vehicle booted (PX4's EKF origin). Fixed.
    frame: LocalFrame,
    home: GeoPoint,
    home_ned: Vector3<f64>,
    /// Home was set by a command (DO_SET_HOME), so arming leaves it where it is.
    home_by_command: bool,
    home_yaw_rad: f64,
    armed: bool,
    mode: FlightMode,
    landed: bool,
    landed_state: LandedState,
    /// Time the vehicle has spent on the ground since the last touchdown began, s.
    ground_time_s: f64,
    /// When the motors were armed (a client's arming), and whether the vehicle has flown since.
    armed_at: Moment,
    flown_since_arming: bool,
    landed_at_s: f64,
    target: Target,
    takeoff_alt_m: f64,
    rtl_phase: RtlPhase,
    land_ne: Vector2<f64>,
    cruise_override_mps: Option<f64>,
    plates: PlateSetpoint,
    offboard: Option<OffboardInput>,
    sticks: Option<StickInput>,
    gcs_heartbeat: Option<Moment>,
    dl_failsafe_active: bool,
    /// The worst battery level announced so far (0 normal, 1 low, 2 critical, 3 emergency).
    battery_level: u8,
    battery: Battery,
    events: Vec<StatusEvent>,
    last_ctrl: [f64; 4],
    /// The mission and how far it has got.
    mission: Executor,
    /// What the mission asks for this step (AUTO.MISSION only).
    guidance: Option<Guidance>,
    /// Mission items reached since the last look.
    mission_reached: Vec<u16>,
    fence: Fence,
    /// Latched while the vehicle is outside the fence, so the breach action fires once.
    fence_breached: bool,
    rally: Vec<RallyPoint>,
    /// Injected failures.
    failures: Failures,
    /// How long the attitude has been beyond the failure detector's limits, s.
    attitude_lost_s: f64,
    /// The physics has diverged and the users have been told; the vehicle is frozen.
    halted: bool,
    /// The wall time, s, as last told ([`Autopilot::set_wall_time`]); none in a purely
    /// simulated run.
    wall_s: Option<f64>,
    /// Reboots since svquad started.
    reboots: u32,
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
            target: Target {
                pos_ned: Vector3::zeros(),
                yaw_rad: home_yaw_rad,
                speed_mps: None,
            },
            params,
            flight,
            frame: LocalFrame { origin: home },
            home,
            home_ned: Vector3::zeros(),
            home_by_command: false,
            home_yaw_rad,
            armed: false,
            mode: FlightMode::PosCtl,
            landed: true,
            landed_state: LandedState::OnGround,
            ground_time_s: 0.0,
            armed_at: Moment {
                sim_s: 0.0,
                wall_s: None,
            },
            flown_since_arming: false,
            landed_at_s: 0.0,
            takeoff_alt_m: 0.0,
            rtl_phase: RtlPhase::Climb,
            land_ne: Vector2::zeros(),
            cruise_override_mps: None,
            plates,
            offboard: None,
            sticks: None,
            gcs_heartbeat: None,
            wall_s: None,
            dl_failsafe_active: false,
            battery_level: 0,
            battery,
            events: Vec::new(),
            last_ctrl: [0.0; 4],
            mission: Executor::default(),
            guidance: None,
            mission_reached: Vec::new(),
            fence: Fence::default(),
            fence_breached: false,
            rally: Vec::new(),
            failures: Failures::default(),
            attitude_lost_s: 0.0,
            halted: false,
            reboots: 0,
        }
    }

    // ----- What the outside reads -----

    /// Simulation time since boot, s.
    pub fn time_s(&self) -> f64 {
        self.flight.plant.state().time_s
    }

    /// The true state of the vehicle.
    #[inline]
    pub fn state(&self) -> &PlantState {
        self.flight.state()
    }

    /// The flight loop (plant and controller).
    pub fn flight(&self) -> &FlightLoop {
        &self.flight
    }

    /// The parameters in force.
    pub fn params(&self) -> &ParamSet {
        &self.params
    }

    /// True when the motors are armed.
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// The flight mode.
    pub fn mode(&self) -> FlightMode {
        self.mode
    }

    /// On the ground, flying, taking off or landing.
    pub fn landed_state(&self) -> LandedState {
        self.landed_state
    }

    /// Home: where RTL returns to and what relative altitudes refer to.
    pub fn home(&self) -> GeoPoint {
        self.home
    }

    /// Home in the local frame, NED, m.
    pub fn home_ned(&self) -> Vector3<f64> {
        self.home_ned
    }

    /// Altitude above home, m.
    pub fn alt_above_home_m(&self) -> f64 {
        self.home_ned.z - self.state().pos_ned.z
    }

    /// Heading at home, rad.
    pub fn home_yaw_rad(&self) -> f64 {
        self.home_yaw_rad
    }

    /// The local NED frame (origin where the vehicle booted).
    pub fn local_frame(&self) -> &LocalFrame {
        &self.frame
    }

    /// The current position as latitude, longitude and AMSL altitude.
    pub fn position_geo(&self) -> GeoPoint {
        self.frame.to_geo(&self.state().pos_ned)
    }

    /// The plate setpoint in force.
    pub fn plate_setpoint(&self) -> &PlateSetpoint {
        &self.plates
    }

    /// What is broken (injected failures).
    pub fn failures(&self) -> &Failures {
        &self.failures
    }

    /// True when the vehicle has a position fix (the GPS works).
    pub fn has_position(&self) -> bool {
        !self.failures.gps_off
    }

    /// The battery.
    pub fn battery(&self) -> &Battery {
        &self.battery
    }

    /// When and why the physics diverged, if it has: the vehicle is then frozen where it
    /// was, disarmed, until it is rebooted ([`Command::Reboot`]) or svquad restarts.
    pub fn diverged(&self) -> Option<&crate::model::Divergence> {
        self.flight.plant.diverged()
    }

    /// True when a failsafe is acting.
    pub fn in_failsafe(&self) -> bool {
        self.dl_failsafe_active
    }

    /// Takes the status messages raised since the last call.
    pub fn take_events(&mut self) -> Vec<StatusEvent> {
        std::mem::take(&mut self.events)
    }

    fn say(&mut self, severity: Severity, text: impl Into<String>) {
        self.events.push(StatusEvent {
            severity,
            text: text.into(),
        });
    }

    /// Tells the users something (a STATUSTEXT), from a service acting for the vehicle.
    pub fn notify(&mut self, severity: Severity, text: impl Into<String>) {
        self.say(severity, text);
    }

    // ----- Missions, geofence and rally points -----

    /// The mission, its current item and how far it has got.
    pub fn mission(&self) -> &Executor {
        &self.mission
    }

    /// The mission's state as MISSION_CURRENT reports it.
    pub fn mission_state(&self) -> MissionState {
        match self.mission.progress() {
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
        self.mission = Executor::new(mission, current);
        self.guidance = None;
        if self.mode == FlightMode::Auto(AutoMode::Mission) && empty {
            self.say(Severity::Info, "Mission cleared, holding");
            self.enter_mode(FlightMode::Auto(AutoMode::Loiter));
        }
    }

    /// Replaces the geofence (an empty list removes it).
    pub fn set_fence(&mut self, zones: &[FenceZone]) {
        self.fence = Fence::new(zones, &self.frame);
        self.fence_breached = false;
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
        std::mem::take(&mut self.mission_reached)
    }

    fn start_mission(&mut self, first: Option<u16>) -> Outcome {
        if self.mission.mission().is_empty() {
            return self.deny("Mission start denied: no mission".into());
        }
        if let Some(seq) = first
            && let Err(e) = self.mission.set_current(seq)
        {
            return self.deny(format!("Mission start denied: {e}"));
        }
        if !self.armed {
            if let Outcome::Denied(why) = self.set_mode(FlightMode::Auto(AutoMode::Mission)) {
                return Outcome::Denied(why);
            }
            return self.arm(false);
        }
        self.set_mode(FlightMode::Auto(AutoMode::Mission))
    }

    fn set_mission_current(&mut self, seq: u16, reset_jumps: bool) -> Outcome {
        match self.mission.set_current(seq) {
            Ok(()) => {
                if reset_jumps {
                    self.mission.reset_jumps();
                }
                self.guidance = None;
                Outcome::Accepted
            }
            // The command's definition: FAILED when the item is out of range.
            Err(e) => {
                let text = format!("Set mission item failed: {e}");
                self.say(Severity::Critical, text.clone());
                Outcome::Failed(text)
            }
        }
    }

    /// Runs the mission one step (AUTO.MISSION, armed) and applies what it did.
    fn mission_step(&mut self, dt_s: f64) {
        if self.mode != FlightMode::Auto(AutoMode::Mission) || !self.armed {
            self.guidance = None;
            return;
        }
        let s = self.state();
        let situation = Situation {
            pos_ned: s.pos_ned,
            yaw_rad: s.euler().2,
            landed: self.landed,
            frame: self.frame,
            home: self.home,
            nav_acc_rad_m: self.params.nav_acc_rad,
            takeoff_alt_m: self.params.takeoff_alt,
            cruise_mps: self.cruise_speed(),
            dt_s,
        };
        let g = self.mission.update(&situation);
        for e in self.mission.take_effects() {
            match e {
                Effect::Reached(seq) => self.mission_reached.push(seq),
                Effect::SetPlates { ep1_m, ep2_m, mode } => {
                    // A refusal is told to the user; the mission goes on.
                    self.set_plates(ep1_m, ep2_m, mode);
                }
                Effect::Warn(text) => self.say(Severity::Warning, text),
            }
        }
        match g {
            Guidance::ReturnToLaunch => {
                self.guidance = None;
                self.say(Severity::Info, "Mission: returning to launch");
                self.enter_mode(FlightMode::Auto(AutoMode::Rtl));
            }
            Guidance::Land { ne_m, yaw_rad } => {
                self.land_ne = ne_m;
                self.target.yaw_rad = yaw_rad;
                self.guidance = Some(g);
            }
            _ => self.guidance = Some(g),
        }
    }

    /// The geofence on simulation time: the breach action fires once per excursion.
    fn geofence(&mut self) {
        if self.fence.is_empty() || !self.armed || self.landed || !self.has_position() {
            return;
        }
        let inside = self.fence.allows(self.state().pos_ned.xy());
        if inside || self.fence_breached {
            self.fence_breached = !inside;
            return;
        }
        self.fence_breached = true;
        let mode = match self.params.gf_action {
            0 => return,
            1 => {
                self.say(Severity::Warning, "Geofence breached");
                return;
            }
            2 => FlightMode::Auto(AutoMode::Loiter),
            4 => {
                self.say(Severity::Critical, "Geofence breached, flight terminated");
                self.do_disarm("Disarmed: flight termination");
                return;
            }
            5 => FlightMode::Auto(AutoMode::Land),
            _ => FlightMode::Auto(AutoMode::Rtl),
        };
        self.say(
            Severity::Critical,
            format!("Geofence breached, {}", mode.name()),
        );
        // Entered even when already in that mode: a hold holds here, not at an old target.
        self.enter_mode(mode);
    }

    // ----- Parameters -----

    /// Applies a changed parameter set in flight (gains, limits, airframe, options).
    pub fn set_params(&mut self, params: ParamSet) {
        self.flight.reconfigure(&params);
        self.battery.reconfigure(
            params.bat_capacity,
            params.bat_n_cells.max(1) as u32,
            params.bat_v_charged,
            params.bat_v_empty,
        );
        self.params = params;
    }

    // ----- Inputs -----

    /// Notes a ground station's heartbeat (for the data-link failsafe).
    pub fn gcs_heartbeat(&mut self) {
        self.gcs_heartbeat = Some(self.moment());
        if self.dl_failsafe_active {
            self.dl_failsafe_active = false;
            self.say(Severity::Info, "Data link regained");
        }
    }

    /// Takes a stick input.
    pub fn manual_control(&mut self, sticks: Sticks) {
        self.sticks = Some(StickInput {
            sticks,
            heard: self.moment(),
        });
    }

    /// Takes an offboard setpoint; non-finite values are refused and change nothing.
    pub fn offboard_setpoint(&mut self, setpoint: OffboardSetpoint) -> Result<(), String> {
        validate_offboard(&setpoint)?;
        let same_kind = self.offboard.as_ref().is_some_and(|o| {
            std::mem::discriminant(&o.setpoint) == std::mem::discriminant(&setpoint)
        });
        let anchor = match (&self.offboard, same_kind) {
            (Some(o), true) => o.anchor,
            _ => self.here(),
        };
        self.offboard = Some(OffboardInput {
            setpoint,
            heard: self.moment(),
            anchor,
        });
        Ok(())
    }

    fn offboard_fresh(&self) -> bool {
        self.offboard
            .as_ref()
            .is_some_and(|o| self.time_since(o.heard) <= self.params.of_loss_t)
    }

    fn sticks_fresh(&self) -> bool {
        self.sticks
            .as_ref()
            .is_some_and(|s| self.time_since(s.heard) <= self.params.rc_loss_t)
    }

    /// Tells the autopilot the wall time, s since any fixed origin. A client keeps its pace in
    /// wall time whatever the speed-up, so the timers that wait for one (data link, offboard
    /// stream, sticks, a takeoff after arming) must then run out in wall time as well as in
    /// simulation time: at 1× nothing changes, and at 30× a client sending at its usual rate
    /// is not taken for lost. An autopilot never told runs on simulation time alone, as in
    /// tests and headless runs.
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

    /// The time since `then`, s, as the slower of the two clocks counts it: simulation
    /// time, or wall time when it is known then and now and has run less.
    pub fn time_since(&self, then: Moment) -> f64 {
        let sim = self.time_s() - then.sim_s;
        match (self.wall_s, then.wall_s) {
            (Some(now), Some(then)) => sim.min(now - then),
            _ => sim,
        }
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
                    self.target.yaw_rad = y;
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
            Command::ChangeSpeed { speed_mps } => {
                self.cruise_override_mps = speed_mps;
                if self.mode == FlightMode::Auto(AutoMode::Loiter) {
                    self.target.speed_mps = speed_mps;
                }
                // In a mission the command overrides the mission's own speed changes.
                if self.mode == FlightMode::Auto(AutoMode::Mission) {
                    self.mission.set_speed(speed_mps);
                }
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

    /// Starts the vehicle again as a reboot of a real autopilot in SITL would: on the ground
    /// where it booted, disarmed, in POSCTL, battery full, nothing broken, no failsafe, and the
    /// physics running again if it had diverged. What a real autopilot keeps in its storage
    /// is kept: the parameters, the mission (to be flown from its first item), the fence and
    /// the rally points. The simulation clock runs on. Denied while armed, as PX4 does.
    fn reboot(&mut self) -> Outcome {
        if self.armed {
            return self.deny("Reboot denied: disarm first".into());
        }
        let mut fresh = Autopilot::new(self.params.clone(), self.frame.origin, self.home_yaw_rad);
        // The old flight loop carries the clock and the wind's noise sequence on.
        std::mem::swap(&mut fresh.flight, &mut self.flight);
        fresh
            .flight
            .plant
            .place(Vector3::zeros(), self.home_yaw_rad);
        fresh.flight.controller.reset();
        fresh.flight.controller.reset_plates();
        fresh.flight.set_failed_motors([false; 4]);
        fresh.mission = Executor::new(self.mission.mission().clone(), 0);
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

    /// How many times the vehicle has been rebooted since svquad started: a reboot resets
    /// what lives outside the vehicle too, such as each link's stream rates.
    pub fn reboots(&self) -> u32 {
        self.reboots
    }

    /// Refuses a request that the vehicle cannot even express as a [`Command`] (a bad mode
    /// number, say), telling the user why.
    pub fn refuse(&mut self, text: String) -> Outcome {
        self.deny(text)
    }

    /// Refuses a request the vehicle does not simulate, telling the user why.
    pub fn unsupported(&mut self, text: String) -> Outcome {
        self.say(Severity::Warning, text);
        Outcome::Unsupported
    }

    fn deny(&mut self, text: String) -> Outcome {
        self.say(Severity::Critical, text.clone());
        Outcome::Denied(text)
    }

    /// Why the vehicle would refuse to arm now without force, if it would: the pre-arm
    /// checks, also what SYS_STATUS reports as MAV_SYS_STATUS_PREARM_CHECK.
    pub fn prearm_check(&self) -> Result<(), String> {
        if self.halted {
            return Err("the simulation diverged; reboot the vehicle".into());
        }
        if !self.landed {
            return Err("vehicle is not landed".into());
        }
        if self.mode.needs_sticks() && !self.sticks_fresh() {
            return Err(format!("{} needs manual control input", self.mode.name()));
        }
        if self.mode == FlightMode::Offboard && !self.offboard_fresh() {
            return Err("no offboard setpoints".into());
        }
        if self.mode == FlightMode::Auto(AutoMode::Mission) && !self.mission.can_start_on_ground() {
            return Err(if self.mission.mission().is_empty() {
                "no mission to fly".into()
            } else {
                "the mission has nothing left to fly".into()
            });
        }
        if self.battery.remaining() <= 0.05 {
            return Err("battery empty".into());
        }
        if self.mode.needs_position() && !self.has_position() {
            return Err(format!("{} needs a position fix", self.mode.name()));
        }
        Ok(())
    }

    fn arm(&mut self, force: bool) -> Outcome {
        if self.armed {
            return Outcome::Accepted;
        }
        if self.halted {
            // Not even forced: there is no vehicle left to fly.
            return self.deny("Arming denied: the simulation diverged; reboot the vehicle".into());
        }
        if !force && let Err(why) = self.prearm_check() {
            return self.deny(format!("Arming denied: {why}"));
        }
        self.armed = true;
        self.armed_at = self.moment();
        // Home is where the vehicle arms on the ground (as PX4 sets it), unless a command
        // put it somewhere.
        if self.landed && !self.home_by_command && self.has_position() {
            self.home_ned = self.state().pos_ned;
            self.home = self.frame.to_geo(&self.home_ned);
        }
        self.flown_since_arming = false;
        self.flight.controller.reset();
        if self.landed {
            self.target = self.here();
        }
        self.say(Severity::Info, "Armed");
        if self.mode == FlightMode::Auto(AutoMode::Takeoff) && self.landed {
            // The altitude of a takeoff command sent before arming, or MIS_TAKEOFF_ALT.
            self.start_takeoff(self.takeoff_alt_m);
        }
        Outcome::Accepted
    }

    fn disarm(&mut self, force: bool) -> Outcome {
        if !self.armed {
            return Outcome::Accepted;
        }
        if !self.landed && !force {
            return self.deny("Disarming denied: vehicle is not landed".into());
        }
        self.do_disarm("Disarmed");
        Outcome::Accepted
    }

    fn do_disarm(&mut self, why: &str) {
        self.armed = false;
        self.flight.controller.reset();
        self.say(Severity::Info, why.to_string());
        // A mission flown to the end and landed starts over next time (as PX4).
        if self.landed && self.mission.progress() == Progress::Complete {
            self.mission.rewind();
        }
    }

    fn takeoff(&mut self, alt_amsl_m: Option<f64>, yaw_rad: Option<f64>) -> Outcome {
        let rel = match alt_amsl_m {
            Some(a) if a.is_finite() => a - self.home.alt_amsl_m,
            Some(_) => return self.deny("Takeoff denied: altitude is not a number".into()),
            None => self.params.takeoff_alt,
        };
        if !(0.5..=1000.0).contains(&rel) {
            // param7 is an AMSL altitude: say so, for the client that sent a height.
            let asked = alt_amsl_m.map_or(String::new(), |a| format!("{a:.1} m AMSL is "));
            return self.deny(format!(
                "Takeoff denied: {asked}{rel:.1} m above home (0.5 to 1000 m allowed)"
            ));
        }
        if let Some(y) = yaw_rad {
            self.target.yaw_rad = wrap_pi(y);
        }
        if !self.armed {
            if !self.landed {
                return self.deny("Takeoff denied: disarmed in the air".into());
            }
            // As PX4 (and QGroundControl, which arms only after this is accepted): the vehicle
            // waits in AUTO.TAKEOFF and climbs to this altitude as soon as it is armed.
            self.takeoff_alt_m = rel;
            self.mode = FlightMode::Auto(AutoMode::Takeoff);
            self.say(Severity::Info, format!("Takeoff to {rel:.1} m once armed"));
            return Outcome::Accepted;
        }
        // In the air a takeoff never descends: already higher, the vehicle climbs no more
        // and holds its altitude (as PX4).
        let rel = if self.landed {
            rel
        } else {
            rel.max(self.alt_above_home_m())
        };
        self.start_takeoff(rel);
        Outcome::Accepted
    }

    /// Climbs to `alt_rel_m` above home where the vehicle is.
    fn start_takeoff(&mut self, alt_rel_m: f64) {
        let here = self.state().pos_ned;
        self.takeoff_alt_m = alt_rel_m;
        self.target.pos_ned = Vector3::new(here.x, here.y, self.home_ned.z - alt_rel_m);
        self.target.speed_mps = None;
        self.mode = FlightMode::Auto(AutoMode::Takeoff);
        self.say(Severity::Info, format!("Takeoff to {alt_rel_m:.1} m"));
    }

    /// Switches mode if the vehicle's state allows it.
    fn set_mode(&mut self, mode: FlightMode) -> Outcome {
        if mode == self.mode {
            return Outcome::Accepted;
        }
        if mode.needs_position() && !self.has_position() {
            return self.deny(format!(
                "Switching to {} denied: no position fix",
                mode.name()
            ));
        }
        match mode {
            FlightMode::Auto(AutoMode::Ready) => {
                return self.deny("Mode AUTO.READY cannot be selected".into());
            }
            FlightMode::Auto(AutoMode::Mission) => {
                if self.mission.mission().is_empty() {
                    return self.deny("Mission mode denied: no mission".into());
                }
                if self.armed && self.landed && !self.mission.can_start_on_ground() {
                    return self
                        .deny("Mission mode denied: the mission has nothing left to fly".into());
                }
            }
            FlightMode::Offboard if !self.offboard_fresh() => {
                let text = "Switching to OFFBOARD rejected: no offboard setpoints".to_string();
                self.say(Severity::Critical, text.clone());
                return Outcome::TemporarilyRejected(text);
            }
            m if m.needs_sticks() && !self.sticks_fresh() && self.armed => {
                return self.deny(format!(
                    "Switching to {} denied: no manual control input",
                    m.name()
                ));
            }
            _ => {}
        }
        self.enter_mode(mode);
        Outcome::Accepted
    }

    /// Enters `mode`, setting up its targets (no checks).
    fn enter_mode(&mut self, mode: FlightMode) {
        let here = self.here();
        match mode {
            FlightMode::Auto(AutoMode::Takeoff) => {
                if self.armed && self.landed {
                    self.start_takeoff(self.params.takeoff_alt);
                    return;
                }
                if !self.landed {
                    // Already flying: climb to the takeoff altitude where we are.
                    let alt = self.params.takeoff_alt.max(self.alt_above_home_m());
                    self.start_takeoff(alt);
                    return;
                }
                // Disarmed on the ground: arming will climb to MIS_TAKEOFF_ALT.
                self.takeoff_alt_m = self.params.takeoff_alt;
            }
            FlightMode::Auto(AutoMode::Loiter) | FlightMode::PosCtl | FlightMode::AltCtl => {
                self.target = here;
            }
            FlightMode::Auto(AutoMode::Land) => {
                self.land_ne = here.pos_ned.xy();
                self.target.yaw_rad = here.yaw_rad;
            }
            FlightMode::Auto(AutoMode::Rtl) => {
                self.rtl_phase = RtlPhase::Climb;
                self.target = Target {
                    pos_ned: Vector3::new(
                        here.pos_ned.x,
                        here.pos_ned.y,
                        here.pos_ned
                            .z
                            .min(self.home_ned.z - self.params.rtl_return_alt),
                    ),
                    yaw_rad: here.yaw_rad,
                    speed_mps: None,
                };
            }
            FlightMode::Offboard => {
                if let Some(o) = self.offboard.as_mut() {
                    o.anchor = here;
                }
            }
            FlightMode::Auto(AutoMode::Mission) => {
                // Resume: the current item is flown again from here (hold times restart).
                self.target = here;
                self.mission.resume();
                self.guidance = None;
            }
            _ => {
                self.target = here;
            }
        }
        self.mode = mode;
    }

    fn reposition(&mut self, t: TargetPoint, speed: Option<f64>, yaw: Option<f64>) -> Outcome {
        if !self.armed || self.landed {
            return self.deny("Reposition denied: not flying".into());
        }
        let here = self.state().pos_ned;
        let cur = self.frame.to_geo(&here);
        let point = GeoPoint {
            lat_deg: t.lat_deg.unwrap_or(cur.lat_deg),
            lon_deg: t.lon_deg.unwrap_or(cur.lon_deg),
            alt_amsl_m: t.alt_amsl_m.unwrap_or(cur.alt_amsl_m),
        };
        if !point.is_valid() {
            return self.deny("Reposition denied: invalid position".into());
        }
        let ned = self.frame.to_ned(&point);
        if ned.xy().norm() > 100_000.0 || ned.z > 0.0 || ned.z < -10_000.0 {
            return self.deny("Reposition denied: target out of reach".into());
        }
        self.mode = FlightMode::Auto(AutoMode::Loiter);
        self.target = Target {
            pos_ned: ned,
            yaw_rad: yaw.map(wrap_pi).unwrap_or(self.target.yaw_rad),
            speed_mps: speed.or(Some(self.cruise_speed())),
        };
        Outcome::Accepted
    }

    fn set_home(&mut self, use_current: bool, point: GeoPoint) -> Outcome {
        let new_home = if use_current {
            self.position_geo()
        } else {
            point
        };
        if !new_home.is_valid() {
            return self.deny("Set home denied: invalid position".into());
        }
        let ned = self.frame.to_ned(&new_home);
        if ned.xy().norm() > 100_000.0 || ned.z.abs() > 10_000.0 {
            return self.deny("Set home denied: too far away".into());
        }
        self.home = new_home;
        self.home_ned = ned;
        self.home_by_command = true;
        self.say(Severity::Info, "Home position set");
        Outcome::Accepted
    }

    /// Why plate setpoints `ep1`, `ep2` (m, None = keep) cannot be applied, if they cannot:
    /// not finite, or beyond the plates' travel.
    pub fn plate_setpoint_error(&self, ep1: Option<f64>, ep2: Option<f64>) -> Option<String> {
        let travel = self.params.plate_travel;
        [("EP1", ep1), ("EP2", ep2)]
            .into_iter()
            .find_map(|(name, v)| match v {
                Some(v) if !v.is_finite() => Some(format!("{name} {v} is not finite")),
                // A value sent as f32 may sit a hair beyond the stop it names.
                Some(v) if v.abs() > travel + TRAVEL_TOLERANCE_M => Some(if v.abs() < 1e3 {
                    format!("{name} {v:.3} m beyond ±{travel:.3} m")
                } else {
                    format!("{name} {v:.1e} m beyond ±{travel:.3} m")
                }),
                _ => None,
            })
    }

    fn set_plates(
        &mut self,
        ep1: Option<f64>,
        ep2: Option<f64>,
        mode: Option<PlateMode>,
    ) -> Outcome {
        if let Some(why) = self.plate_setpoint_error(ep1, ep2) {
            return self.deny(format!("Plates denied: {why}"));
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

    fn cruise_speed(&self) -> f64 {
        self.cruise_override_mps
            .unwrap_or(self.params.xy_cruise)
            .min(self.params.xy_vel_max)
    }

    // ----- The step -----

    /// Advances the autopilot and the vehicle by one fixed step.
    pub fn step(&mut self) {
        let dt = self.flight.dt_s();
        self.failsafes();
        self.geofence();
        self.mission_step(dt);
        let sp = self.setpoint();
        let hover_n = self.flight.plant.airframe().hover_thrust_n();
        // Landed, or settled just above the ground on a target there, it idles until asked up.
        let settled = self.landed || down(self.state());
        let controlling = self.armed && (!settled || asks_to_leave_ground(&sp, hover_n));
        let plates = self.followed_plates();
        if controlling {
            self.flight.step(&sp, &plates);
        } else {
            // Disarmed, or armed and idling on the ground.
            self.flight.step_idle(&plates);
        }
        if !self.halted
            && let Some(d) = self.flight.plant.diverged()
        {
            self.halt(d.to_string());
        }
        self.last_ctrl = self.flight.last_output().thrust_cmd_n;
        let thrust_n = self.state().thrust_n;
        self.battery.step(&thrust_n, dt, self.armed);
        self.progress();
        self.update_landed(dt);
    }

    /// The physics diverged: disarms, and tells the users once. The plant stays frozen at its
    /// last sane state.
    #[cold]
    fn halt(&mut self, why: String) {
        self.halted = true;
        self.say(
            Severity::Emergency,
            format!("Simulation halted: {why}. Reboot the vehicle to fly again"),
        );
        if self.armed {
            self.do_disarm("Disarmed: simulation halted");
        }
    }

    /// Touchdown and liftoff detection, landed state and auto-disarm.
    fn update_landed(&mut self, dt: f64) {
        let s = self.state();
        let (on_ground, alt_m, climb_mps) = (s.on_ground, -s.pos_ned.z, -s.vel_ned.z);
        if on_ground {
            self.ground_time_s += dt;
        } else {
            self.ground_time_s = 0.0;
        }
        if self.landed {
            if alt_m > AIRBORNE_ALT_M || (!on_ground && self.armed && climb_mps > 0.1) {
                self.landed = false;
                self.flown_since_arming = true;
            }
        } else if self.ground_time_s >= TOUCHDOWN_CONFIRM_S {
            self.landed = true;
            self.landed_at_s = self.time_s();
            self.target = self.here();
            self.say(Severity::Info, "Landing detected");
        }
        self.landed_state = if self.landed {
            LandedState::OnGround
        } else {
            match self.mode {
                FlightMode::Auto(AutoMode::Takeoff) => LandedState::Takeoff,
                FlightMode::Auto(AutoMode::Land) => LandedState::Landing,
                FlightMode::Auto(AutoMode::Mission) => match self.guidance {
                    Some(Guidance::Climb { .. }) => LandedState::Takeoff,
                    Some(Guidance::Land { .. }) => LandedState::Landing,
                    _ => LandedState::InAir,
                },
                FlightMode::Auto(AutoMode::Rtl) if self.rtl_phase == RtlPhase::Land => {
                    LandedState::Landing
                }
                _ => LandedState::InAir,
            }
        };
        if self.armed && self.landed {
            let now = self.time_s();
            // After a landing the vehicle's own clock decides; before a takeoff it waits for
            // the client that armed it, which keeps wall time.
            let due = if self.flown_since_arming {
                let delay = self.params.disarm_land;
                delay >= 0.0 && now - self.landed_at_s >= delay
            } else {
                let delay = self.params.disarm_prflt;
                delay >= 0.0 && self.time_since(self.armed_at) >= delay
            };
            let hover_n = self.flight.plant.airframe().hover_thrust_n();
            let idle = !asks_to_leave_ground(&self.current_setpoint(), hover_n);
            if due && idle {
                self.do_disarm(if self.flown_since_arming {
                    "Disarmed after landing"
                } else {
                    "Disarmed: no takeoff after arming"
                });
            }
        }
    }

    /// Mode transitions that follow from progress: takeoff done, RTL legs.
    fn progress(&mut self) {
        let s = self.state();
        match self.mode {
            FlightMode::Auto(AutoMode::Takeoff)
                if !self.landed
                    && (self.alt_above_home_m() - self.takeoff_alt_m).abs() < TAKEOFF_DONE_M =>
            {
                self.mode = FlightMode::Auto(AutoMode::Loiter);
                self.say(Severity::Info, "Takeoff complete, holding");
            }
            FlightMode::Auto(AutoMode::Rtl) => match self.rtl_phase {
                RtlPhase::Climb if (s.pos_ned.z - self.target.pos_ned.z).abs() < RTL_LEG_DONE_M => {
                    self.rtl_phase = RtlPhase::Return;
                    self.target.pos_ned.x = self.home_ned.x;
                    self.target.pos_ned.y = self.home_ned.y;
                    self.target.speed_mps = Some(self.cruise_speed());
                }
                RtlPhase::Return
                    if (s.pos_ned.xy() - self.home_ned.xy()).norm() < RTL_LEG_DONE_M
                        && s.vel_ned.xy().norm() < 0.5 =>
                {
                    self.rtl_phase = RtlPhase::Land;
                    self.land_ne = self.home_ned.xy();
                }
                _ => {}
            },
            _ => {}
        }
    }

    /// The mode a failsafe enters instead of `mode`: AUTO.LAND when `mode` needs a position
    /// the vehicle does not have (it would only be left again at the next step).
    fn failsafe_mode(&self, mode: FlightMode) -> FlightMode {
        if mode.needs_position() && !self.has_position() {
            FlightMode::Auto(AutoMode::Land)
        } else {
            mode
        }
    }

    /// Failsafes: data link, offboard stream, sticks (on both clocks, see
    /// [`Autopilot::set_wall_time`]), battery, attitude, position.
    fn failsafes(&mut self) {
        if !self.armed || self.landed {
            return;
        }
        self.battery_failsafe();
        self.attitude_failure_detector();
        if !self.armed {
            return;
        }
        if !self.has_position() && self.mode.needs_position() {
            self.say(
                Severity::Critical,
                "Failsafe: no position fix, AUTO.LAND (descending level)",
            );
            self.enter_mode(FlightMode::Auto(AutoMode::Land));
        }
        let auto_or_offboard = matches!(self.mode, FlightMode::Auto(_) | FlightMode::Offboard);
        // As PX4, a landing carries on without the ground station.
        let landing = self.mode == FlightMode::Auto(AutoMode::Land)
            || (self.mode == FlightMode::Auto(AutoMode::Rtl) && self.rtl_phase == RtlPhase::Land);
        if let Some(heard) = self.gcs_heartbeat
            && !self.dl_failsafe_active
            && auto_or_offboard
            && !landing
            && self.time_since(heard) > self.params.dl_loss_t
            && self.params.dll_act != 0
        {
            self.dl_failsafe_active = true;
            let mode = self.failsafe_mode(match self.params.dll_act {
                1 => FlightMode::Auto(AutoMode::Loiter),
                2 => FlightMode::Auto(AutoMode::Rtl),
                _ => FlightMode::Auto(AutoMode::Land),
            });
            self.say(
                Severity::Critical,
                format!("Failsafe: data link lost, {}", mode.name()),
            );
            self.enter_mode(mode);
        }
        if self.mode == FlightMode::Offboard && !self.offboard_fresh() {
            let mode = match self.params.obl_act {
                0 => FlightMode::PosCtl,
                1 => FlightMode::AltCtl,
                2 => FlightMode::Stabilized,
                3 => FlightMode::Auto(AutoMode::Rtl),
                4 => FlightMode::Auto(AutoMode::Land),
                _ => FlightMode::Auto(AutoMode::Loiter),
            };
            // Stick modes need sticks; without them the vehicle holds instead.
            let mode = self.failsafe_mode(if mode.needs_sticks() && !self.sticks_fresh() {
                FlightMode::Auto(AutoMode::Loiter)
            } else {
                mode
            });
            self.say(
                Severity::Critical,
                format!("Failsafe: offboard lost, {}", mode.name()),
            );
            self.enter_mode(mode);
        }
        if self.mode.needs_sticks() && !self.sticks_fresh() {
            let mode = self.failsafe_mode(FlightMode::Auto(AutoMode::Loiter));
            self.say(
                Severity::Critical,
                format!("Failsafe: manual control lost, {}", mode.name()),
            );
            self.enter_mode(mode);
        }
    }

    /// PX4's failure detector: roll or pitch beyond FD_FAIL_R / FD_FAIL_P for
    /// [`ATTITUDE_FAIL_TRIGGER_S`] is an attitude failure; with FD_ACT_EN the flight is
    /// terminated (motors off), as a vehicle that has lost control is safer falling than
    /// flying away. Not in ACRO, where any attitude is allowed. The time beyond the limits
    /// drains away only as fast as it builds up, so that a vehicle tumbling through the
    /// limits again and again is caught too.
    fn attitude_failure_detector(&mut self) {
        let (roll, pitch, _) = self.state().euler();
        let limit = |deg: f64| deg > 0.0;
        let beyond = (limit(self.params.fd_fail_r)
            && roll.abs() > self.params.fd_fail_r.to_radians())
            || (limit(self.params.fd_fail_p) && pitch.abs() > self.params.fd_fail_p.to_radians());
        let dt = self.flight.dt_s();
        if self.mode == FlightMode::Acro {
            self.attitude_lost_s = 0.0;
            return;
        }
        if !beyond {
            self.attitude_lost_s = (self.attitude_lost_s - dt).max(0.0);
            return;
        }
        let before = self.attitude_lost_s;
        self.attitude_lost_s += dt;
        if before < ATTITUDE_FAIL_TRIGGER_S && self.attitude_lost_s >= ATTITUDE_FAIL_TRIGGER_S {
            if self.params.fd_act_en == 1 {
                self.say(
                    Severity::Critical,
                    "Failure detector: attitude failure, flight terminated",
                );
                self.do_disarm("Disarmed: flight terminated");
            } else {
                self.say(Severity::Critical, "Failure detector: attitude failure");
            }
        }
    }

    /// Applies MAV_CMD_INJECT_FAILURE (when SYS_FAILURE_EN allows it) and reacts at once.
    fn inject_failure(&mut self, unit: FailureUnit, kind: FailureKind) -> Outcome {
        if self.params.failure_en != 1 {
            return self.deny("Failure injection denied: SYS_FAILURE_EN is 0".into());
        }
        let at = self.state().plate_pos_m;
        match self.failures.inject(unit, kind, [at.x, at.y]) {
            Ok((severity, text)) => {
                self.flight.set_failed_motors(self.failures.motor_off);
                self.say(severity, text);
                if matches!((unit, kind), (FailureUnit::Motor(_), FailureKind::Off)) {
                    self.motor_failure_action();
                }
                Outcome::Accepted
            }
            Err(failure::InjectError::Unsupported(text)) => self.unsupported(text),
            Err(failure::InjectError::NoSuchUnit(text)) => self.deny(text),
        }
    }

    /// What a flying vehicle does when a motor fails: COM_ACT_FAIL_ACT, as PX4's reaction to
    /// an actuator failure (by default svquad terminates: three rotors cannot hold the yaw
    /// of a '+' quadrotor, which spins up and comes down).
    fn motor_failure_action(&mut self) {
        if !self.armed || self.landed {
            return;
        }
        let mode = match self.params.act_fail_act {
            0 => return,
            1 => FlightMode::Auto(AutoMode::Loiter),
            2 => FlightMode::Auto(AutoMode::Land),
            3 => FlightMode::Auto(AutoMode::Rtl),
            _ => {
                self.say(
                    Severity::Critical,
                    "Failsafe: motor failure, flight terminated",
                );
                self.do_disarm("Disarmed: flight terminated");
                return;
            }
        };
        let mode = self.failsafe_mode(mode);
        self.say(
            Severity::Critical,
            format!("Failsafe: motor failure, {}", mode.name()),
        );
        self.enter_mode(mode);
    }

    /// The plate setpoint the plate controllers follow: the user's, except that a stuck plate
    /// is held where it stuck, and while one is stuck plate assist and locking are suspended
    /// (the free plate is held retracted; in MANUAL it keeps following its setpoint).
    fn followed_plates(&self) -> PlateSetpoint {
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

    /// Low, critical and emergency battery levels, announced once each; critical and emergency
    /// act as COM_LOW_BAT_ACT says (PX4's meanings).
    fn battery_failsafe(&mut self) {
        let left = self.battery.remaining();
        let p = &self.params;
        let level = if left <= p.bat_emergen_thr {
            3
        } else if left <= p.bat_crit_thr {
            2
        } else if left <= p.bat_low_thr {
            1
        } else {
            0
        };
        if level <= self.battery_level {
            return;
        }
        self.battery_level = level;
        let pct = (left * 100.0).round();
        let landing = matches!(self.mode, FlightMode::Auto(AutoMode::Land));
        let action = match (level, self.params.low_bat_act) {
            (1, _) | (_, 0) => None,
            (2, 2) | (3, 2) | (3, _) => Some(FlightMode::Auto(AutoMode::Land)),
            (2, _) => Some(FlightMode::Auto(AutoMode::Rtl)),
            _ => None,
        }
        .map(|m| self.failsafe_mode(m));
        let name = ["", "low", "critical", "emergency"][usize::from(level)];
        match action {
            Some(mode) if !landing && mode != self.mode => {
                self.say(
                    Severity::Critical,
                    format!("Failsafe: battery {name} ({pct:.0} %), {}", mode.name()),
                );
                self.enter_mode(mode);
            }
            _ => self.say(
                Severity::Warning,
                format!("Battery {name}: {pct:.0} % left"),
            ),
        }
    }

    fn setpoint(&mut self) -> Setpoint {
        // Stick modes latch their hold points from the sticks; the rest is read-only.
        if matches!(self.mode, FlightMode::PosCtl | FlightMode::AltCtl) {
            self.latch_stick_holds();
        }
        self.current_setpoint()
    }

    /// The controller setpoint for the current mode and inputs.
    fn current_setpoint(&self) -> Setpoint {
        let t = self.target;
        let hold = |t: &Target| Setpoint {
            speed_limit_mps: t.speed_mps,
            ..Setpoint::hold(t.pos_ned, t.yaw_rad)
        };
        match self.mode {
            FlightMode::Auto(AutoMode::Takeoff) => Setpoint {
                climb_limit_mps: Some(self.params.tko_speed),
                ..hold(&t)
            },
            FlightMode::Auto(AutoMode::Loiter) | FlightMode::Auto(AutoMode::Ready) => hold(&t),
            FlightMode::Auto(AutoMode::Mission) => match self.guidance {
                Some(Guidance::Fly {
                    pos_ned,
                    yaw_rad,
                    speed_mps,
                }) => Setpoint {
                    speed_limit_mps: Some(speed_mps),
                    ..Setpoint::hold(pos_ned, yaw_rad)
                },
                Some(Guidance::Climb { pos_ned, yaw_rad }) => Setpoint {
                    climb_limit_mps: Some(self.params.tko_speed),
                    ..Setpoint::hold(pos_ned, yaw_rad)
                },
                Some(Guidance::Hold { pos_ned, yaw_rad }) => Setpoint::hold(pos_ned, yaw_rad),
                Some(Guidance::Land { .. }) => self.land_setpoint(),
                Some(Guidance::ReturnToLaunch) | None => hold(&t),
            },
            FlightMode::Auto(AutoMode::Land) => self.land_setpoint(),
            FlightMode::Auto(AutoMode::Rtl) => match self.rtl_phase {
                RtlPhase::Land => self.land_setpoint(),
                _ => hold(&t),
            },
            FlightMode::Offboard => self.offboard_to_setpoint(),
            FlightMode::PosCtl => self.posctl_setpoint(),
            FlightMode::AltCtl => self.altctl_setpoint(),
            FlightMode::Manual | FlightMode::Stabilized | FlightMode::Acro => self.stick_setpoint(),
        }
    }

    fn land_setpoint(&self) -> Setpoint {
        let s = self.state();
        let alt = -s.pos_ned.z;
        // Descend at the cruise descent rate high up, at the landing speed near the ground.
        let rate = if alt > 10.0 {
            self.params.z_vel_max_dn
        } else {
            self.params.land_speed
        };
        // Without a position fix the vehicle cannot hold a point: it descends level.
        let horizontal = if self.has_position() {
            Horizontal::Position {
                ne_m: self.land_ne,
                vel_ff_mps: Vector2::zeros(),
            }
        } else {
            Horizontal::Attitude {
                roll_rad: 0.0,
                pitch_rad: 0.0,
            }
        };
        Setpoint {
            horizontal,
            vertical: Vertical::ClimbRate(-rate),
            heading: Heading::Angle(self.target.yaw_rad),
            speed_limit_mps: None,
            climb_limit_mps: None,
        }
    }

    fn current_sticks(&self) -> Sticks {
        match &self.sticks {
            Some(s) if self.sticks_fresh() => s.sticks,
            _ => Sticks {
                throttle: 0.5,
                ..Sticks::default()
            },
        }
    }

    /// In POSCTL and ALTCTL a deflected stick moves the hold point with the vehicle.
    fn latch_stick_holds(&mut self) {
        let st = self.current_sticks();
        let here = self.here();
        let horizontal_moving = self.mode == FlightMode::AltCtl
            || st.pitch.abs() > STICK_DEADBAND
            || st.roll.abs() > STICK_DEADBAND;
        if horizontal_moving {
            self.target.pos_ned.x = here.pos_ned.x;
            self.target.pos_ned.y = here.pos_ned.y;
        }
        if (st.throttle - 0.5).abs() > STICK_DEADBAND {
            self.target.pos_ned.z = here.pos_ned.z;
        }
        if st.yaw.abs() > STICK_DEADBAND {
            self.target.yaw_rad = here.yaw_rad;
        }
    }

    fn stick_vertical(&self, st: &Sticks) -> Vertical {
        let c = st.throttle - 0.5;
        if c.abs() > STICK_DEADBAND {
            let lim = if c > 0.0 {
                self.params.z_vel_max_up
            } else {
                self.params.z_vel_max_dn
            };
            Vertical::ClimbRate(2.0 * c * lim)
        } else {
            Vertical::Altitude {
                alt_m: -self.target.pos_ned.z,
                climb_ff_mps: 0.0,
            }
        }
    }

    fn stick_heading(&self, st: &Sticks) -> Heading {
        if st.yaw.abs() > STICK_DEADBAND {
            Heading::Rate(st.yaw * STICK_YAW_RATE_MAX)
        } else {
            Heading::Angle(self.target.yaw_rad)
        }
    }

    fn posctl_setpoint(&self) -> Setpoint {
        let st = self.current_sticks();
        let yaw = self.state().euler().2;
        let horizontal = if st.pitch.abs() > STICK_DEADBAND || st.roll.abs() > STICK_DEADBAND {
            let (s, c) = yaw.sin_cos();
            let v = self.params.xy_vel_max;
            let (fwd, right) = (st.pitch * v, st.roll * v);
            Horizontal::Velocity {
                ne_mps: Vector2::new(fwd * c - right * s, fwd * s + right * c),
                accel_ff_mps2: Vector2::zeros(),
            }
        } else {
            Horizontal::Position {
                ne_m: self.target.pos_ned.xy(),
                vel_ff_mps: Vector2::zeros(),
            }
        };
        Setpoint {
            horizontal,
            vertical: self.stick_vertical(&st),
            heading: self.stick_heading(&st),
            speed_limit_mps: None,
            climb_limit_mps: None,
        }
    }

    fn altctl_setpoint(&self) -> Setpoint {
        let st = self.current_sticks();
        let lim = self.params.att_lim;
        Setpoint {
            horizontal: Horizontal::Attitude {
                roll_rad: st.roll * lim,
                pitch_rad: -st.pitch * lim,
            },
            vertical: self.stick_vertical(&st),
            heading: self.stick_heading(&st),
            speed_limit_mps: None,
            climb_limit_mps: None,
        }
    }

    fn stick_setpoint(&self) -> Setpoint {
        let st = self.current_sticks();
        let lim = self.params.att_lim;
        let collective = Vertical::Collective(st.throttle.clamp(0.0, 1.0) * self.params.thrust_max);
        let horizontal = if self.mode == FlightMode::Acro {
            Horizontal::Rates(Vector2::new(
                st.roll * STICK_ACRO_RATE_MAX,
                -st.pitch * STICK_ACRO_RATE_MAX,
            ))
        } else {
            Horizontal::Attitude {
                roll_rad: st.roll * lim,
                pitch_rad: -st.pitch * lim,
            }
        };
        Setpoint {
            horizontal,
            vertical: collective,
            heading: Heading::Rate(st.yaw * STICK_YAW_RATE_MAX),
            speed_limit_mps: None,
            climb_limit_mps: None,
        }
    }

    fn offboard_to_setpoint(&self) -> Setpoint {
        let Some(o) = self.offboard.as_ref() else {
            return Setpoint::hold(self.target.pos_ned, self.target.yaw_rad);
        };
        let thrust_n = |t: f64| t.clamp(0.0, 1.0) * self.params.thrust_max;
        match o.setpoint {
            OffboardSetpoint::Attitude { euler_rad, thrust } => Setpoint {
                horizontal: Horizontal::Attitude {
                    roll_rad: euler_rad.x,
                    pitch_rad: euler_rad.y,
                },
                vertical: Vertical::Collective(thrust_n(thrust)),
                heading: Heading::Angle(euler_rad.z),
                speed_limit_mps: None,
                climb_limit_mps: None,
            },
            OffboardSetpoint::Rates {
                rates_radps,
                thrust,
            } => Setpoint {
                horizontal: Horizontal::Rates(rates_radps.xy()),
                vertical: Vertical::Collective(thrust_n(thrust)),
                heading: Heading::Rate(rates_radps.z),
                speed_limit_mps: None,
                climb_limit_mps: None,
            },
            OffboardSetpoint::Local {
                frame,
                pos,
                vel,
                acc,
                yaw_rad,
                yaw_rate_radps,
            } => {
                let yaw_now = self.state().euler().2;
                let anchor = o.anchor;
                // Body-NED vectors turn with the heading; positions are offsets from the anchor.
                let turn = |v: Vector2<f64>| match frame {
                    OffboardFrame::LocalNed => v,
                    OffboardFrame::BodyNed => {
                        let (s, c) = yaw_now.sin_cos();
                        Vector2::new(v.x * c - v.y * s, v.x * s + v.y * c)
                    }
                };
                let base = match frame {
                    OffboardFrame::LocalNed => Vector3::zeros(),
                    OffboardFrame::BodyNed => anchor.pos_ned,
                };
                let xy = |a: &[Option<f64>; 3]| match (a[0], a[1]) {
                    (Some(x), Some(y)) => Some(Vector2::new(x, y)),
                    _ => None,
                };
                let vel_xy = xy(&vel).map(turn);
                let acc_xy = xy(&acc).map(turn);
                let horizontal = if let Some(p) = xy(&pos) {
                    Horizontal::Position {
                        ne_m: base.xy() + turn(p),
                        vel_ff_mps: vel_xy.unwrap_or_else(Vector2::zeros),
                    }
                } else if let Some(v) = vel_xy {
                    Horizontal::Velocity {
                        ne_mps: v,
                        accel_ff_mps2: acc_xy.unwrap_or_else(Vector2::zeros),
                    }
                } else if let Some(a) = acc_xy {
                    Horizontal::Acceleration(a)
                } else {
                    Horizontal::Position {
                        ne_m: anchor.pos_ned.xy(),
                        vel_ff_mps: Vector2::zeros(),
                    }
                };
                let vertical = if let Some(z) = pos[2] {
                    Vertical::Altitude {
                        alt_m: -(base.z + z),
                        climb_ff_mps: -vel[2].unwrap_or(0.0),
                    }
                } else if let Some(vz) = vel[2] {
                    Vertical::ClimbRate(-vz)
                } else if let Some(az) = acc[2] {
                    Vertical::Acceleration(-az)
                } else {
                    Vertical::Altitude {
                        alt_m: -anchor.pos_ned.z,
                        climb_ff_mps: 0.0,
                    }
                };
                let heading = match (yaw_rad, yaw_rate_radps) {
                    (Some(y), _) => Heading::Angle(wrap_pi(y)),
                    (None, Some(r)) => Heading::Rate(r),
                    (None, None) => Heading::Angle(anchor.yaw_rad),
                };
                Setpoint {
                    horizontal,
                    vertical,
                    heading,
                    speed_limit_mps: None,
                    climb_limit_mps: None,
                }
            }
        }
    }

    /// The thrust commands of the last step, N.
    pub fn motor_commands(&self) -> [f64; 4] {
        self.last_ctrl
    }
}

fn validate_offboard(sp: &OffboardSetpoint) -> Result<(), String> {
    let finite = |v: Option<f64>| v.is_none_or(f64::is_finite);
    match sp {
        OffboardSetpoint::Local {
            pos,
            vel,
            acc,
            yaw_rad,
            yaw_rate_radps,
            ..
        } => {
            let all = pos.iter().chain(vel).chain(acc).copied();
            if !all.clone().all(finite) || !finite(*yaw_rad) || !finite(*yaw_rate_radps) {
                return Err("offboard setpoint has a non-finite value".into());
            }
            if pos.iter().flatten().any(|p| p.abs() > 100_000.0)
                || vel.iter().flatten().any(|v| v.abs() > 100.0)
                || acc.iter().flatten().any(|a| a.abs() > 100.0)
            {
                return Err("offboard setpoint is out of range".into());
            }
            if pos[2].is_some_and(|z| z > 0.0) {
                return Err("offboard position is below home".into());
            }
            Ok(())
        }
        OffboardSetpoint::Attitude { euler_rad, thrust } => {
            if euler_rad.iter().all(|v| v.is_finite()) && thrust.is_finite() {
                Ok(())
            } else {
                Err("attitude setpoint has a non-finite value".into())
            }
        }
        OffboardSetpoint::Rates {
            rates_radps,
            thrust,
        } => {
            if rates_radps.iter().all(|v| v.is_finite() && v.abs() < 50.0) && thrust.is_finite() {
                Ok(())
            } else {
                Err("rate setpoint is not finite or out of range".into())
            }
        }
    }
}

#[cfg(test)]
mod tests;
