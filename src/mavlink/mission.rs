//! The mission microservice for the mission, fence and rally plans: upload, download, clear,
//! set-current, MISSION_CURRENT and MISSION_ITEM_REACHED; and the conversion between mission
//! items and the vehicle's domain types.
//!
//! Sans-IO and on simulation time. An upload is bound to one partner (system and component):
//! the vehicle asks that partner for each item in turn with MISSION_REQUEST_INT (addressed to
//! the partner, which MAVProxy requires), asks again after [`RETRY_S`] of silence and gives up
//! after [`MAX_RETRIES`] with MAV_MISSION_OPERATION_CANCELLED. The partner lives on the wall
//! clock, so when the autopilot is told the wall time a retry also waits [`RETRY_S`] of wall
//! time ([`Autopilot::time_since`]): at a speed-up of 100, half a second of simulation is
//! 5 ms, far less than a client may take to answer. Others trying to upload or clear
//! meanwhile get MAV_MISSION_DENIED. Items are checked as they arrive and the finished plan as
//! a whole; any error ends the upload with the MISSION_ACK code that names the problem, and the
//! stored plan stays as it was: items are staged and swapped in only on success. Plans are
//! stored exactly as uploaded, so a download returns the upload bit for bit. Downloads need no
//! state and are served to anyone. PX4 conventions: the first item is seq 0 (no home item),
//! an item received twice is ignored, an item from the future ends the upload with
//! MAV_MISSION_INVALID_SEQUENCE. Unlike PX4, the deprecated float protocol (a non-INT
//! MISSION_REQUEST or MISSION_ITEM) is answered MAV_MISSION_UNSUPPORTED.

use super::command::{Context, Request};
use super::dialect::*;
use super::telemetry::{self, MissionSummary};
use super::{Dest, LinkId};
use crate::control::PlateMode;
use crate::missions::{PlanItem, PlanSet};
use crate::vehicle::fence::{FenceZone, ZoneShape};
use crate::vehicle::mission::{
    AltRef, ItemPosition, MAX_ITEMS, Mission, MissionError, MissionItem, RallyPoint, SpeedChange,
};
use crate::vehicle::{
    AutoMode, Autopilot, Command, FlightMode, MissionState as DomainState, Moment, Outcome,
    Severity,
};

/// Silence from the uploading partner after which the item is requested again, s: of
/// simulation time, and of wall time too when the wall time is known.
pub const RETRY_S: f64 = 0.5;
/// Requests sent again before an upload is given up (5 s of silence in all, as PX4).
pub const MAX_RETRIES: u32 = 10;

/// The three plan types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Mission = 0,
    Fence = 1,
    Rally = 2,
}

impl Kind {
    fn from_wire(t: MavMissionType) -> Option<Kind> {
        match t {
            MavMissionType::MAV_MISSION_TYPE_MISSION => Some(Kind::Mission),
            MavMissionType::MAV_MISSION_TYPE_FENCE => Some(Kind::Fence),
            MavMissionType::MAV_MISSION_TYPE_RALLY => Some(Kind::Rally),
            _ => None,
        }
    }

    fn from_raw(t: u8) -> Option<Kind> {
        match t {
            0 => Some(Kind::Mission),
            1 => Some(Kind::Fence),
            2 => Some(Kind::Rally),
            _ => None,
        }
    }

    fn wire(self) -> MavMissionType {
        match self {
            Kind::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
            Kind::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
            Kind::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Kind::Mission => "mission",
            Kind::Fence => "fence",
            Kind::Rally => "rally",
        }
    }
}

/// Why an item (or a plan) cannot be stored: the MISSION_ACK code and a reason for the user.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{reason}")]
pub struct ItemError {
    /// The MISSION_ACK result that names the problem.
    pub code: MavMissionResult,
    /// What is wrong, for a STATUSTEXT or an error message.
    pub reason: String,
}

fn item_err(code: MavMissionResult, reason: impl Into<String>) -> ItemError {
    ItemError {
        code,
        reason: reason.into(),
    }
}

/// Why plans given at start (`--mission`) cannot be stored.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{plan} item {seq}: {error}")]
pub struct PlanError {
    /// Which plan.
    pub plan: &'static str,
    /// The item's index (the plan's length when the plan as a whole is wrong).
    pub seq: usize,
    /// What is wrong.
    pub error: ItemError,
}

// ----- Item ↔ domain -----

const GLOBAL_FRAMES: [u8; 4] = [0, 3, 5, 6];
const POSITION_FRAMES: [u8; 5] = [0, 1, 3, 5, 6];
const ANY_FRAMES: [u8; 6] = [0, 1, 2, 3, 5, 6];

/// An optional parameter: NaN is unset, other non-finite values are refused with `code`.
fn opt_param(v: f32, code: MavMissionResult, what: &str) -> Result<Option<f64>, ItemError> {
    if v.is_nan() {
        Ok(None)
    } else if v.is_finite() {
        Ok(Some(f64::from(v)))
    } else {
        Err(item_err(code, format!("{what} is not a number")))
    }
}

fn yaw_param(v: f32) -> Result<Option<f64>, ItemError> {
    Ok(
        opt_param(v, MavMissionResult::MAV_MISSION_INVALID_PARAM4, "yaw")?
            .map(|deg| crate::control::wrap_pi(deg.to_radians())),
    )
}

