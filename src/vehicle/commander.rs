//! The commander: arming and disarming with their pre-arm checks, mode transitions and their
//! refusals, carrying out the failsafes' decisions, home, and reboots: the typed reasons ([`Refusal`], [`PrearmFailure`]) the
//! vehicle gives when it says no.
//!
//! Part of the autopilot (it carries out its commands on [`Autopilot`]); it speaks domain
//! types only, never MAVLink.

use super::failsafe::{self, Action, Decision, Reason};
use super::geo::GeoPoint;
use super::navigator::Navigator;
use super::{AutoMode, Autopilot, FlightMode, Moment, Outcome, Severity};
use crate::flight::asks_to_leave_ground;
use nalgebra::Vector3;

/// Why the vehicle would not arm without force: the pre-arm checks, which SYS_STATUS also
/// reports (MAV_SYS_STATUS_PREARM_CHECK).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PrearmFailure {
    /// The physics diverged.
    #[error("the simulation diverged; reboot the vehicle")]
    Diverged,
    /// The vehicle is in the air.
    #[error("vehicle is not landed")]
    NotLanded,
    /// A stick mode without sticks.
    #[error("{} needs manual control input", .0.name())]
    NoSticks(FlightMode),
    /// OFFBOARD without setpoints.
    #[error("no offboard setpoints")]
    NoOffboard,
    /// AUTO.MISSION without a mission.
    #[error("no mission to fly")]
    NoMission,
    /// AUTO.MISSION with a mission already flown.
    #[error("the mission has nothing left to fly")]
    NothingLeft,
    /// The battery is empty.
    #[error("battery empty")]
    BatteryEmpty,
    /// A position mode without a fix.
    #[error("{} needs a position fix", .0.name())]
    NoPosition(FlightMode),
}

/// Why a plate setpoint cannot be applied.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlateError {
    /// Not a finite number.
    #[error("{plate} {value} is not finite")]
    NotFinite {
        /// EP1 or EP2.
        plate: &'static str,
        /// The value asked for.
        value: f64,
    },
    /// Beyond the plates' travel (PLATE_TRAVEL).
    #[error("{plate} {} m beyond ±{travel:.3} m", beyond_text(*.value))]
    BeyondTravel {
        /// EP1 or EP2.
        plate: &'static str,
        /// The value asked for, m.
        value: f64,
        /// The travel, m.
        travel: f64,
    },
}

fn beyond_text(v: f64) -> String {
    if v.abs() < 1e3 {
        format!("{v:.3}")
    } else {
        format!("{v:.1e}")
    }
}

