//! The commander: the arming state machine with its pre-arm checks, the mode and the
//! transitions it refuses, what a failsafe's decision comes to, and home; and the typed
//! reasons ([`Refusal`], [`PrearmFailure`]) the vehicle gives when it says no.
//!
//! Owns its state and returns decisions, as the navigator, the failsafes and the land
//! detector do: it is told what it looks at ([`Readiness`], the clock, where the vehicle is)
//! and the autopilot carries out what it decides. Depends on the vehicle's vocabulary, the
//! local frame, the failsafes' decisions and the parameters; never on the autopilot or
//! MAVLink.

use super::failsafe::{Action, Decision, Reason};
use super::geo::{GeoPoint, LocalFrame};
use super::land::LandEvent;
use super::px4_mode::px4_mode;
use super::{AutoMode, FlightMode, Moment, Severity};
use crate::params::ParamSet;
use nalgebra::Vector3;

mod estimator_check;
pub use estimator_check::{EstimatorCheck, EstimatorFailure, FusionEvent};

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
    #[error("{} needs manual control input", mode_name(.0))]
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
    #[error("{} needs a position fix", mode_name(.0))]
    NoPosition(FlightMode),
    /// The estimator is not ready (not converged): PX4's words for why.
    #[error("{0}")]
    Estimator(EstimatorFailure),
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

/// A mode's name in the users' words, as PX4's table says it.
fn mode_name(mode: &FlightMode) -> &'static str {
    px4_mode(*mode).name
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
    /// Arming refused because the estimator has not converged, as PX4's estimator checks
    /// say it.
    #[error("Preflight Fail: {0}")]
    Preflight(EstimatorFailure),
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
    #[error("Switching to {} denied: no position fix", mode_name(.0))]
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
    #[error("Switching to {} denied: no manual control input", mode_name(.0))]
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

/// What the commander's checks look at, taken fresh for each request.
#[derive(Clone, Copy, Debug)]
pub(super) struct Readiness {
    /// The land detector says the vehicle is on the ground.
    pub landed: bool,
    /// The vehicle knows its position (the estimate's position is valid; on the truth, the
    /// GPS works).
    pub has_position: bool,
    /// Why the estimator is not ready for a position mode, if it is not (none on the truth).
    pub estimator: Option<EstimatorFailure>,
    /// Sticks have been heard within COM_RC_LOSS_T.
    pub sticks_fresh: bool,
    /// Offboard setpoints have been heard within COM_OF_LOSS_T.
    pub offboard_fresh: bool,
    /// Charge left, 0 … 1.
    pub battery_remaining: f64,
    /// There is no mission.
    pub mission_empty: bool,
    /// The mission has something left to fly from the ground.
    pub mission_can_start_on_ground: bool,
}

/// What an accepted arming request comes to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Armed {
    /// The motors were armed already: nothing changes.
    Already,
    /// The motors are armed now; `takeoff` when a takeoff waits for it (AUTO.TAKEOFF on the
    /// ground) and climbs at once.
    Now {
        /// A takeoff is waiting.
        takeoff: bool,
    },
}

/// What an accepted disarming request comes to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Disarmed {
    /// The motors were disarmed already: nothing changes.
    Already,
    /// The motors are to stop now.
    Now,
}

/// What an accepted mode request comes to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum ModeChange {
    /// The vehicle is in that mode already: nothing changes.
    Already,
    /// The mode is to be entered.
    Enter,
}

/// What a failsafe's decision comes to.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Response {
    /// Tell the users, and fly on.
    Tell(Severity, String),
    /// Tell the users and enter `mode`, even when already in it: a hold holds here, not at
    /// an old target.
    Switch {
        /// How loudly (critical, but for a mode given back).
        severity: Severity,
        /// What the users are told.
        text: String,
        /// The mode entered.
        mode: FlightMode,
    },
    /// Tell the users (critical) and stop the motors, saying `why`.
    Terminate {
        /// What the users are told.
        text: &'static str,
        /// What the disarm says.
        why: &'static str,
    },
}