fn time_param(v: f32, what: &str) -> Result<f64, ItemError> {
    match opt_param(v, MavMissionResult::MAV_MISSION_INVALID_PARAM1, what)? {
        None => Ok(0.0),
        Some(t) if t >= 0.0 => Ok(t),
        Some(t) => Err(item_err(
            MavMissionResult::MAV_MISSION_INVALID_PARAM1,
            format!("{what} {t} is negative"),
        )),
    }
}

fn check_frame(it: &PlanItem, allowed: &[u8]) -> Result<(), ItemError> {
    if allowed.contains(&it.frame) {
        Ok(())
    } else {
        Err(item_err(
            MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
            format!(
                "frame {} is not supported for command {}",
                it.frame, it.command
            ),
        ))
    }
}

/// Latitude and longitude of a global item (`None` when both are 0 or unset).
fn lat_lon(it: &PlanItem, zero_is_unset: bool) -> Result<Option<(f64, f64)>, ItemError> {
    let unset = it.x == i32::MAX || it.y == i32::MAX || (zero_is_unset && it.x == 0 && it.y == 0);
    if unset {
        return Ok(None);
    }
    let (lat, lon) = (f64::from(it.x) * 1e-7, f64::from(it.y) * 1e-7);
    if lat.abs() > 90.0 {
        return Err(item_err(
            MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            format!("latitude {lat} is outside ±90°"),
        ));
    }
    if lon.abs() > 180.0 {
        return Err(item_err(
            MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y,
            format!("longitude {lon} is outside ±180°"),
        ));
    }
    Ok(Some((lat, lon)))
}

/// Where a positional item is. Latitude and longitude 0/0 mean "here" (as for takeoff and
/// land items in WPL files); a NaN altitude means "keep the altitude".
fn position(it: &PlanItem) -> Result<ItemPosition, ItemError> {
    check_frame(it, &POSITION_FRAMES)?;
    let alt = opt_param(
        it.z,
        MavMissionResult::MAV_MISSION_INVALID_PARAM7,
        "altitude",
    )?;
    Ok(match it.frame {
        1 => ItemPosition::Local {
            north_m: f64::from(it.x) * 1e-4,
            east_m: f64::from(it.y) * 1e-4,
            down_m: alt,
        },
        f => ItemPosition::Global {
            lat_lon_deg: lat_lon(it, true)?,
            alt_m: alt,
            alt_ref: if f == 3 || f == 6 {
                AltRef::Home
            } else {
                AltRef::Amsl
            },
        },
    })
}

/// The domain mission item of `it`, or why it cannot be one.
pub fn mission_item(it: &PlanItem) -> Result<MissionItem, ItemError> {
    use MavCmd::*;
    use MavMissionResult::*;
    let cmd = mav_cmd(it.command).ok_or_else(|| {
        item_err(
            MAV_MISSION_UNSUPPORTED,
            format!("command {} is unknown", it.command),
        )
    })?;
    let p = it.params;
    Ok(match cmd {
        MAV_CMD_NAV_WAYPOINT => MissionItem::Waypoint {
            at: position(it)?,
            hold_s: time_param(p[0], "hold time")?,
            accept_radius_m: opt_param(p[1], MAV_MISSION_INVALID_PARAM2, "acceptance radius")?
                .filter(|r| *r > 0.0),
            yaw_rad: yaw_param(p[3])?,
        },
        MAV_CMD_NAV_TAKEOFF => MissionItem::Takeoff {
            at: position(it)?,
            yaw_rad: yaw_param(p[3])?,
        },
        MAV_CMD_NAV_LAND => MissionItem::Land {
            at: position(it)?,
            yaw_rad: yaw_param(p[3])?,
        },
        MAV_CMD_NAV_RETURN_TO_LAUNCH => {
            check_frame(it, &ANY_FRAMES)?;
            MissionItem::ReturnToLaunch
        }
        MAV_CMD_NAV_LOITER_TIME => MissionItem::LoiterTime {
            at: position(it)?,
            time_s: time_param(p[0], "loiter time")?,
        },
        MAV_CMD_NAV_LOITER_UNLIM => MissionItem::LoiterUnlimited {
            at: position(it)?,
            yaw_rad: yaw_param(p[3])?,
        },
        MAV_CMD_DO_CHANGE_SPEED => {
            check_frame(it, &ANY_FRAMES)?;
            let v = p[1];
            MissionItem::ChangeSpeed(if v.is_finite() && v > 0.0 {
                SpeedChange::To(f64::from(v))
            } else if v == -2.0 {
                SpeedChange::Default
            } else if v == -1.0 || v.is_nan() || v == 0.0 {
                SpeedChange::Keep
            } else {
                return Err(item_err(
                    MAV_MISSION_INVALID_PARAM2,
                    format!("speed {v} is not valid"),
                ));
            })
        }
        MAV_CMD_DO_JUMP => {
            check_frame(it, &ANY_FRAMES)?;
            let (target, repeat) = (p[0], p[1]);
            if !(target.is_finite() && target >= 0.0 && target.fract() == 0.0 && target <= 65535.0)
            {
                return Err(item_err(
                    MAV_MISSION_INVALID_PARAM1,
                    format!("jump target {target} is not an item number"),
                ));
            }
            if !(repeat.is_finite() && repeat.fract() == 0.0 && repeat.abs() <= 1e9) {
                return Err(item_err(
                    MAV_MISSION_INVALID_PARAM2,
                    format!("repeat count {repeat} is not a whole number"),
                ));
            }
            MissionItem::Jump {
                target: target as u16,
                repeat: repeat as i32,
            }
        }
        MAV_CMD_NAV_DELAY => {
            check_frame(it, &ANY_FRAMES)?;
            if !(p[0].is_finite() && p[0] >= 0.0) {
                return Err(item_err(
                    MAV_MISSION_INVALID_PARAM1,
                    "only a delay in seconds (param1 >= 0) is supported",
                ));
            }
            MissionItem::Delay {
                time_s: f64::from(p[0]),
            }
        }
        MAV_CMD_DO_SET_PLATES => {
            check_frame(it, &ANY_FRAMES)?;
            let plate = |v: f32, code, name: &str| -> Result<Option<f64>, ItemError> {
                match opt_param(v, code, name)? {
                    Some(x) if x.abs() > 10.0 => {
                        Err(item_err(code, format!("{name} {x} m is out of reach")))
                    }
                    other => Ok(other),
                }
            };
            let mode = match p[2] {
                m if m.is_nan() => None,
                0.0 => Some(PlateMode::Manual),
                1.0 => Some(PlateMode::Assist),
                2.0 => Some(PlateMode::Locked),
                m => {
                    return Err(item_err(
                        MAV_MISSION_INVALID_PARAM3,
                        format!("{m} is not a plate mode"),
                    ));
                }
            };
            MissionItem::SetPlates {
                ep1_m: plate(p[0], MAV_MISSION_INVALID_PARAM1, "EP1")?,
                ep2_m: plate(p[1], MAV_MISSION_INVALID_PARAM2, "EP2")?,
                mode,
            }
        }
        other => {
            return Err(item_err(
                MAV_MISSION_UNSUPPORTED,
                format!("{other:?} is not supported in a mission"),
            ));
        }
    })
}

