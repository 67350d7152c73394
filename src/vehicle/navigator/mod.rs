//! The navigator: what the vehicle flies toward in the position modes — takeoff, hold, goto,
//! return and land — and the mission executor ([`mission`]) that drives AUTO.MISSION.
//!
//! Holds the targets and the mission's progress and moves them on; it reads no clock and
//! switches no mode itself: it says what happened ([`NavEvent`]) and the autopilot acts.
//! Depends on the vehicle's vocabulary, the local frame and the parameters; never on MAVLink,
//! the commander or the failsafes.

pub mod mission;
pub mod orbit;

use super::geo::{GeoPoint, LocalFrame};
use super::{AutoMode, FlightMode, LandedState, Refusal, TargetPoint};
use crate::control::wrap_pi;
use crate::model::PlantState;
use crate::params::ParamSet;
use mission::{Effect, Executor, Guidance, Mission, Progress, Situation};
use nalgebra::{Vector2, Vector3};
use orbit::{Orbit, OrbitRequest};

/// The highest takeoff above home, m.
const MAX_TAKEOFF_M: f64 = 1000.0;
/// A takeoff is complete within this distance of its altitude, m.
const TAKEOFF_DONE_M: f64 = 0.2;
/// An RTL climb or return leg is complete within this distance, m.
const RTL_LEG_DONE_M: f64 = 1.0;
/// A return's last leg starts once the vehicle is slower than this over home, m/s.
const RTL_ARRIVED_MPS: f64 = 0.5;

/// The phases of a return.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum RtlPhase {
    Climb,
    Return,
    Land,
}

/// What the vehicle is flying toward in the position-holding modes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Target {
    /// Position NED, m.
    pub pos_ned: Vector3<f64>,
    /// Heading, rad.
    pub yaw_rad: f64,
    /// Horizontal speed limit, m/s.
    pub speed_mps: Option<f64>,
}

/// Where the vehicle is, as the navigator needs it.
#[derive(Clone, Copy, Debug)]
pub(super) struct Place {
    /// The current position and heading, as a hold target.
    pub here: Target,
    /// Home in the local frame, NED, m.
    pub home_ned: Vector3<f64>,
    /// Altitude above home, m.
    pub alt_above_home_m: f64,
}

/// What a takeoff's altitude tells the users (PX4's navigator's words).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum TakeoffNotice {
    /// No altitude was given: MIS_TAKEOFF_ALT, m.
    Default(f64),
    /// The altitude given was below home + MIS_TAKEOFF_ALT, and is raised to it, m.
    Raised(f64),
}

impl TakeoffNotice {
    /// The text, and whether it is a warning (critical) rather than information: PX4 says
    /// the same words either way.
    pub fn text(self) -> (String, bool) {
        let (TakeoffNotice::Default(m) | TakeoffNotice::Raised(m)) = self;
        (
            format!("Using minimum takeoff altitude: {m:.2} m"),
            matches!(self, TakeoffNotice::Raised(_)),
        )
    }
}

/// What the navigator's progress asks of the autopilot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum NavEvent {
    /// The takeoff altitude is reached: hold there.
    TakeoffComplete,
}

/// The targets of the position modes and the mission's progress.
#[derive(Clone, Debug)]
pub(super) struct Navigator {
    pub target: Target,
    /// The altitude above home that AUTO.TAKEOFF climbs to, m.
    pub takeoff_alt_m: f64,
    pub rtl_phase: RtlPhase,
    /// Where AUTO.LAND (and a return's or a mission's landing) comes down, north and east, m.
    pub land_ne: Vector2<f64>,
    /// A speed set by DO_CHANGE_SPEED, m/s.
    pub cruise_override_mps: Option<f64>,
    mission: Executor,
    /// What the mission asks for this step (AUTO.MISSION only).
    pub guidance: Option<Guidance>,
    /// The orbit flown in ORBIT (the last one, in the other modes).
    pub orbit: Option<Orbit>,
    /// The region of interest (DO_SET_ROI_LOCATION), NED, m: the AUTO modes that hold or
    /// fly to a point face it.
    pub roi_ned: Option<Vector3<f64>>,
    /// Mission items reached since the last look.
    pub mission_reached: Vec<u16>,
}