/// Why the vehicle refused or could not carry out a command; `Display` is what the users are
/// told.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Refusal {
    /// Arming refused by a pre-arm check.
    #[error("Arming denied: {0}")]
    Arming(PrearmFailure),
    /// Disarming in the air without force.
    #[error("Disarming denied: vehicle is not landed")]
    DisarmInAir,
    /// A takeoff altitude beyond 1,000 m above home.
    #[error("Takeoff denied: {asked_amsl_m:.1} m AMSL is {rel_m:.1} m above home (at most 1000 m)")]
    TakeoffAltitude {
        /// The AMSL altitude asked for (param7 is AMSL: said so, for the client that sent a
        /// height).
        asked_amsl_m: f64,
        /// The altitude above home it means, m.
        rel_m: f64,
    },
    /// A takeoff of a disarmed vehicle in the air.
    #[error("Takeoff denied: disarmed in the air")]
    TakeoffDisarmedInAir,
    /// A mode that needs a position, without a fix.
    #[error("Switching to {} denied: no position fix", .0.name())]
    ModeNeedsPosition(FlightMode),
    /// AUTO.READY is reported, never selected.
    #[error("Mode AUTO.READY cannot be selected")]
    ReadyNotSelectable,
    /// AUTO.MISSION without a mission.
    #[error("Mission mode denied: no mission")]
    MissionModeNoMission,
    /// AUTO.MISSION on the ground with the mission flown.
    #[error("Mission mode denied: the mission has nothing left to fly")]
    MissionModeNothingLeft,
    /// OFFBOARD before the setpoints stream.
    #[error("Switching to OFFBOARD rejected: no offboard setpoints")]
    OffboardNoSetpoints,
    /// A stick mode in flight without sticks.
    #[error("Switching to {} denied: no manual control input", .0.name())]
    ModeNeedsSticks(FlightMode),
    /// MISSION_START without a mission.
    #[error("Mission start denied: no mission")]
    MissionStartNoMission,
    /// MISSION_START at an item that does not exist.
    #[error("Mission start denied: {0}")]
    MissionStartItem(String),
    /// DO_SET_MISSION_CURRENT at an item that does not exist.
    #[error("Set mission item failed: {0}")]
    MissionCurrent(String),
    /// A reposition on the ground.
    #[error("Reposition denied: not flying")]
    RepositionNotFlying,
    /// A reposition to no valid place.
    #[error("Reposition denied: invalid position")]
    RepositionInvalid,
    /// A reposition too far away.
    #[error("Reposition denied: target out of reach")]
    RepositionOutOfReach,
    /// An orbit on the ground.
    #[error("Orbit denied: not flying")]
    OrbitNotFlying,
    /// An orbit about no valid or reachable place.
    #[error("Orbit denied: centre or altitude out of reach")]
    OrbitOutOfReach,
    /// A region of interest that is no valid place.
    #[error("ROI denied: invalid position")]
    RoiInvalid,
    /// DO_LAND_START on the ground.
    #[error("Land start denied: not flying")]
    LandStartNotFlying,
    /// DO_LAND_START without a landing in the mission.
    #[error("Land start denied: the mission has no DO_LAND_START item")]
    LandStartNone,
    /// A motor test with COM_MOT_TEST_EN at 0.
    #[error("Motor test denied: COM_MOT_TEST_EN is 0")]
    MotorTestDisabled,
    /// A motor test armed or in the air.
    #[error("Motor test denied: disarm on the ground first")]
    MotorTestArmed,
    /// A motor test of a motor that does not exist.
    #[error("Motor test denied: no motor {0} (1 to 4)")]
    MotorTestNoMotor(usize),
    /// A home that is no valid place.
    #[error("Set home denied: invalid position")]
    HomeInvalid,
    /// A home too far away.
    #[error("Set home denied: too far away")]
    HomeTooFar,
    /// A plate setpoint that cannot be applied.
    #[error("Plates denied: {0}")]
    Plates(PlateError),
    /// A reboot while armed.
    #[error("Reboot denied: disarm first")]
    RebootArmed,
    /// Failure injection with SYS_FAILURE_EN at 0.
    #[error("Failure injection denied: SYS_FAILURE_EN is 0")]
    FailureInjectionDisabled,
    /// A failure of a motor or plate that does not exist.
    #[error("{0}")]
    NoSuchUnit(String),
    /// A request the MAVLink layer could not make a command of (a bad mode number, say),
    /// in its words.
    #[error("{0}")]
    Request(String),
}

/// The commander's own state: arming and what follows from it.
#[derive(Clone, Debug)]
pub(super) struct Arming {
    /// The motors are armed.
    pub armed: bool,
    /// When the motors were armed (a client's arming).
    pub armed_at: Moment,
    /// The vehicle has left the ground since it was armed.
    pub flown_since_arming: bool,
    /// Simulation time of the last touchdown, s.
    pub landed_at_s: f64,
    /// The physics has diverged and the users have been told; the vehicle is frozen.
    pub halted: bool,
    /// Home was set by a command (DO_SET_HOME), so arming leaves it where it is.
    pub home_by_command: bool,
}

impl Default for Arming {
    fn default() -> Arming {
        Arming {
            armed: false,
            armed_at: Moment {
                sim_s: 0.0,
                wall_s: None,
            },
            flown_since_arming: false,
            landed_at_s: 0.0,
            halted: false,
            home_by_command: false,
        }
    }
}

impl Autopilot {
    /// Why the vehicle would refuse to arm now without force, if it would: the pre-arm
    /// checks, also what SYS_STATUS reports as MAV_SYS_STATUS_PREARM_CHECK.
    pub fn prearm_check(&self) -> Result<(), PrearmFailure> {
        let mission = self.nav.mission();
        if self.arming.halted {
            return Err(PrearmFailure::Diverged);
        }
        if !self.landed() {
            return Err(PrearmFailure::NotLanded);
        }
        if self.mode.needs_sticks() && !self.sticks_fresh() {
            return Err(PrearmFailure::NoSticks(self.mode));
        }
        if self.mode == FlightMode::Offboard && !self.offboard_fresh() {
            return Err(PrearmFailure::NoOffboard);
        }
        if self.mode == FlightMode::Auto(AutoMode::Mission) && !mission.can_start_on_ground() {
            return Err(if mission.mission().is_empty() {
                PrearmFailure::NoMission
            } else {
                PrearmFailure::NothingLeft
            });
        }
        if self.battery.remaining() <= 0.05 {
            return Err(PrearmFailure::BatteryEmpty);
        }
        if self.mode.needs_position() && !self.has_position() {
            return Err(PrearmFailure::NoPosition(self.mode));
        }
        Ok(())
    }