/// The dialect's name for command id `command`, if it has one.
fn mav_cmd(command: u16) -> Option<MavCmd> {
    use super::dialect::num_traits::FromPrimitive;
    MavCmd::from_u16(command)
}

/// A fence item, checked on its own.
enum FenceItem {
    Vertex {
        inclusion: bool,
        count: u16,
        at: (f64, f64),
    },
    Circle {
        inclusion: bool,
        radius_m: f64,
        at: (f64, f64),
    },
    ReturnPoint,
}

fn fence_item(it: &PlanItem) -> Result<FenceItem, ItemError> {
    use MavCmd::*;
    use MavMissionResult::*;
    let cmd = mav_cmd(it.command).ok_or_else(|| {
        item_err(
            MAV_MISSION_UNSUPPORTED,
            format!("command {} is unknown", it.command),
        )
    })?;
    let located = |it: &PlanItem| -> Result<(f64, f64), ItemError> {
        check_frame(it, &GLOBAL_FRAMES)?;
        lat_lon(it, false)?.ok_or_else(|| item_err(MAV_MISSION_INVALID_PARAM5_X, "no position"))
    };
    let p1 = it.params[0];
    Ok(match cmd {
        MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION | MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
            if !(p1.is_finite() && p1 >= 3.0 && p1.fract() == 0.0 && p1 <= f32::from(u16::MAX)) {
                return Err(item_err(
                    MAV_MISSION_INVALID_PARAM1,
                    format!("vertex count {p1} must be a whole number of at least 3"),
                ));
            }
            FenceItem::Vertex {
                inclusion: cmd == MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                count: p1 as u16,
                at: located(it)?,
            }
        }
        MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION | MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION => {
            if !(p1.is_finite() && p1 > 0.0) {
                return Err(item_err(
                    MAV_MISSION_INVALID_PARAM1,
                    format!("radius {p1} must be positive"),
                ));
            }
            FenceItem::Circle {
                inclusion: cmd == MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
                radius_m: f64::from(p1),
                at: located(it)?,
            }
        }
        MAV_CMD_NAV_FENCE_RETURN_POINT => {
            located(it)?;
            FenceItem::ReturnPoint
        }
        other => {
            return Err(item_err(
                MAV_MISSION_UNSUPPORTED,
                format!("{other:?} is not a geofence item"),
            ));
        }
    })
}

fn rally_point(it: &PlanItem) -> Result<RallyPoint, ItemError> {
    if it.command != MavCmd::MAV_CMD_NAV_RALLY_POINT as u16 {
        return Err(item_err(
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
            format!("command {} is not a rally point", it.command),
        ));
    }
    check_frame(it, &GLOBAL_FRAMES)?;
    let (lat, lon) = lat_lon(it, false)?.ok_or_else(|| {
        item_err(
            MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            "no position",
        )
    })?;
    let alt = opt_param(
        it.z,
        MavMissionResult::MAV_MISSION_INVALID_PARAM7,
        "altitude",
    )?
    .unwrap_or(0.0);
    Ok(RallyPoint {
        lat_deg: lat,
        lon_deg: lon,
        alt_m: alt,
        alt_ref: if it.frame == 3 || it.frame == 6 {
            AltRef::Home
        } else {
            AltRef::Amsl
        },
    })
}