impl Navigator {
    /// Holding at the origin, heading `yaw_rad`, no mission.
    pub fn new(yaw_rad: f64) -> Navigator {
        Navigator {
            target: Target {
                pos_ned: Vector3::zeros(),
                yaw_rad,
                speed_mps: None,
            },
            takeoff_alt_m: 0.0,
            rtl_phase: RtlPhase::Climb,
            land_ne: Vector2::zeros(),
            cruise_override_mps: None,
            mission: Executor::default(),
            guidance: None,
            orbit: None,
            roi_ned: None,
            mission_reached: Vec::new(),
        }
    }

    /// Where the vehicle is: its hold target here, home, and its altitude above home.
    pub fn place(here: Target, home_ned: Vector3<f64>, alt_above_home_m: f64) -> Place {
        Place {
            here,
            home_ned,
            alt_above_home_m,
        }
    }

    /// The mission and how far it has got.
    pub fn mission(&self) -> &Executor {
        &self.mission
    }

    /// The cruise speed: DO_CHANGE_SPEED's, or MPC_XY_CRUISE, within MPC_XY_VEL_MAX.
    pub fn cruise_speed(&self, params: &ParamSet) -> f64 {
        self.cruise_override_mps
            .unwrap_or(params.xy_cruise)
            .min(params.xy_vel_max)
    }

    /// Sets up the targets of `mode`; returns what to tell the users, if anything.
    pub fn enter(
        &mut self,
        mode: FlightMode,
        place: &Place,
        params: &ParamSet,
        armed: bool,
        landed: bool,
    ) -> Option<String> {
        let here = place.here;
        match mode {
            FlightMode::Auto(AutoMode::Takeoff) => {
                if armed && landed {
                    return Some(self.start_takeoff(params.takeoff_alt, place));
                }
                if !landed {
                    // Already flying: climb to the takeoff altitude where we are.
                    let alt = params.takeoff_alt.max(place.alt_above_home_m);
                    return Some(self.start_takeoff(alt, place));
                }
                // Disarmed on the ground: arming will climb to MIS_TAKEOFF_ALT.
                self.takeoff_alt_m = params.takeoff_alt;
            }
            FlightMode::Auto(AutoMode::Land) => {
                self.land_ne = here.pos_ned.xy();
                self.target.yaw_rad = here.yaw_rad;
            }
            FlightMode::Auto(AutoMode::Rtl) => {
                self.rtl_phase = RtlPhase::Climb;
                let climb_to = here.pos_ned.z.min(place.home_ned.z - params.rtl_return_alt);
                self.target = Target {
                    pos_ned: Vector3::new(here.pos_ned.x, here.pos_ned.y, climb_to),
                    yaw_rad: here.yaw_rad,
                    speed_mps: None,
                };
            }
            // Selected as a mode rather than by DO_ORBIT: PX4's default orbit, here.
            FlightMode::Orbit => {
                self.orbit = Some(Orbit::new(
                    &OrbitRequest::default(),
                    None,
                    here.pos_ned,
                    here.yaw_rad,
                    params,
                ));
            }
            // The offboard anchor is the inputs' (see `Inputs::anchor_offboard`).
            FlightMode::Offboard => {}
            FlightMode::Auto(AutoMode::Mission) => {
                // Resume: the current item is flown again from here (hold times restart).
                self.target = here;
                self.mission.resume();
                self.guidance = None;
            }
            _ => self.target = here,
        }
        None
    }

    /// Climbs to `alt_rel_m` above home where the vehicle is; returns what to tell the users.
    pub fn start_takeoff(&mut self, alt_rel_m: f64, place: &Place) -> String {
        let here = place.here.pos_ned;
        self.takeoff_alt_m = alt_rel_m;
        self.target.pos_ned = Vector3::new(here.x, here.y, place.home_ned.z - alt_rel_m);
        self.target.speed_mps = None;
        format!("Takeoff to {alt_rel_m:.1} m")
    }

