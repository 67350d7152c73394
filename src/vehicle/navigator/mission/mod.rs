//! Missions as the autopilot flies them: items in domain terms, the validated plan, and the
//! executor that turns the current item into guidance one fixed step at a time.
//!
//! Knows nothing of MAVLink (wire numbers are converted in `mavlink::mission_protocol`) and reads no
//! clock: hold times advance by the `dt_s` the autopilot passes in, so a speed-up changes
//! nothing. Positions are resolved against the local frame and home when an item starts.

mod plan;

pub use plan::*;

use crate::control::{PlateMode, wrap_pi};
use crate::vehicle::geo::{GeoPoint, LocalFrame};
use nalgebra::{Vector2, Vector3};

/// Vertical acceptance of a position item, m (PX4's NAV_MC_ALT_RAD).
pub const ALT_ACCEPT_M: f64 = 0.8;
/// Items that take no flight time (DO items, jumps) run back to back within one step; more
/// than this many in a row means the plan loops without ever flying anywhere.
const MAX_INSTANT_ITEMS: usize = 4 * MAX_ITEMS;

/// How far a mission has got, independent of the flight mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Progress {
    /// No mission stored.
    #[default]
    NoMission,
    /// Stored, never flown (or rewound).
    NotStarted,
    /// Flown at least one step and not finished (active in AUTO.MISSION, paused otherwise).
    Started,
    /// The last item is done (or the mission handed over to RTL).
    Complete,
}

/// What the vehicle is and where, as the executor needs it each step.
#[derive(Clone, Copy, Debug)]
pub struct Situation {
    /// Position NED, m.
    pub pos_ned: Vector3<f64>,
    /// Heading, rad.
    pub yaw_rad: f64,
    /// True when on the ground.
    pub landed: bool,
    /// The local frame.
    pub frame: LocalFrame,
    /// Home (relative altitudes refer to it).
    pub home: GeoPoint,
    /// Default acceptance radius, m (NAV_ACC_RAD).
    pub nav_acc_rad_m: f64,
    /// Takeoff altitude above home when an item gives none, m (MIS_TAKEOFF_ALT).
    pub takeoff_alt_m: f64,
    /// Cruise speed when the mission has not changed it, m/s.
    pub cruise_mps: f64,
    /// Heading error within which a CONDITION_YAW is reached, rad (MIS_YAW_ERR).
    pub yaw_err_rad: f64,
    /// The step, s.
    pub dt_s: f64,
}

/// What the executor wants the vehicle to do this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Guidance {
    /// Fly to a point at a horizontal speed.
    Fly {
        /// Target NED, m.
        pos_ned: Vector3<f64>,
        /// Heading, rad.
        yaw_rad: f64,
        /// Horizontal speed limit, m/s.
        speed_mps: f64,
    },
    /// Climb to a point at the takeoff climb rate.
    Climb {
        /// Target NED, m.
        pos_ned: Vector3<f64>,
        /// Heading, rad.
        yaw_rad: f64,
    },
    /// Descend and land over a point.
    Land {
        /// North, east, m.
        ne_m: Vector2<f64>,
        /// Heading, rad.
        yaw_rad: f64,
    },
    /// Hold a point.
    Hold {
        /// Target NED, m.
        pos_ned: Vector3<f64>,
        /// Heading, rad.
        yaw_rad: f64,
    },
    /// Hand over to the return mode.
    ReturnToLaunch,
}

/// Something the mission did that the autopilot acts on or reports.
#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    /// Item `seq` was reached (a position) or done (an action).
    Reached(u16),
    /// Apply a plate setpoint.
    SetPlates {
        /// EP1 setpoint, m (None: keep).
        ep1_m: Option<f64>,
        /// EP2 setpoint, m (None: keep).
        ep2_m: Option<f64>,
        /// Plate mode (None: keep).
        mode: Option<PlateMode>,
    },
    /// Face this point from now on, NED (None: no longer).
    Roi(Option<Vector3<f64>>),
    /// Tell the user.
    Warn(String),
}

/// Where the current item has got.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
enum Phase {
    /// Nothing resolved yet.
    #[default]
    Start,
    /// Flying to the item's position.
    Going { target: Vector3<f64> },
    /// At the position, waiting.
    Holding {
        target: Vector3<f64>,
        remaining_s: f64,
    },
    /// Climbing to the takeoff altitude.
    Climbing { target: Vector3<f64> },
    /// Descending to land.
    Descending { ne: Vector2<f64> },
    /// At the position for good (unlimited loiter).
    Staying { target: Vector3<f64> },
    /// Turning to a heading where the vehicle is.
    Turning { target: Vector3<f64>, yaw_rad: f64 },
}