/// Checks one item of a plan of type `kind` as it arrives.
fn check_item(kind: Kind, it: &PlanItem) -> Result<(), ItemError> {
    match kind {
        Kind::Mission => mission_item(it).map(|_| ()),
        Kind::Fence => fence_item(it).map(|_| ()),
        Kind::Rally => rally_point(it).map(|_| ()),
    }
}

/// The fence zones of a fence plan: consecutive vertices of one polygon, and circles.
fn fence_zones(items: &[PlanItem]) -> Result<Vec<FenceZone>, (usize, ItemError)> {
    let mut zones = Vec::new();
    let mut i = 0;
    while i < items.len() {
        match fence_item(&items[i]).map_err(|e| (i, e))? {
            FenceItem::Vertex {
                inclusion, count, ..
            } => {
                let n = usize::from(count);
                let mut vertices = Vec::with_capacity(n);
                for k in 0..n {
                    let seq = i + k;
                    let bad = || {
                        (
                            seq,
                            item_err(
                                MavMissionResult::MAV_MISSION_INVALID_PARAM1,
                                format!("polygon at item {i} has {n} vertices but ends early"),
                            ),
                        )
                    };
                    let it = items.get(seq).ok_or_else(bad)?;
                    match fence_item(it).map_err(|e| (seq, e))? {
                        FenceItem::Vertex {
                            inclusion: inc,
                            count: c,
                            at,
                        } if inc == inclusion && c == count => vertices.push(at),
                        _ => return Err(bad()),
                    }
                }
                zones.push(FenceZone {
                    shape: ZoneShape::Polygon {
                        vertices_deg: vertices,
                    },
                    inclusion,
                });
                i += n;
            }
            FenceItem::Circle {
                inclusion,
                radius_m,
                at,
            } => {
                zones.push(FenceZone {
                    shape: ZoneShape::Circle {
                        center_deg: at,
                        radius_m,
                    },
                    inclusion,
                });
                i += 1;
            }
            FenceItem::ReturnPoint => i += 1,
        }
    }
    Ok(zones)
}

/// A plan's opaque id: a hash of its items (never 0 for a stored plan; 0 = none).
fn plan_id(kind: Kind, items: &[PlanItem]) -> u32 {
    if items.is_empty() {
        return 0;
    }
    // FNV-1a, 32 bit.
    let mut h: u32 = 0x811c_9dc5;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h ^= u32::from(*b);
            h = h.wrapping_mul(0x0100_0193);
        }
    };
    eat(&[kind as u8]);
    for it in items {
        eat(&it.command.to_le_bytes());
        eat(&[it.frame, it.current, it.autocontinue]);
        for p in it.params {
            eat(&p.to_bits().to_le_bytes());
        }
        eat(&it.x.to_le_bytes());
        eat(&it.y.to_le_bytes());
        eat(&it.z.to_bits().to_le_bytes());
    }
    h.max(1)
}

fn plan_item(m: &MISSION_ITEM_INT_DATA) -> PlanItem {
    PlanItem {
        command: m.command as u16,
        frame: m.frame as u8,
        params: [m.param1, m.param2, m.param3, m.param4],
        x: m.x,
        y: m.y,
        z: m.z,
        current: m.current,
        autocontinue: m.autocontinue,
    }
}

/// The MISSION_ITEM_INT carrying stored item `it` as item `seq` of a `kind` plan, to `to`.
/// None only if the stored command or frame cannot be named (never for a checked item).
fn item_message(it: &PlanItem, seq: u16, kind: Kind, to: (u8, u8)) -> Option<MavMessage> {
    use super::dialect::num_traits::FromPrimitive;
    Some(MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
        param1: it.params[0],
        param2: it.params[1],
        param3: it.params[2],
        param4: it.params[3],
        x: it.x,
        y: it.y,
        z: it.z,
        seq,
        command: MavCmd::from_u16(it.command)?,
        target_system: to.0,
        target_component: to.1,
        frame: MavFrame::from_u8(it.frame)?,
        current: it.current,
        autocontinue: it.autocontinue,
        mission_type: kind.wire(),
    }))
}

// ----- The protocol -----

/// A stored plan and its id.
#[derive(Clone, Debug, Default)]
struct Stored {
    items: Vec<PlanItem>,
    id: u32,
}

/// An upload in progress.
#[derive(Clone, Debug)]
struct Upload {
    partner: (u8, u8),
    link: LinkId,
    kind: Kind,
    count: u16,
    staged: Vec<PlanItem>,
    last_request: Moment,
    retries: u32,
}

/// The upload that finished last (to answer a repeat of its last item whose ACK was lost).
#[derive(Clone, Copy, Debug)]
struct Finished {
    partner: (u8, u8),
    kind: Kind,
    count: u16,
    id: u32,
}

/// An item as it arrived: decoded, or known only by its sequence and why it did not decode.
struct Incoming {
    seq: u16,
    kind: Option<Kind>,
    item: Result<PlanItem, ItemError>,
}