/// Home: where RTL returns to and what relative altitudes refer to.
#[derive(Clone, Copy, Debug)]
struct Home {
    geo: GeoPoint,
    /// In the local frame, NED, m.
    ned: Vector3<f64>,
    /// The heading at home, rad (the boot heading).
    yaw_rad: f64,
    /// Set by a command (DO_SET_HOME), so arming leaves it where it is.
    by_command: bool,
}

/// The commander's state: the mode, arming and what follows from it, and home.
#[derive(Clone, Debug)]
pub(super) struct Commander {
    mode: FlightMode,
    /// The motors are armed.
    armed: bool,
    /// When the motors were armed (a client's arming).
    armed_at: Moment,
    /// The vehicle has left the ground since it was armed.
    flown_since_arming: bool,
    /// Simulation time of the last touchdown, s.
    landed_at_s: f64,
    /// The physics has diverged and the users have been told; the vehicle is frozen.
    halted: bool,
    home: Home,
    /// The estimator checks, from the first look at the estimator on (none on the truth).
    estimator: Option<EstimatorCheck>,
}

impl Commander {
    /// A vehicle booted disarmed in POSCTL, home at `home` (the local frame's origin),
    /// heading `home_yaw_rad`.
    pub fn new(home: GeoPoint, home_yaw_rad: f64) -> Commander {
        Commander {
            mode: FlightMode::PosCtl,
            armed: false,
            armed_at: Moment {
                sim_s: 0.0,
                wall_s: None,
            },
            flown_since_arming: false,
            landed_at_s: 0.0,
            halted: false,
            home: Home {
                geo: home,
                ned: Vector3::zeros(),
                yaw_rad: home_yaw_rad,
                by_command: false,
            },
            estimator: None,
        }
    }

    /// Runs the estimator checks at `now_s` on the estimator's `status` and the latest GPS
    /// sample. The first look starts them valid when the estimator has converged already (a
    /// warm start in the air), failed otherwise, as PX4's at boot.
    pub fn check_estimator(
        &mut self,
        now_s: f64,
        status: &crate::estimator::Status,
        gps: Option<&crate::sensors::GpsSample>,
        params: &ParamSet,
    ) -> Option<FusionEvent> {
        let check = self.estimator.get_or_insert_with(|| {
            let mut c = EstimatorCheck::new(now_s);
            if status.converged() {
                c = EstimatorCheck::new(now_s - 2.0 * estimator_check::PROBATION_S);
                c.update(now_s, status, gps, params);
            }
            c
        });
        let event = check.update(now_s, status, gps, params);
        // Only a flight hears of GNSS fusion starting and stopping, as in PX4.
        event.filter(|_| self.armed)
    }

    /// The estimator checks, when the vehicle flies on an estimate and they have run.
    pub fn estimator_check(&self) -> Option<&EstimatorCheck> {
        self.estimator.as_ref()
    }

    /// The flight mode.
    pub fn mode(&self) -> FlightMode {
        self.mode
    }

    /// True when the motors are armed.
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// True once the physics has diverged: nothing flies until a reboot.
    pub fn halted(&self) -> bool {
        self.halted
    }

    /// Home, as latitude, longitude and AMSL altitude.
    pub fn home(&self) -> GeoPoint {
        self.home.geo
    }

    /// Home in the local frame, NED, m.
    pub fn home_ned(&self) -> Vector3<f64> {
        self.home.ned
    }

    /// The heading at home, rad.
    pub fn home_yaw_rad(&self) -> f64 {
        self.home.yaw_rad
    }

    /// Why the vehicle would refuse to arm now without force, if it would: the pre-arm
    /// checks, also what SYS_STATUS reports as MAV_SYS_STATUS_PREARM_CHECK.
    pub fn prearm_check(&self, r: &Readiness) -> Result<(), PrearmFailure> {
        if self.halted {
            return Err(PrearmFailure::Diverged);
        }
        if !r.landed {
            return Err(PrearmFailure::NotLanded);
        }
        if self.mode.needs_sticks() && !r.sticks_fresh {
            return Err(PrearmFailure::NoSticks(self.mode));
        }
        if self.mode == FlightMode::Offboard && !r.offboard_fresh {
            return Err(PrearmFailure::NoOffboard);
        }
        if self.mode == FlightMode::Auto(AutoMode::Mission) && !r.mission_can_start_on_ground {
            return Err(if r.mission_empty {
                PrearmFailure::NoMission
            } else {
                PrearmFailure::NothingLeft
            });
        }
        if r.battery_remaining <= 0.05 {
            return Err(PrearmFailure::BatteryEmpty);
        }
        // Every mode needs an attitude; the position modes need the position too.
        if let Some(why) = r.estimator
            && (why == EstimatorFailure::MissingData || self.mode.needs_position())
        {
            return Err(PrearmFailure::Estimator(why));
        }
        if self.mode.needs_position() && !r.has_position {
            return Err(PrearmFailure::NoPosition(self.mode));
        }
        Ok(())
    }