    pub(super) fn arm(&mut self, force: bool) -> Outcome {
        if self.arming.armed {
            return Outcome::Accepted;
        }
        if self.arming.halted {
            // Not even forced: there is no vehicle left to fly.
            return self.deny(Refusal::Arming(PrearmFailure::Diverged));
        }
        if !force && let Err(why) = self.prearm_check() {
            return self.deny(Refusal::Arming(why));
        }
        self.arming.armed = true;
        self.arming.armed_at = self.moment();
        // Home is where the vehicle arms on the ground (as PX4 sets it), unless a command
        // put it somewhere.
        if self.landed() && !self.arming.home_by_command && self.has_position() {
            self.home_ned = self.state().pos_ned;
            self.home = self.frame.to_geo(&self.home_ned);
        }
        self.arming.flown_since_arming = false;
        self.flight.controller.reset();
        if self.landed() {
            self.nav.target = self.here();
        }
        self.say(Severity::Info, "Armed");
        if self.mode == FlightMode::Auto(AutoMode::Takeoff) && self.landed() {
            // The altitude of a takeoff command sent before arming, or MIS_TAKEOFF_ALT.
            self.start_takeoff(self.nav.takeoff_alt_m);
        }
        Outcome::Accepted
    }

    pub(super) fn disarm(&mut self, force: bool) -> Outcome {
        if !self.arming.armed {
            return Outcome::Accepted;
        }
        if !self.landed() && !force {
            return self.deny(Refusal::DisarmInAir);
        }
        self.do_disarm("Disarmed");
        Outcome::Accepted
    }

    pub(super) fn do_disarm(&mut self, why: &str) {
        self.arming.armed = false;
        self.flight.controller.reset();
        self.say(Severity::Info, why.to_string());
        // A mission flown to the end and landed starts over next time (as PX4).
        if self.landed() {
            self.nav.rewind_completed_mission();
        }
    }

    /// Disarms a landed vehicle once its delay has passed: after a landing COM_DISARM_LAND
    /// on the vehicle's own clock; before a takeoff COM_DISARM_PRFLT, waiting for the client
    /// that armed it on both clocks (see [`Moment`]). Not while it is asked to climb.
    pub(super) fn auto_disarm(&mut self) {
        if !(self.arming.armed && self.landed()) {
            return;
        }
        let due = if self.arming.flown_since_arming {
            let delay = self.params.disarm_land;
            delay >= 0.0 && self.time_s() - self.arming.landed_at_s >= delay
        } else {
            let delay = self.params.disarm_prflt;
            delay >= 0.0 && self.time_since(self.arming.armed_at) >= delay
        };
        let hover_n = self.flight.plant.airframe().hover_thrust_n();
        let idle = !asks_to_leave_ground(&self.current_setpoint(), hover_n);
        if due && idle {
            self.do_disarm(if self.arming.flown_since_arming {
                "Disarmed after landing"
            } else {
                "Disarmed: no takeoff after arming"
            });
        }
    }

    /// Switches mode if the vehicle's state allows it.
    pub(super) fn set_mode(&mut self, mode: FlightMode) -> Outcome {
        if mode == self.mode {
            return Outcome::Accepted;
        }
        if mode.needs_position() && !self.has_position() {
            return self.deny(Refusal::ModeNeedsPosition(mode));
        }
        let mission = self.nav.mission();
        let refusal = match mode {
            FlightMode::Auto(AutoMode::Ready) => Some(Refusal::ReadyNotSelectable),
            FlightMode::Auto(AutoMode::Mission) if mission.mission().is_empty() => {
                Some(Refusal::MissionModeNoMission)
            }
            FlightMode::Auto(AutoMode::Mission)
                if self.arming.armed && self.landed() && !mission.can_start_on_ground() =>
            {
                Some(Refusal::MissionModeNothingLeft)
            }
            FlightMode::Offboard if !self.offboard_fresh() => {
                let why = Refusal::OffboardNoSetpoints;
                self.say(Severity::Critical, why.to_string());
                return Outcome::TemporarilyRejected(why);
            }
            m if m.needs_sticks() && !self.sticks_fresh() && self.arming.armed => {
                Some(Refusal::ModeNeedsSticks(m))
            }
            _ => None,
        };
        if let Some(why) = refusal {
            return self.deny(why);
        }
        self.enter_mode(mode);
        Outcome::Accepted
    }