/// Stored plans and the upload in progress.
#[derive(Default)]
pub struct Service {
    plans: [Stored; 3],
    upload: Option<Upload>,
    finished: Option<Finished>,
    outbox: Vec<(Dest, MavMessage)>,
    announced: Option<(u16, u16, MissionState)>,
}

/// The answer to a mission message whose mission_type is no MAV_MISSION_TYPE: unsupported
/// (reported as a mission-type answer, since the wire type cannot carry the value sent).
pub(crate) fn unsupported_type_ack(to: (u8, u8)) -> MavMessage {
    ack(
        to,
        MavMissionResult::MAV_MISSION_UNSUPPORTED,
        MavMissionType::MAV_MISSION_TYPE_MISSION,
        0,
    )
}

fn ack(to: (u8, u8), result: MavMissionResult, t: MavMissionType, id: u32) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: to.0,
        target_component: to.1,
        mavtype: result,
        mission_type: t,
        opaque_id: id,
    })
}

fn request(to: (u8, u8), seq: u16, kind: Kind) -> MavMessage {
    MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
        seq,
        target_system: to.0,
        target_component: to.1,
        mission_type: kind.wire(),
    })
}

/// MISSION_STATE of the vehicle's mission state.
fn wire_state(s: DomainState) -> MissionState {
    match s {
        DomainState::NoMission => MissionState::MISSION_STATE_NO_MISSION,
        DomainState::NotStarted => MissionState::MISSION_STATE_NOT_STARTED,
        DomainState::Active => MissionState::MISSION_STATE_ACTIVE,
        DomainState::Paused => MissionState::MISSION_STATE_PAUSED,
        DomainState::Complete => MissionState::MISSION_STATE_COMPLETE,
    }
}

impl Service {
    /// What MISSION_CURRENT reports.
    pub fn summary(&self, ap: &Autopilot) -> MissionSummary {
        MissionSummary {
            current: ap.mission().current(),
            total: self.plans[0].items.len() as u16,
            state: wire_state(ap.mission_state()),
            mission_id: self.plans[0].id,
            fence_id: self.plans[1].id,
            rally_id: self.plans[2].id,
            unix_start_us: 0,
        }
    }

    /// Takes the messages queued for sending, with where they go.
    pub fn take_outbox(&mut self) -> Vec<(Dest, MavMessage)> {
        std::mem::take(&mut self.outbox)
    }

    fn reply(&mut self, link: LinkId, msg: MavMessage) {
        self.outbox.push((Dest::Link(link), msg));
    }

    /// Stores plans given at start (`--mission`), checked exactly as an upload would be.
    pub fn load_plans(&mut self, ap: &mut Autopilot, plans: &PlanSet) -> Result<(), PlanError> {
        for (kind, items) in [
            (Kind::Mission, &plans.mission),
            (Kind::Fence, &plans.fence),
            (Kind::Rally, &plans.rally),
        ] {
            if items.len() > MAX_ITEMS {
                return Err(PlanError {
                    plan: kind.name(),
                    seq: MAX_ITEMS,
                    error: item_err(
                        MavMissionResult::MAV_MISSION_NO_SPACE,
                        format!("{} items, at most {MAX_ITEMS} fit", items.len()),
                    ),
                });
            }
            for (seq, it) in items.iter().enumerate() {
                check_item(kind, it).map_err(|error| PlanError {
                    plan: kind.name(),
                    seq,
                    error,
                })?;
            }
        }
        // All checked: install each (a plan-level error still leaves nothing half-done per plan).
        for (kind, items) in [
            (Kind::Mission, &plans.mission),
            (Kind::Fence, &plans.fence),
            (Kind::Rally, &plans.rally),
        ] {
            self.install(ap, kind, items.clone())
                .map_err(|(seq, error)| PlanError {
                    plan: kind.name(),
                    seq,
                    error,
                })?;
        }
        Ok(())
    }

    /// Turns a complete, item-checked plan into the vehicle's and stores it; returns its id.
    fn install(
        &mut self,
        ap: &mut Autopilot,
        kind: Kind,
        items: Vec<PlanItem>,
    ) -> Result<u32, (usize, ItemError)> {
        match kind {
            Kind::Mission => {
                let domain = items
                    .iter()
                    .enumerate()
                    .map(|(i, it)| mission_item(it).map_err(|e| (i, e)))
                    .collect::<Result<Vec<_>, _>>()?;
                let mission = Mission::new(domain).map_err(|e| match e {
                    MissionError::TooMany(n) => (
                        n,
                        item_err(MavMissionResult::MAV_MISSION_NO_SPACE, e.to_string()),
                    ),
                    MissionError::JumpTarget { seq, .. } => (
                        seq,
                        item_err(MavMissionResult::MAV_MISSION_INVALID_PARAM1, e.to_string()),
                    ),
                })?;
                let current = items.iter().position(|it| it.current == 1).unwrap_or(0);
                ap.set_mission(mission, current as u16);
            }
            Kind::Fence => {
                let zones = fence_zones(&items)?;
                ap.set_fence(&zones);
            }
            Kind::Rally => {
                let points = items
                    .iter()
                    .enumerate()
                    .map(|(i, it)| rally_point(it).map_err(|e| (i, e)))
                    .collect::<Result<Vec<_>, _>>()?;
                ap.set_rally(points);
            }
        }
        let id = plan_id(kind, &items);
        self.plans[kind as usize] = Stored { items, id };
        Ok(id)
    }