    /// Arms at `now` if the checks allow it (`force` skips them, but never a halted
    /// vehicle's). Home moves to where the vehicle arms on the ground, `pos_ned` (as PX4 sets
    /// it), unless a command put it somewhere.
    pub fn arm(
        &mut self,
        force: bool,
        r: &Readiness,
        now: Moment,
        pos_ned: Vector3<f64>,
        frame: &LocalFrame,
    ) -> Result<Armed, Refusal> {
        if self.armed {
            return Ok(Armed::Already);
        }
        if self.halted {
            // Not even forced: there is no vehicle left to fly.
            return Err(Refusal::Arming(PrearmFailure::Diverged));
        }
        if !force && let Err(why) = self.prearm_check(r) {
            return Err(match why {
                PrearmFailure::Estimator(e) => Refusal::Preflight(e),
                why => Refusal::Arming(why),
            });
        }
        self.armed = true;
        self.armed_at = now;
        if r.landed && !self.home.by_command && r.has_position {
            self.home.ned = pos_ned;
            self.home.geo = frame.to_geo(&pos_ned);
        }
        self.flown_since_arming = false;
        Ok(Armed::Now {
            takeoff: self.mode == FlightMode::Auto(AutoMode::Takeoff) && r.landed,
        })
    }

    /// Whether a disarming request is to be carried out: on the ground, or in the air with
    /// `force`.
    pub fn check_disarm(&self, force: bool, landed: bool) -> Result<Disarmed, Refusal> {
        if !self.armed {
            return Ok(Disarmed::Already);
        }
        if !landed && !force {
            return Err(Refusal::DisarmInAir);
        }
        Ok(Disarmed::Now)
    }

    /// The motors stop: a disarming request carried out, or the vehicle's own (a failsafe,
    /// a halt, the auto-disarm).
    pub fn disarm_now(&mut self) {
        self.armed = false;
    }