/// What one item did this step.
enum Step {
    /// Keep flying this item.
    Stay(Guidance),
    /// Go on with the next item.
    Next,
    /// Continue at this item (a jump).
    JumpTo(usize),
    /// Hand over to RTL; the mission is complete.
    Handover,
}

/// Flies a mission: the current item, its phase, jump counters and the mission's speed.
#[derive(Clone, Debug, Default)]
pub struct Executor {
    mission: Mission,
    current: usize,
    phase: Phase,
    reached_current: bool,
    jumps_done: Vec<u32>,
    speed_mps: Option<f64>,
    yaw_rad: Option<f64>,
    progress: Progress,
    hold_at: Option<Vector3<f64>>,
    effects: Vec<Effect>,
}

impl Executor {
    /// An executor for `mission`, starting at item `current` (0 if out of range).
    pub fn new(mission: Mission, current: u16) -> Executor {
        let n = mission.len();
        let current = usize::from(current);
        Executor {
            current: if current < n { current } else { 0 },
            jumps_done: vec![0; n],
            progress: if n == 0 {
                Progress::NoMission
            } else {
                Progress::NotStarted
            },
            mission,
            ..Executor::default()
        }
    }

    /// The mission.
    pub fn mission(&self) -> &Mission {
        &self.mission
    }

    /// Index of the current item (0 with no mission).
    pub fn current(&self) -> u16 {
        self.current as u16
    }

    /// How far the mission has got.
    pub fn progress(&self) -> Progress {
        self.progress
    }

    /// The cruise speed the mission set, m/s (None: the default).
    pub fn speed_mps(&self) -> Option<f64> {
        self.speed_mps
    }

    /// Sets the cruise speed (a DO_CHANGE_SPEED command during the mission).
    pub fn set_speed(&mut self, speed_mps: Option<f64>) {
        self.speed_mps = speed_mps;
    }

    /// Makes item `seq` the current one; it starts afresh. A complete mission resumes there.
    pub fn set_current(&mut self, seq: u16) -> Result<(), String> {
        let seq = usize::from(seq);
        if self.mission.is_empty() {
            return Err("there is no mission".into());
        }
        if seq >= self.mission.len() {
            return Err(format!(
                "item {seq} does not exist (the mission has {})",
                self.mission.len()
            ));
        }
        self.current = seq;
        self.restart_item();
        if self.progress == Progress::Complete {
            self.progress = Progress::Started;
        }
        Ok(())
    }

    /// Forgets how often each jump has been taken.
    pub fn reset_jumps(&mut self) {
        self.jumps_done.iter_mut().for_each(|j| *j = 0);
    }

    /// Back to the first item, as if never flown (after landing at the end of a mission).
    pub fn rewind(&mut self) {
        if self.mission.is_empty() {
            return;
        }
        self.current = 0;
        self.restart_item();
        self.reset_jumps();
        self.speed_mps = None;
        self.progress = Progress::NotStarted;
    }

    /// Forgets where the current item had got, so that it is flown again from the vehicle's
    /// position (its hold time restarts); an item reached once is not reported again.
    pub fn resume(&mut self) {
        if !matches!(self.phase, Phase::Staying { .. }) {
            self.phase = Phase::Start;
        }
        self.hold_at = None;
    }

    fn restart_item(&mut self) {
        self.phase = Phase::Start;
        self.reached_current = false;
        self.hold_at = None;
    }

    /// The first navigation item from the current one on, looking through DO items and jumps.
    fn first_nav(&self) -> Option<&MissionItem> {
        let items = self.mission.items();
        let mut seq = self.current;
        for _ in 0..=items.len() {
            match items.get(seq)? {
                MissionItem::Jump { target, repeat } if *repeat != 0 => {
                    seq = usize::from(*target);
                }
                item if !item.is_nav() => seq += 1,
                item => return Some(item),
            }
        }
        None
    }

    /// True when the mission can be started on the ground: it has something left to fly. As
    /// PX4 (MIS_TKO_LAND_REQ = 0), a first item that is not a takeoff is preceded by a climb
    /// where the vehicle is, to the item's altitude but at least MIS_TAKEOFF_ALT.
    pub fn can_start_on_ground(&self) -> bool {
        !matches!(self.progress, Progress::NoMission | Progress::Complete)
            && self.first_nav().is_some()
    }