    /// Handles a mission-protocol message from `from` on `link`; false when `msg` is not one.
    pub fn handle(
        &mut self,
        ap: &mut Autopilot,
        msg: &MavMessage,
        from: (u8, u8),
        link: LinkId,
    ) -> bool {
        match msg {
            MavMessage::MISSION_COUNT(c) => self.on_count(ap, c, from, link),
            MavMessage::MISSION_ITEM_INT(m) => {
                let incoming = Incoming {
                    seq: m.seq,
                    kind: Kind::from_wire(m.mission_type),
                    item: Ok(plan_item(m)),
                };
                self.on_item(ap, incoming, from, link);
            }
            MavMessage::MISSION_ITEM(m) => {
                // Only MISSION_ITEM_INT is ever requested.
                let incoming = Incoming {
                    seq: m.seq,
                    kind: Kind::from_wire(m.mission_type),
                    item: Err(item_err(
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                        "MISSION_ITEM is not supported: send MISSION_ITEM_INT",
                    )),
                };
                self.on_item(ap, incoming, from, link);
            }
            MavMessage::MISSION_REQUEST_INT(r) => self.on_request(r, from, link),
            MavMessage::MISSION_REQUEST(r) => {
                // PX4: the float protocol is not served.
                self.reply(
                    link,
                    ack(
                        from,
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                        r.mission_type,
                        0,
                    ),
                );
            }
            MavMessage::MISSION_REQUEST_LIST(r) => {
                let reply = match Kind::from_wire(r.mission_type) {
                    Some(k) => MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                        count: self.plans[k as usize].items.len() as u16,
                        target_system: from.0,
                        target_component: from.1,
                        mission_type: r.mission_type,
                        opaque_id: self.plans[k as usize].id,
                    }),
                    None => ack(from, MavMissionResult::MAV_MISSION_ERROR, r.mission_type, 0),
                };
                self.reply(link, reply);
            }
            MavMessage::MISSION_CLEAR_ALL(c) => self.on_clear(ap, c, from, link),
            MavMessage::MISSION_SET_CURRENT(s) => {
                let outcome = ap.command(Command::SetMissionCurrent {
                    seq: s.seq,
                    reset_jumps: false,
                });
                // Success is told by MISSION_CURRENT to everyone; failure by the autopilot's
                // STATUSTEXT.
                if outcome == Outcome::Accepted {
                    let summary = self.summary(ap);
                    if let Some(m) = telemetry::message(42, ap, &summary) {
                        self.outbox.push((Dest::All, m));
                    }
                    self.announced = Some((summary.current, summary.total, summary.state));
                }
            }
            MavMessage::MISSION_ACK(_) => {
                // The partner ending its own upload (a cancellation or an error on its side).
                if self.upload.as_ref().is_some_and(|u| u.partner == from) {
                    self.upload = None;
                    ap.notify(Severity::Warning, "Mission upload cancelled by the sender");
                }
            }
            _ => return false,
        }
        true
    }

    /// A MISSION_ITEM_INT that did not decode (unknown command id, frame or mission type).
    #[allow(clippy::too_many_arguments)]
    pub fn undecodable_item(
        &mut self,
        ap: &mut Autopilot,
        seq: u16,
        command: u16,
        frame: u8,
        mission_type: u8,
        known_command: bool,
        from: (u8, u8),
        link: LinkId,
    ) {
        let error = if known_command {
            item_err(
                MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                format!("frame {frame} is not supported"),
            )
        } else {
            item_err(
                MavMissionResult::MAV_MISSION_UNSUPPORTED,
                format!("command {command} is not supported"),
            )
        };
        let incoming = Incoming {
            seq,
            kind: Kind::from_raw(mission_type),
            item: Err(error),
        };
        self.on_item(ap, incoming, from, link);
    }

    fn busy_with_other(&self, from: (u8, u8)) -> bool {
        self.upload.as_ref().is_some_and(|u| u.partner != from)
    }

    fn on_count(
        &mut self,
        ap: &mut Autopilot,
        c: &MISSION_COUNT_DATA,
        from: (u8, u8),
        link: LinkId,
    ) {
        let t = c.mission_type;
        let Some(kind) = Kind::from_wire(t) else {
            self.reply(link, ack(from, MavMissionResult::MAV_MISSION_ERROR, t, 0));
            return;
        };
        if self.busy_with_other(from) {
            self.reply(link, ack(from, MavMissionResult::MAV_MISSION_DENIED, t, 0));
            return;
        }
        // The same partner starting again (e.g. its first request was lost): start over.
        self.upload = None;
        self.finished = None;
        if usize::from(c.count) > MAX_ITEMS {
            ap.notify(
                Severity::Error,
                format!(
                    "Mission upload refused: {} items, at most {MAX_ITEMS} fit",
                    c.count
                ),
            );
            self.reply(
                link,
                ack(from, MavMissionResult::MAV_MISSION_NO_SPACE, t, 0),
            );
            return;
        }
        if c.count == 0 {
            // An empty upload clears the plan.
            let _ = self.install(ap, kind, Vec::new());
            self.reply(
                link,
                ack(from, MavMissionResult::MAV_MISSION_ACCEPTED, t, 0),
            );
            return;
        }
        self.upload = Some(Upload {
            partner: from,
            link,
            kind,
            count: c.count,
            staged: Vec::with_capacity(usize::from(c.count)),
            last_request: ap.moment(),
            retries: 0,
        });
        self.reply(link, request(from, 0, kind));
    }

    fn fail_upload(&mut self, ap: &mut Autopilot, result: MavMissionResult, why: &str) {
        if let Some(up) = self.upload.take() {
            ap.notify(
                Severity::Error,
                format!("{} upload failed: {why}", capitalised(up.kind.name())),
            );
            self.reply(up.link, ack(up.partner, result, up.kind.wire(), 0));
        }
    }

    fn on_item(&mut self, ap: &mut Autopilot, inc: Incoming, from: (u8, u8), link: LinkId) {
        let Some(up) = self.upload.as_ref() else {
            // The repeat of the last item of the upload that just finished: its ACK was lost.
            if let Some(f) = self.finished
                && f.partner == from
                && inc.kind == Some(f.kind)
                && u32::from(inc.seq) + 1 == u32::from(f.count)
            {
                self.reply(
                    link,
                    ack(
                        from,
                        MavMissionResult::MAV_MISSION_ACCEPTED,
                        f.kind.wire(),
                        f.id,
                    ),
                );
            }
            // Otherwise there is no transfer to add it to: ignored (as PX4).
            return;
        };
        if up.partner != from {
            let t = inc
                .kind
                .map_or(MavMissionType::MAV_MISSION_TYPE_MISSION, Kind::wire);
            self.reply(link, ack(from, MavMissionResult::MAV_MISSION_DENIED, t, 0));
            return;
        }
        if inc.kind != Some(up.kind) {
            let why = format!(
                "an item of another plan type arrived in a {} upload",
                up.kind.name()
            );
            self.fail_upload(ap, MavMissionResult::MAV_MISSION_ERROR, &why);
            return;
        }
        let expected = up.staged.len() as u16;
        if inc.seq < expected {
            // A duplicate (our next request crossed it): ignored; the retry timer covers loss.
            return;
        }
        if inc.seq > expected {
            let why = format!("item {} arrived, item {expected} was expected", inc.seq);
            self.fail_upload(ap, MavMissionResult::MAV_MISSION_INVALID_SEQUENCE, &why);
            return;
        }
        let kind = up.kind;
        let item = match inc.item.and_then(|it| check_item(kind, &it).map(|()| it)) {
            Ok(it) => it,
            Err(e) => {
                let why = format!("item {}: {}", inc.seq, e.reason);
                self.fail_upload(ap, e.code, &why);
                return;
            }
        };
        let now = ap.moment();
        let Some(up) = self.upload.as_mut() else {
            return;
        };
        up.staged.push(item);
        up.retries = 0;
        up.last_request = now;
        if up.staged.len() < usize::from(up.count) {
            let next = request(up.partner, up.staged.len() as u16, up.kind);
            let link = up.link;
            self.reply(link, next);
            return;
        }
        let Some(up) = self.upload.take() else {
            return;
        };
        match self.install(ap, up.kind, up.staged) {
            Ok(id) => {
                self.finished = Some(Finished {
                    partner: up.partner,
                    kind: up.kind,
                    count: up.count,
                    id,
                });
                self.reply(
                    up.link,
                    ack(
                        up.partner,
                        MavMissionResult::MAV_MISSION_ACCEPTED,
                        up.kind.wire(),
                        id,
                    ),
                );
            }
            Err((seq, e)) => {
                ap.notify(
                    Severity::Error,
                    format!(
                        "{} upload failed: item {seq}: {}",
                        capitalised(up.kind.name()),
                        e.reason
                    ),
                );
                self.reply(up.link, ack(up.partner, e.code, up.kind.wire(), 0));
            }
        }
    }

    fn on_request(&mut self, r: &MISSION_REQUEST_INT_DATA, from: (u8, u8), link: LinkId) {
        let reply = Kind::from_wire(r.mission_type).and_then(|k| {
            self.plans[k as usize]
                .items
                .get(usize::from(r.seq))
                .and_then(|it| item_message(it, r.seq, k, from))
        });
        let reply = reply.unwrap_or_else(|| {
            ack(
                from,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                r.mission_type,
                0,
            )
        });
        self.reply(link, reply);
    }

    fn on_clear(
        &mut self,
        ap: &mut Autopilot,
        c: &MISSION_CLEAR_ALL_DATA,
        from: (u8, u8),
        link: LinkId,
    ) {
        let t = c.mission_type;
        if self.busy_with_other(from) {
            self.reply(link, ack(from, MavMissionResult::MAV_MISSION_DENIED, t, 0));
            return;
        }
        let kinds: &[Kind] = match t {
            MavMissionType::MAV_MISSION_TYPE_ALL => &[Kind::Mission, Kind::Fence, Kind::Rally],
            other => match Kind::from_wire(other) {
                Some(Kind::Mission) => &[Kind::Mission],
                Some(Kind::Fence) => &[Kind::Fence],
                Some(Kind::Rally) => &[Kind::Rally],
                None => &[],
            },
        };
        self.upload = None;
        self.finished = None;
        for k in kinds {
            let _ = self.install(ap, *k, Vec::new());
        }
        self.reply(
            link,
            ack(from, MavMissionResult::MAV_MISSION_ACCEPTED, t, 0),
        );
    }

    /// One step: retries and timeouts of the upload, MISSION_ITEM_REACHED for every item the
    /// vehicle reached, and MISSION_CURRENT whenever the current item, count or state changes.
    pub fn step(&mut self, ap: &mut Autopilot) {
        if let Some(up) = self.upload.as_mut()
            && ap.time_since(up.last_request) >= RETRY_S
        {
            if up.retries >= MAX_RETRIES {
                let why = format!(
                    "no answer for item {} after {MAX_RETRIES} requests",
                    up.staged.len()
                );
                self.fail_upload(ap, MavMissionResult::MAV_MISSION_OPERATION_CANCELLED, &why);
            } else {
                up.retries += 1;
                up.last_request = ap.moment();
                let again = request(up.partner, up.staged.len() as u16, up.kind);
                let link = up.link;
                self.reply(link, again);
            }
        }
        for seq in ap.take_mission_reached() {
            self.outbox.push((
                Dest::All,
                MavMessage::MISSION_ITEM_REACHED(MISSION_ITEM_REACHED_DATA { seq }),
            ));
        }
        let summary = self.summary(ap);
        let now_state = (summary.current, summary.total, summary.state);
        if self.announced != Some(now_state) {
            self.announced = Some(now_state);
            if let Some(m) = telemetry::message(42, ap, &summary) {
                self.outbox.push((Dest::All, m));
            }
        }
    }
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}

