//! Mission items between their wire form (MISSION_ITEM_INT) and the vehicle's domain types:
//! each item checked and decoded as it arrives, and encoded again for a download.

use crate::mavlink::dialect::{
    MISSION_ITEM_INT_DATA, MavCmd, MavFrame, MavMessage, MavMissionResult, MavMissionType,
};
use crate::mavlink::frames::{GlobalAlt, global_alt_of_number};
use crate::mavlink::mission_files::PlanItem;
use crate::mavlink::units::{self, from_deg_e7};
use crate::vehicle::fence::{FenceZone, ZoneShape};
use crate::vehicle::mission::{
    AltRef, ItemPosition, MissionItem, RallyPoint, SpeedChange, YawChange,
};

/// The three plan types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kind {
    Mission = 0,
    Fence = 1,
    Rally = 2,
}

impl Kind {
    pub(super) fn from_wire(t: MavMissionType) -> Option<Kind> {
        match t {
            MavMissionType::MAV_MISSION_TYPE_MISSION => Some(Kind::Mission),
            MavMissionType::MAV_MISSION_TYPE_FENCE => Some(Kind::Fence),
            MavMissionType::MAV_MISSION_TYPE_RALLY => Some(Kind::Rally),
            _ => None,
        }
    }

    pub(super) fn from_raw(t: u8) -> Option<Kind> {
        match t {
            0 => Some(Kind::Mission),
            1 => Some(Kind::Fence),
            2 => Some(Kind::Rally),
            _ => None,
        }
    }

    pub(super) fn wire(self) -> MavMissionType {
        match self {
            Kind::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
            Kind::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
            Kind::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
        }
    }