    /// True when the mission, from its current item on, starts with a takeoff item.
    pub fn starts_with_takeoff(&self) -> bool {
        matches!(self.first_nav(), Some(MissionItem::Takeoff { .. }))
    }

    /// Takes what the mission did since the last call.
    pub fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }

    /// Advances the mission by one step and says what the vehicle should do.
    pub fn update(&mut self, s: &Situation) -> Guidance {
        let yaw = *self.yaw_rad.get_or_insert(s.yaw_rad);
        if self.mission.is_empty() {
            let at = *self.hold_at.get_or_insert(s.pos_ned);
            return Guidance::Hold {
                pos_ned: at,
                yaw_rad: yaw,
            };
        }
        if self.progress == Progress::NotStarted {
            self.progress = Progress::Started;
        }
        for _ in 0..MAX_INSTANT_ITEMS {
            if self.progress == Progress::Complete {
                let at = *self.hold_at.get_or_insert(s.pos_ned);
                return Guidance::Hold {
                    pos_ned: at,
                    yaw_rad: self.yaw_rad.unwrap_or(yaw),
                };
            }
            match self.step_item(s) {
                Step::Stay(g) => {
                    self.hold_at = match g {
                        Guidance::Fly { pos_ned, .. }
                        | Guidance::Climb { pos_ned, .. }
                        | Guidance::Hold { pos_ned, .. } => Some(pos_ned),
                        Guidance::Land { .. } | Guidance::ReturnToLaunch => None,
                    };
                    return g;
                }
                Step::Next => self.advance(),
                Step::JumpTo(seq) => {
                    self.current = seq;
                    self.restart_item();
                }
                Step::Handover => {
                    self.progress = Progress::Complete;
                    return Guidance::ReturnToLaunch;
                }
            }
        }
        self.effects.push(Effect::Warn(
            "Mission stopped: it jumps around without flying anywhere".into(),
        ));
        self.progress = Progress::Complete;
        Guidance::Hold {
            pos_ned: s.pos_ned,
            yaw_rad: yaw,
        }
    }

    fn advance(&mut self) {
        if self.current + 1 >= self.mission.len() {
            self.progress = Progress::Complete;
            self.phase = Phase::Start;
        } else {
            self.current += 1;
            self.restart_item();
        }
    }

    fn reach(&mut self) {
        if !self.reached_current {
            self.reached_current = true;
            self.effects.push(Effect::Reached(self.current as u16));
        }
    }

    fn heading(&mut self, yaw: Option<f64>, s: &Situation) -> f64 {
        if let Some(y) = yaw {
            self.yaw_rad = Some(y);
        }
        self.yaw_rad.unwrap_or(s.yaw_rad)
    }

    fn cruise(&self, s: &Situation) -> f64 {
        self.speed_mps.unwrap_or(s.cruise_mps)
    }

    /// Flies to `at`, reaching it within `radius`; then holds `hold_s` (None: for good).
    fn go_and_hold(
        &mut self,
        s: &Situation,
        at: &ItemPosition,
        radius: f64,
        hold_s: Option<f64>,
        yaw: Option<f64>,
    ) -> Step {
        let yaw = self.heading(yaw, s);
        if self.phase == Phase::Start {
            let target = resolve(at, s);
            self.phase = if s.landed {
                // On the ground: climb where the vehicle is first (PX4's implicit takeoff).
                let at_least = s.frame.to_ned(&s.home).z - s.takeoff_alt_m;
                Phase::Climbing {
                    target: Vector3::new(s.pos_ned.x, s.pos_ned.y, target.z.min(at_least)),
                }
            } else {
                Phase::Going { target }
            };
        }
        if let Phase::Climbing { target } = self.phase {
            if s.landed || (s.pos_ned.z - target.z).abs() > ALT_ACCEPT_M {
                return Step::Stay(Guidance::Climb {
                    pos_ned: target,
                    yaw_rad: yaw,
                });
            }
            self.phase = Phase::Going {
                target: resolve(at, s),
            };
        }
        match self.phase {
            Phase::Going { target } => {
                if within(s.pos_ned, target, radius) {
                    self.reach();
                    self.phase = match hold_s {
                        Some(t) if t <= 0.0 => return Step::Next,
                        Some(t) => Phase::Holding {
                            target,
                            remaining_s: t,
                        },
                        None => Phase::Staying { target },
                    };
                    return Step::Stay(Guidance::Hold {
                        pos_ned: target,
                        yaw_rad: yaw,
                    });
                }
                Step::Stay(Guidance::Fly {
                    pos_ned: target,
                    yaw_rad: yaw,
                    speed_mps: self.cruise(s),
                })
            }
            Phase::Holding {
                target,
                remaining_s,
            } => {
                let left = remaining_s - s.dt_s;
                if left <= 0.0 {
                    return Step::Next;
                }
                self.phase = Phase::Holding {
                    target,
                    remaining_s: left,
                };
                Step::Stay(Guidance::Hold {
                    pos_ned: target,
                    yaw_rad: yaw,
                })
            }
            Phase::Staying { target } => Step::Stay(Guidance::Hold {
                pos_ned: target,
                yaw_rad: yaw,
            }),
            _ => Step::Next,
        }
    }

    fn step_item(&mut self, s: &Situation) -> Step {
        let item = self.mission.items()[self.current];
        match item {
            MissionItem::Waypoint {
                at,
                hold_s,
                accept_radius_m,
                yaw_rad,
            } => {
                let r = accept_radius_m.unwrap_or(s.nav_acc_rad_m);
                self.go_and_hold(s, &at, r, Some(hold_s), yaw_rad)
            }
            MissionItem::LoiterTime { at, time_s } => {
                self.go_and_hold(s, &at, s.nav_acc_rad_m, Some(time_s), None)
            }
            MissionItem::LoiterUnlimited { at, yaw_rad } => {
                self.go_and_hold(s, &at, s.nav_acc_rad_m, None, yaw_rad)
            }
            MissionItem::Takeoff { at, yaw_rad } => {
                let yaw = self.heading(yaw_rad, s);
                if self.phase == Phase::Start {
                    let target = takeoff_target(&at, s);
                    if !s.landed && s.pos_ned.z <= target.z + ALT_ACCEPT_M {
                        // Already that high: nothing to climb.
                        self.reach();
                        return Step::Next;
                    }
                    self.phase = Phase::Climbing { target };
                }
                let Phase::Climbing { target } = self.phase else {
                    return Step::Next;
                };
                if !s.landed && (s.pos_ned.z - target.z).abs() <= ALT_ACCEPT_M {
                    self.reach();
                    return Step::Next;
                }
                Step::Stay(Guidance::Climb {
                    pos_ned: target,
                    yaw_rad: yaw,
                })
            }
            MissionItem::Land { at, yaw_rad } => {
                let yaw = self.heading(yaw_rad, s);
                if self.phase == Phase::Start {
                    self.phase = if at.has_horizontal() && !s.landed {
                        let mut target = resolve(&at, s);
                        target.z = s.pos_ned.z;
                        Phase::Going { target }
                    } else {
                        Phase::Descending { ne: s.pos_ned.xy() }
                    };
                }
                match self.phase {
                    Phase::Going { target } => {
                        if (s.pos_ned.xy() - target.xy()).norm() <= s.nav_acc_rad_m {
                            self.phase = Phase::Descending { ne: target.xy() };
                        }
                        Step::Stay(Guidance::Fly {
                            pos_ned: target,
                            yaw_rad: yaw,
                            speed_mps: self.cruise(s),
                        })
                    }
                    Phase::Descending { ne } => {
                        if s.landed {
                            self.reach();
                            return Step::Next;
                        }
                        Step::Stay(Guidance::Land {
                            ne_m: ne,
                            yaw_rad: yaw,
                        })
                    }
                    _ => Step::Next,
                }
            }
            MissionItem::ReturnToLaunch => {
                self.reach();
                Step::Handover
            }
            MissionItem::Delay { time_s } => {
                let yaw = self.heading(None, s);
                let (target, remaining) = match self.phase {
                    Phase::Holding {
                        target,
                        remaining_s,
                    } => (target, remaining_s - s.dt_s),
                    _ => (self.hold_at.unwrap_or(s.pos_ned), time_s),
                };
                if remaining <= 0.0 {
                    self.reach();
                    return Step::Next;
                }
                self.phase = Phase::Holding {
                    target,
                    remaining_s: remaining,
                };
                Step::Stay(Guidance::Hold {
                    pos_ned: target,
                    yaw_rad: yaw,
                })
            }
            MissionItem::ChangeSpeed(change) => {
                match change {
                    SpeedChange::To(v) => self.speed_mps = Some(v),
                    SpeedChange::Default => self.speed_mps = None,
                    SpeedChange::Keep => {}
                }
                self.reach();
                Step::Next
            }
            MissionItem::SetPlates { ep1_m, ep2_m, mode } => {
                self.effects.push(Effect::SetPlates { ep1_m, ep2_m, mode });
                self.reach();
                Step::Next
            }
            MissionItem::SetRoi(at) => {
                self.effects.push(Effect::Roi(at.map(|at| resolve(&at, s))));
                self.reach();
                Step::Next
            }
            MissionItem::LandStart => {
                self.reach();
                Step::Next
            }
            MissionItem::ConditionYaw(change) => {
                let (target, yaw) = match self.phase {
                    Phase::Turning { target, yaw_rad } => (target, yaw_rad),
                    _ => {
                        let from = self.yaw_rad.unwrap_or(s.yaw_rad);
                        let yaw = wrap_pi(match change {
                            YawChange::To(y) => y,
                            YawChange::By(d) => from + d,
                        });
                        (self.hold_at.unwrap_or(s.pos_ned), yaw)
                    }
                };
                self.yaw_rad = Some(yaw);
                if wrap_pi(s.yaw_rad - yaw).abs() <= s.yaw_err_rad {
                    self.reach();
                    return Step::Next;
                }
                self.phase = Phase::Turning {
                    target,
                    yaw_rad: yaw,
                };
                Step::Stay(Guidance::Hold {
                    pos_ned: target,
                    yaw_rad: yaw,
                })
            }
            MissionItem::Jump { target, repeat } => {
                let done = &mut self.jumps_done[self.current];
                if repeat < 0 || i64::from(*done) < i64::from(repeat) {
                    *done = done.saturating_add(1);
                    Step::JumpTo(usize::from(target))
                } else {
                    Step::Next
                }
            }
        }
    }
}