    /// Why a landed vehicle is to disarm now, if its delay has passed: after a landing
    /// COM_DISARM_LAND on the vehicle's own clock; before a takeoff COM_DISARM_PRFLT, waiting
    /// for the client that armed it on both clocks (see [`Moment`]). The caller keeps it
    /// armed while it is asked to climb.
    pub fn auto_disarm(
        &self,
        landed: bool,
        now: Moment,
        params: &ParamSet,
    ) -> Option<&'static str> {
        if !(self.armed && landed) {
            return None;
        }
        let due = if self.flown_since_arming {
            let delay = params.disarm_land;
            delay >= 0.0 && now.sim_s - self.landed_at_s >= delay
        } else {
            let delay = params.disarm_prflt;
            delay >= 0.0 && now.since(self.armed_at) >= delay
        };
        due.then_some(if self.flown_since_arming {
            "Disarmed after landing"
        } else {
            "Disarmed: no takeoff after arming"
        })
    }

    /// Notes the land detector's news at simulation time `time_s`.
    pub fn land_event(&mut self, event: LandEvent, time_s: f64) {
        match event {
            LandEvent::Liftoff => self.flown_since_arming = true,
            LandEvent::Touchdown => self.landed_at_s = time_s,
        }
    }

    /// Whether the vehicle's state allows switching to `mode`. OFFBOARD before the setpoints
    /// stream is refused for now only ([`Refusal::is_temporary`]).
    pub fn check_mode(&self, mode: FlightMode, r: &Readiness) -> Result<ModeChange, Refusal> {
        if mode == self.mode {
            return Ok(ModeChange::Already);
        }
        if mode.needs_position() && !r.has_position {
            return Err(Refusal::ModeNeedsPosition(mode));
        }
        let refusal = match mode {
            FlightMode::Auto(AutoMode::Ready) => Some(Refusal::ReadyNotSelectable),
            FlightMode::Auto(AutoMode::Mission) if r.mission_empty => {
                Some(Refusal::MissionModeNoMission)
            }
            FlightMode::Auto(AutoMode::Mission)
                if self.armed && r.landed && !r.mission_can_start_on_ground =>
            {
                Some(Refusal::MissionModeNothingLeft)
            }
            FlightMode::Offboard if !r.offboard_fresh => Some(Refusal::OffboardNoSetpoints),
            m if m.needs_sticks() && !r.sticks_fresh && self.armed => {
                Some(Refusal::ModeNeedsSticks(m))
            }
            _ => None,
        };
        match refusal {
            Some(why) => Err(why),
            None => Ok(ModeChange::Enter),
        }
    }

    /// Records `mode` as the mode flown (no checks: the caller checked, or the vehicle
    /// switches itself).
    pub fn enter(&mut self, mode: FlightMode) {
        self.mode = mode;
    }

    /// What a failsafe's decision comes to, if anything. A mode that needs a position the
    /// vehicle does not have becomes AUTO.LAND (it would only be left again at the next
    /// step); a battery failsafe that would not change the mode, or comes while landing, only
    /// warns.
    pub fn respond(&self, d: Decision, has_position: bool) -> Option<Response> {
        // (The geofence acts only with a fix, so this never changes its mode.)
        let mode = d.action.mode().map(|m| {
            if m.needs_position() && !has_position {
                FlightMode::Auto(AutoMode::Land)
            } else {
                m
            }
        });
        let battery = matches!(d.reason, Reason::Battery { .. });
        let landing = self.mode == FlightMode::Auto(AutoMode::Land);
        match (d.action, mode) {
            (_, Some(m)) if battery && (landing || m == self.mode) => {
                Some(Response::Tell(Severity::Warning, d.warn_text()))
            }
            (_, Some(m)) => Some(Response::Switch {
                severity: if d.reason == Reason::PositionRegained {
                    Severity::Info
                } else {
                    Severity::Critical
                },
                text: d.switch_text(m),
                mode: m,
            }),
            (Action::Terminate, None) => {
                let (text, why) = d.terminate_texts();
                Some(Response::Terminate { text, why })
            }
            (Action::Warn, None) => {
                let severity = match d.reason {
                    Reason::Attitude => Severity::Critical,
                    _ => Severity::Warning,
                };
                Some(Response::Tell(severity, d.warn_text()))
            }
            _ => None,
        }
    }

    /// Moves home to `point` (DO_SET_HOME), if it is a valid place within reach of the local
    /// frame's origin; arming leaves it there from now on.
    pub fn set_home(&mut self, point: GeoPoint, frame: &LocalFrame) -> Result<(), Refusal> {
        if !point.is_valid() {
            return Err(Refusal::HomeInvalid);
        }
        let ned = frame.to_ned(&point);
        if ned.xy().norm() > 100_000.0 || ned.z.abs() > 10_000.0 {
            return Err(Refusal::HomeTooFar);
        }
        self.home.geo = point;
        self.home.ned = ned;
        self.home.by_command = true;
        Ok(())
    }

    /// Whether the vehicle may reboot: not while armed, as PX4.
    pub fn check_reboot(&self) -> Result<(), Refusal> {
        if self.armed {
            return Err(Refusal::RebootArmed);
        }
        Ok(())
    }

    /// The physics diverged: nothing arms again until a reboot.
    pub fn halt(&mut self) {
        self.halted = true;
    }
}

impl Refusal {
    /// True when the request may succeed if asked again as it is, once what it waits for
    /// comes (OFFBOARD once the setpoints stream): MAV_RESULT_TEMPORARILY_REJECTED.
    pub fn is_temporary(&self) -> bool {
        matches!(self, Refusal::OffboardNoSetpoints)
    }
}

#[cfg(test)]
mod tests;