    /// Enters `mode`, the navigator setting up its targets (no checks).
    pub(super) fn enter_mode(&mut self, mode: FlightMode) {
        let here = self.here();
        if mode == FlightMode::Offboard {
            self.inputs.anchor_offboard(here);
        }
        let alt = self.alt_above_home_m();
        let place = Navigator::place(here, self.home_ned, alt);
        if let Some(text) =
            self.nav
                .enter(mode, &place, &self.params, self.arming.armed, self.landed())
        {
            self.say(Severity::Info, text);
        }
        self.mode = mode;
    }

    pub(super) fn set_home(&mut self, use_current: bool, point: GeoPoint) -> Outcome {
        let new_home = if use_current {
            self.position_geo()
        } else {
            point
        };
        if !new_home.is_valid() {
            return self.deny(Refusal::HomeInvalid);
        }
        let ned = self.frame.to_ned(&new_home);
        if ned.xy().norm() > 100_000.0 || ned.z.abs() > 10_000.0 {
            return self.deny(Refusal::HomeTooFar);
        }
        self.home = new_home;
        self.home_ned = ned;
        self.arming.home_by_command = true;
        self.say(Severity::Info, "Home position set");
        Outcome::Accepted
    }

    /// Starts the vehicle again as a reboot of a real autopilot in SITL would: on the ground
    /// where it booted, disarmed, in POSCTL, battery full, nothing broken, no failsafe, and the
    /// physics running again if it had diverged. What a real autopilot keeps in its storage
    /// is kept: the parameters, the mission (to be flown from its first item), the fence and
    /// the rally points. The simulation clock runs on. Denied while armed, as PX4 does.
    pub(super) fn reboot(&mut self) -> Outcome {
        if self.arming.armed {
            return self.deny(Refusal::RebootArmed);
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

    /// The physics diverged: disarms, and tells the users once. The plant stays frozen at its
    /// last sane state.
    #[cold]
    pub(super) fn halt(&mut self, why: String) {
        self.arming.halted = true;
        self.say(
            Severity::Emergency,
            format!("Simulation halted: {why}. Reboot the vehicle to fly again"),
        );
        if self.arming.armed {
            self.do_disarm("Disarmed: simulation halted");
        }
    }

    /// The failsafes of this step, each carried out before the next is looked at.
    pub(super) fn failsafes(&mut self, dt_s: f64) {
        // Nothing acts on a vehicle disarmed or on the ground (see `Failsafe::evaluate`).
        if !self.arming.armed || self.landed() {
            return;
        }
        let (roll, pitch, _) = self.state().euler();
        self.failsafe.watch_attitude(self.mode, roll, pitch, dt_s);
        loop {
            let mode = self.mode;
            // Each input's freshness is looked at only in the modes whose failsafe reads it.
            let offboard = mode == FlightMode::Offboard;
            let situation = failsafe::Situation {
                mode,
                armed: self.arming.armed,
                landed: self.landed(),
                landing: self.nav.landing(mode),
                has_position: self.has_position(),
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

    /// Carries out a failsafe's decision. A mode that needs a position the vehicle does not
    /// have becomes AUTO.LAND (it would only be left again at the next step); a battery
    /// failsafe that would not change the mode, or comes while landing, only warns.
    pub(super) fn apply_failsafe(&mut self, d: Decision) {
        // (The geofence acts only with a fix, so this never changes its mode.)
        let mode = d.action.mode().map(|m| {
            if m.needs_position() && !self.has_position() {
                FlightMode::Auto(AutoMode::Land)
            } else {
                m
            }
        });
        let battery = matches!(d.reason, Reason::Battery { .. });
        let landing = self.mode == FlightMode::Auto(AutoMode::Land);
        match (d.action, mode) {
            (_, Some(m)) if battery && (landing || m == self.mode) => {
                self.say(Severity::Warning, d.warn_text());
            }
            (_, Some(m)) => {
                self.say(Severity::Critical, d.switch_text(m));
                // Entered even when already in that mode: a hold holds here, not at an old
                // target.
                self.enter_mode(m);
            }
            (Action::Terminate, None) => {
                let (text, why) = d.terminate_texts();
                self.say(Severity::Critical, text);
                self.do_disarm(why);
            }
            (Action::Warn, None) => {
                let severity = match d.reason {
                    Reason::Attitude => Severity::Critical,
                    _ => Severity::Warning,
                };
                self.say(severity, d.warn_text());
            }
            _ => {}
        }
    }

    /// Tells the users why `why` was refused, and answers DENIED.
    pub(super) fn deny(&mut self, why: Refusal) -> Outcome {
        self.say(Severity::Critical, why.to_string());
        Outcome::Denied(why)
    }
}