    /// The altitude above home a takeoff to `alt_amsl_m` climbs to, and what to tell the
    /// users about it, as PX4's navigator decides: none (or not a number) is MIS_TAKEOFF_ALT,
    /// said as information; one below home + MIS_TAKEOFF_ALT is raised to it, said as a
    /// warning when it was more than 10 cm below. Only one beyond 1,000 m is refused.
    pub fn takeoff_altitude(
        alt_amsl_m: Option<f64>,
        home: &GeoPoint,
        params: &ParamSet,
    ) -> Result<(f64, Option<TakeoffNotice>), Refusal> {
        let minimum = params.takeoff_alt;
        let Some(asked) = alt_amsl_m.filter(|a| a.is_finite()) else {
            return Ok((minimum, Some(TakeoffNotice::Default(minimum))));
        };
        let rel_m = asked - home.alt_amsl_m;
        if rel_m > MAX_TAKEOFF_M {
            return Err(Refusal::TakeoffAltitude {
                asked_amsl_m: asked,
                rel_m,
            });
        }
        if rel_m < minimum {
            // PX4 does not complain of a difference under 10 cm.
            let notice = (rel_m < minimum - 0.1).then_some(TakeoffNotice::Raised(minimum));
            return Ok((minimum, notice));
        }
        Ok((rel_m, None))
    }

    /// Flies to `t` (each coordinate left unset keeps the current one) at `speed` or the
    /// cruise speed, heading `yaw` or as now.
    pub fn reposition(
        &mut self,
        frame: &LocalFrame,
        state: &PlantState,
        t: TargetPoint,
        speed: Option<f64>,
        yaw: Option<f64>,
        cruise_mps: f64,
    ) -> Result<(), Refusal> {
        let cur = frame.to_geo(&state.pos_ned);
        let point = GeoPoint {
            lat_deg: t.lat_deg.unwrap_or(cur.lat_deg),
            lon_deg: t.lon_deg.unwrap_or(cur.lon_deg),
            alt_amsl_m: t.alt_amsl_m.unwrap_or(cur.alt_amsl_m),
        };
        if !point.is_valid() {
            return Err(Refusal::RepositionInvalid);
        }
        let ned = frame.to_ned(&point);
        if ned.xy().norm() > 100_000.0 || ned.z > 0.0 || ned.z < -10_000.0 {
            return Err(Refusal::RepositionOutOfReach);
        }
        self.target = Target {
            pos_ned: ned,
            yaw_rad: yaw.map(wrap_pi).unwrap_or(self.target.yaw_rad),
            speed_mps: speed.or(Some(cruise_mps)),
        };
        Ok(())
    }

    /// Flies the orbit `req` asks for, from `here` and the orbit flown in `mode`, if any.
    pub fn orbit(
        &mut self,
        mode: FlightMode,
        req: &OrbitRequest,
        here: &Target,
        params: &ParamSet,
    ) {
        let now = self.orbit.filter(|_| mode == FlightMode::Orbit);
        self.orbit = Some(Orbit::new(
            req,
            now.as_ref(),
            here.pos_ned,
            here.yaw_rad,
            params,
        ));
    }

    /// DO_CHANGE_SPEED in `mode`: a hold flies on at the new speed, and a mission's own
    /// speed changes give way to it.
    pub fn change_speed(&mut self, mode: FlightMode, speed_mps: Option<f64>) {
        self.cruise_override_mps = speed_mps;
        if mode == FlightMode::Auto(AutoMode::Loiter) {
            self.target.speed_mps = speed_mps;
        }
        if mode == FlightMode::Auto(AutoMode::Mission) {
            self.mission.set_speed(speed_mps);
        }
    }