/// True when `pos` is within `radius` of `target` horizontally and within the vertical
/// acceptance.
fn within(pos: Vector3<f64>, target: Vector3<f64>, radius: f64) -> bool {
    (pos.xy() - target.xy()).norm() <= radius && (pos.z - target.z).abs() <= ALT_ACCEPT_M
}

/// The NED point an item names; what it leaves open is where the vehicle is.
pub fn resolve(at: &ItemPosition, s: &Situation) -> Vector3<f64> {
    match *at {
        ItemPosition::Global {
            lat_lon_deg,
            alt_m,
            alt_ref,
        } => {
            let here = s.frame.to_geo(&s.pos_ned);
            let (lat, lon) = lat_lon_deg.unwrap_or((here.lat_deg, here.lon_deg));
            let alt_amsl = match (alt_m, alt_ref) {
                (Some(a), AltRef::Amsl) => a,
                (Some(a), AltRef::Home) => s.home.alt_amsl_m + a,
                (None, _) => here.alt_amsl_m,
            };
            s.frame.to_ned(&GeoPoint {
                lat_deg: lat,
                lon_deg: lon,
                alt_amsl_m: alt_amsl,
            })
        }
        ItemPosition::Local {
            north_m,
            east_m,
            down_m,
        } => Vector3::new(north_m, east_m, down_m.unwrap_or(s.pos_ned.z)),
    }
}

/// A takeoff climbs where the vehicle is, to the item's altitude, or MIS_TAKEOFF_ALT above
/// home when the item gives none (or one at or below home).
fn takeoff_target(at: &ItemPosition, s: &Situation) -> Vector3<f64> {
    let home_down = s.frame.to_ned(&s.home).z;
    let default = home_down - s.takeoff_alt_m;
    let down = match *at {
        ItemPosition::Global {
            alt_m: Some(a),
            alt_ref,
            ..
        } => {
            let amsl = match alt_ref {
                AltRef::Amsl => a,
                AltRef::Home => s.home.alt_amsl_m + a,
            };
            s.frame.origin.alt_amsl_m - amsl
        }
        ItemPosition::Local {
            down_m: Some(d), ..
        } => d,
        _ => default,
    };
    let down = if down < home_down { down } else { default };
    Vector3::new(s.pos_ned.x, s.pos_ned.y, down)
}

#[cfg(test)]
mod tests;