fn result_of(o: &Outcome) -> MavResult {
    match o {
        Outcome::Accepted => MavResult::MAV_RESULT_ACCEPTED,
        Outcome::Denied(_) => MavResult::MAV_RESULT_DENIED,
        Outcome::TemporarilyRejected(_) => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        Outcome::Failed(_) => MavResult::MAV_RESULT_FAILED,
        Outcome::Unsupported => MavResult::MAV_RESULT_UNSUPPORTED,
    }
}

/// A whole, non-negative item number in a float parameter.
fn seq_param(v: f32) -> Option<u16> {
    (v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v <= 65535.0).then_some(v as u16)
}

/// MISSION_START (300), DO_SET_MISSION_CURRENT (224) and DO_PAUSE_CONTINUE (193).
pub fn command(ctx: &mut Context<'_>, req: &Request) -> (MavResult, Vec<MavMessage>) {
    let p = req.p;
    match req.command {
        MavCmd::MAV_CMD_MISSION_START => {
            // param1: first item (negative or NaN = the current one); PX4 also arms.
            let first = if p[0].is_nan() || p[0] < 0.0 {
                None
            } else {
                match seq_param(p[0]) {
                    Some(s) => Some(s),
                    None => {
                        let text = format!("Mission start denied: {} is not an item", p[0]);
                        return (result_of(&ctx.ap.refuse(text)), Vec::new());
                    }
                }
            };
            let o = ctx.ap.command(Command::StartMission { first });
            (result_of(&o), Vec::new())
        }
        MavCmd::MAV_CMD_DO_SET_MISSION_CURRENT => {
            // param1: item (-1 = keep the current one), param2: 1 = also reset the jumps.
            let seq = if p[0] == -1.0 {
                ctx.ap.mission().current()
            } else {
                match seq_param(p[0]) {
                    Some(s) => s,
                    None => {
                        let text = format!("Set mission item denied: {} is not an item", p[0]);
                        return (result_of(&ctx.ap.refuse(text)), Vec::new());
                    }
                }
            };
            // param2: 1 resets the jumps, 0 (or unset) does not, anything else is invalid.
            let reset_jumps = match p[1] {
                1.0 => true,
                v if v == 0.0 || v.is_nan() => false,
                v => {
                    let text = format!("Set mission item denied: reset {v} is not 0 or 1");
                    return (result_of(&ctx.ap.refuse(text)), Vec::new());
                }
            };
            let o = ctx
                .ap
                .command(Command::SetMissionCurrent { seq, reset_jumps });
            let mut extra = Vec::new();
            if o == Outcome::Accepted {
                let summary = MissionSummary {
                    current: ctx.ap.mission().current(),
                    state: wire_state(ctx.ap.mission_state()),
                    ..*ctx.summary
                };
                extra.extend(telemetry::message(42, ctx.ap, &summary));
            }
            (result_of(&o), extra)
        }
        MavCmd::MAV_CMD_DO_PAUSE_CONTINUE => {
            let mode = if p[0] == 0.0 {
                FlightMode::Auto(AutoMode::Loiter)
            } else if p[0] == 1.0 {
                FlightMode::Auto(AutoMode::Mission)
            } else {
                return (MavResult::MAV_RESULT_DENIED, Vec::new());
            };
            let o = ctx.ap.command(Command::SetMode(mode));
            (result_of(&o), Vec::new())
        }
        _ => (MavResult::MAV_RESULT_UNSUPPORTED, Vec::new()),
    }
}

#[cfg(test)]
mod tests;