    pub(super) fn name(self) -> &'static str {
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

pub(super) fn item_err(code: MavMissionResult, reason: impl Into<String>) -> ItemError {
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

/// A global frame a mission item may use: not a terrain frame (the vehicle keeps no terrain).
fn mission_global(frame: u8) -> Option<AltRef> {
    match global_alt_of_number(frame)? {
        GlobalAlt::MeanSeaLevel => Some(AltRef::Amsl),
        GlobalAlt::Home => Some(AltRef::Home),
        GlobalAlt::Ground => None,
    }
}

/// The frames of an item that carries a latitude and longitude.
pub(super) fn global_frames(frame: u8) -> bool {
    mission_global(frame).is_some()
}

/// The frames of a navigation item: global, or metres from the origin (LOCAL_NED).
pub(super) fn position_frames(frame: u8) -> bool {
    global_frames(frame) || frame == MavFrame::MAV_FRAME_LOCAL_NED as u8
}

/// The frames of any item: those, or MISSION (an item with no position).
pub(super) fn any_frames(frame: u8) -> bool {
    position_frames(frame) || frame == MavFrame::MAV_FRAME_MISSION as u8
}

/// An optional parameter: NaN is unset, other non-finite values are refused with `code`.
pub(super) fn opt_param(
    v: f32,
    code: MavMissionResult,
    what: &str,
) -> Result<Option<f64>, ItemError> {
    if v.is_nan() {
        Ok(None)
    } else if v.is_finite() {
        Ok(Some(f64::from(v)))
    } else {
        Err(item_err(code, format!("{what} is not a number")))
    }
}

pub(super) fn yaw_param(v: f32) -> Result<Option<f64>, ItemError> {
    Ok(
        opt_param(v, MavMissionResult::MAV_MISSION_INVALID_PARAM4, "yaw")?
            .map(|deg| crate::control::wrap_pi(deg.to_radians())),
    )
}

pub(super) fn time_param(v: f32, what: &str) -> Result<f64, ItemError> {
    match opt_param(v, MavMissionResult::MAV_MISSION_INVALID_PARAM1, what)? {
        None => Ok(0.0),
        Some(t) if t >= 0.0 => Ok(t),
        Some(t) => Err(item_err(
            MavMissionResult::MAV_MISSION_INVALID_PARAM1,
            format!("{what} {t} is negative"),
        )),
    }
}

pub(super) fn check_frame(it: &PlanItem, allowed: fn(u8) -> bool) -> Result<(), ItemError> {
    if allowed(it.frame) {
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
pub(super) fn lat_lon(it: &PlanItem, zero_is_unset: bool) -> Result<Option<(f64, f64)>, ItemError> {
    let unset = it.x == i32::MAX || it.y == i32::MAX || (zero_is_unset && it.x == 0 && it.y == 0);
    if unset {
        return Ok(None);
    }
    let (lat, lon) = (from_deg_e7(it.x), from_deg_e7(it.y));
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
pub(super) fn position(it: &PlanItem) -> Result<ItemPosition, ItemError> {
    check_frame(it, position_frames)?;
    let alt = opt_param(
        it.z,
        MavMissionResult::MAV_MISSION_INVALID_PARAM7,
        "altitude",
    )?;
    Ok(match it.frame {
        f if f == MavFrame::MAV_FRAME_LOCAL_NED as u8 => ItemPosition::Local {
            north_m: f64::from(it.x) * 1e-4,
            east_m: f64::from(it.y) * 1e-4,
            down_m: alt,
        },
        f => ItemPosition::Global {
            lat_lon_deg: lat_lon(it, true)?,
            alt_m: alt,
            alt_ref: mission_global(f).unwrap_or(AltRef::Amsl),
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
            check_frame(it, any_frames)?;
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
            check_frame(it, any_frames)?;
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
            check_frame(it, any_frames)?;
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
            check_frame(it, any_frames)?;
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
            check_frame(it, any_frames)?;
            let plate = |v: f32, code, name: &str| -> Result<Option<f64>, ItemError> {
                match opt_param(v, code, name)? {
                    Some(x) if x.abs() > 10.0 => {
                        Err(item_err(code, format!("{name} {x} m is out of reach")))
                    }
                    other => Ok(other),
                }
            };
            let mode = if p[2].is_nan() {
                None
            } else {
                let mode = units::plate_mode(p[2])
                    .map_err(|e| item_err(MAV_MISSION_INVALID_PARAM3, e.to_string()))?;
                Some(mode)
            };
            MissionItem::SetPlates {
                ep1_m: plate(p[0], MAV_MISSION_INVALID_PARAM1, "EP1")?,
                ep2_m: plate(p[1], MAV_MISSION_INVALID_PARAM2, "EP2")?,
                mode,
            }
        }
        MAV_CMD_DO_LAND_START => MissionItem::LandStart,
        MAV_CMD_DO_SET_ROI_LOCATION => MissionItem::SetRoi(Some(position(it)?)),
        MAV_CMD_DO_SET_ROI_NONE => {
            check_frame(it, any_frames)?;
            MissionItem::SetRoi(None)
        }
        MAV_CMD_CONDITION_YAW => {
            check_frame(it, any_frames)?;
            let angle = p[0];
            if !(angle.is_finite() && angle.abs() <= 360.0) {
                return Err(item_err(
                    MAV_MISSION_INVALID_PARAM1,
                    format!("yaw {angle} degrees is not an angle"),
                ));
            }
            let angle = f64::from(angle).to_radians();
            // param3: -1 counter-clockwise, 1 (or 0) clockwise; param4: 1 relative, 0 absolute.
            let turn = if p[2] == -1.0 { -angle } else { angle };
            MissionItem::ConditionYaw(match p[3] {
                v if v == 0.0 || v.is_nan() => YawChange::To(angle),
                1.0 => YawChange::By(turn),
                v => {
                    return Err(item_err(
                        MAV_MISSION_INVALID_PARAM4,
                        format!("{v} is neither absolute (0) nor relative (1)"),
                    ));
                }
            })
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
pub(super) fn mav_cmd(command: u16) -> Option<MavCmd> {
    use crate::mavlink::dialect::num_traits::FromPrimitive;
    MavCmd::from_u16(command)
}

/// A fence item, checked on its own.
pub(super) enum FenceItem {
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

pub(super) fn fence_item(it: &PlanItem) -> Result<FenceItem, ItemError> {
    use MavCmd::*;
    use MavMissionResult::*;
    let cmd = mav_cmd(it.command).ok_or_else(|| {
        item_err(
            MAV_MISSION_UNSUPPORTED,
            format!("command {} is unknown", it.command),
        )
    })?;
    let located = |it: &PlanItem| -> Result<(f64, f64), ItemError> {
        check_frame(it, global_frames)?;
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
            // Radius 0 is taken, as PX4 takes it: such a circle holds no point, and the fence
            // drops it when it is loaded (see `Autopilot::set_fence`).
            if !(p1.is_finite() && p1 >= 0.0) {
                return Err(item_err(
                    MAV_MISSION_INVALID_PARAM1,
                    format!("radius {p1} must be zero or more"),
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

pub(super) fn rally_point(it: &PlanItem) -> Result<RallyPoint, ItemError> {
    if it.command != MavCmd::MAV_CMD_NAV_RALLY_POINT as u16 {
        return Err(item_err(
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
            format!("command {} is not a rally point", it.command),
        ));
    }
    check_frame(it, global_frames)?;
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
        alt_ref: mission_global(it.frame).unwrap_or(AltRef::Amsl),
    })
}

/// Checks one item of a plan of type `kind` as it arrives.
pub(super) fn check_item(kind: Kind, it: &PlanItem) -> Result<(), ItemError> {
    match kind {
        Kind::Mission => mission_item(it).map(|_| ()),
        Kind::Fence => fence_item(it).map(|_| ()),
        Kind::Rally => rally_point(it).map(|_| ()),
    }
}

/// The fence zones of a fence plan: consecutive vertices of one polygon, and circles.
pub(super) fn fence_zones(items: &[PlanItem]) -> Result<Vec<FenceZone>, (usize, ItemError)> {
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
pub(super) fn plan_id(kind: Kind, items: &[PlanItem]) -> u32 {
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

pub(super) fn plan_item(m: &MISSION_ITEM_INT_DATA) -> PlanItem {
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
pub(super) fn item_message(
    it: &PlanItem,
    seq: u16,
    kind: Kind,
    to: (u8, u8),
) -> Option<MavMessage> {
    use crate::mavlink::dialect::num_traits::FromPrimitive;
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