    /// The legs that follow from progress in `mode`: a takeoff's end, a return's legs.
    pub fn progress(
        &mut self,
        mode: FlightMode,
        state: &PlantState,
        home_ned: Vector3<f64>,
        landed: bool,
        cruise_mps: f64,
    ) -> Option<NavEvent> {
        let alt_above_home_m = home_ned.z - state.pos_ned.z;
        match mode {
            FlightMode::Orbit => {
                if let Some(o) = &mut self.orbit {
                    o.update(state);
                }
            }
            FlightMode::Auto(AutoMode::Takeoff)
                if !landed && (alt_above_home_m - self.takeoff_alt_m).abs() < TAKEOFF_DONE_M =>
            {
                return Some(NavEvent::TakeoffComplete);
            }
            FlightMode::Auto(AutoMode::Rtl) => match self.rtl_phase {
                RtlPhase::Climb
                    if (state.pos_ned.z - self.target.pos_ned.z).abs() < RTL_LEG_DONE_M =>
                {
                    self.rtl_phase = RtlPhase::Return;
                    self.target.pos_ned.x = home_ned.x;
                    self.target.pos_ned.y = home_ned.y;
                    self.target.speed_mps = Some(cruise_mps);
                }
                RtlPhase::Return
                    if (state.pos_ned.xy() - home_ned.xy()).norm() < RTL_LEG_DONE_M
                        && state.vel_ned.xy().norm() < RTL_ARRIVED_MPS =>
                {
                    self.rtl_phase = RtlPhase::Land;
                    self.land_ne = home_ned.xy();
                }
                _ => {}
            },
            _ => {}
        }
        None
    }

    /// True while the vehicle comes down: AUTO.LAND, or a return's last leg.
    pub fn landing(&self, mode: FlightMode) -> bool {
        mode == FlightMode::Auto(AutoMode::Land)
            || (mode == FlightMode::Auto(AutoMode::Rtl) && self.rtl_phase == RtlPhase::Land)
    }

    /// The landed state EXTENDED_SYS_STATE reports in `mode`.
    pub fn landed_state(&self, mode: FlightMode, landed: bool) -> LandedState {
        if landed {
            return LandedState::OnGround;
        }
        match mode {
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
    }

    // ----- The mission -----

    /// Replaces the mission, starting at item `current`.
    pub fn set_mission(&mut self, mission: Mission, current: u16) {
        self.mission = Executor::new(mission, current);
        self.guidance = None;
    }

    /// Makes item `seq` current (and resets the jumps if asked).
    pub fn set_mission_current(&mut self, seq: u16, reset_jumps: bool) -> Result<(), String> {
        self.mission.set_current(seq)?;
        if reset_jumps {
            self.mission.reset_jumps();
        }
        self.guidance = None;
        Ok(())
    }

    /// Makes item `seq` current for a MISSION_START.
    pub fn start_mission_at(&mut self, seq: u16) -> Result<(), String> {
        self.mission.set_current(seq)
    }

    /// After a landing: a mission flown to the end starts over next time (as PX4).
    pub fn rewind_completed_mission(&mut self) {
        if self.mission.progress() == Progress::Complete {
            self.mission.rewind();
        }
    }

    /// What a reboot keeps: `old`'s mission, to be flown from its first item.
    pub fn keep_mission_from(&mut self, old: &Navigator) {
        self.mission = Executor::new(old.mission.mission().clone(), 0);
    }

    /// Runs the mission one step; returns the effects the autopilot carries out (plates,
    /// warnings) and whether the mission asks for a return.
    pub fn fly_mission(&mut self, situation: &Situation) -> (Vec<Effect>, bool) {
        let g = self.mission.update(situation);
        let mut effects = self.mission.take_effects();
        effects.retain(|e| match e {
            Effect::Reached(seq) => {
                self.mission_reached.push(*seq);
                false
            }
            _ => true,
        });
        match g {
            Guidance::ReturnToLaunch => {
                self.guidance = None;
                return (effects, true);
            }
            Guidance::Land { ne_m, yaw_rad } => {
                self.land_ne = ne_m;
                self.target.yaw_rad = yaw_rad;
                self.guidance = Some(g);
            }
            _ => self.guidance = Some(g),
        }
        (effects, false)
    }
}

#[cfg(test)]
mod tests;
