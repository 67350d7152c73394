//! What the vehicle is flying: MISSION_CURRENT (the stored plans and the mission's progress)
//! and ORBIT_EXECUTION_STATUS.

use super::{Build, Sources, Stream};
use crate::mavlink::dialect::mavlink_core::MessageData;
use crate::mavlink::dialect::{
    MISSION_CURRENT_DATA, MavDataStream, MavFrame, MavMessage, MissionState,
    ORBIT_EXECUTION_STATUS_DATA,
};
use crate::mavlink::units::{deg_e7, time_usec};
use crate::vehicle::{AutoMode, Autopilot, FlightMode};

/// MISSION_CURRENT at 1 Hz.
pub const MISSION_CURRENT: Stream = Stream {
    id: MISSION_CURRENT_DATA::ID,
    default_hz: Some(1.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS),
    build: Build::State(|src| Some(mission_current(src.ap, src.plans))),
};

/// ORBIT_EXECUTION_STATUS at 2 Hz, only while orbiting (as PX4).
pub const ORBIT_EXECUTION_STATUS: Stream = Stream {
    id: ORBIT_EXECUTION_STATUS_DATA::ID,
    default_hz: Some(2.0),
    group: None,
    build: Build::State(orbit_execution_status),
};

/// The stored plans and the mission's progress, as MISSION_CURRENT reports them; filled in
/// by the mission service.
#[derive(Clone, Copy, Debug)]
pub struct PlanStatus {
    /// Current item.
    pub current: u16,
    /// Number of items.
    pub total: u16,
    /// Mission state.
    pub state: MissionState,
    /// Ids of the stored plans.
    pub mission_id: u32,
    /// Fence plan id.
    pub fence_id: u32,
    /// Rally plan id.
    pub rally_id: u32,
}

/// MISSION_STATE of the vehicle's mission state.
pub fn mission_state(s: crate::vehicle::MissionState) -> MissionState {
    match s {
        crate::vehicle::MissionState::NoMission => MissionState::MISSION_STATE_NO_MISSION,
        crate::vehicle::MissionState::NotStarted => MissionState::MISSION_STATE_NOT_STARTED,
        crate::vehicle::MissionState::Active => MissionState::MISSION_STATE_ACTIVE,
        crate::vehicle::MissionState::Paused => MissionState::MISSION_STATE_PAUSED,
        crate::vehicle::MissionState::Complete => MissionState::MISSION_STATE_COMPLETE,
    }
}

/// MISSION_CURRENT.
pub fn mission_current(ap: &Autopilot, plans: &PlanStatus) -> MavMessage {
    MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq: plans.current,
        // "UINT16_MAX if no mission is present" (0 would mean "not supported").
        total: if plans.total == 0 {
            u16::MAX
        } else {
            plans.total
        },
        mission_state: plans.state,
        mission_mode: u8::from(ap.mode() == FlightMode::Auto(AutoMode::Mission)),
        mission_id: plans.mission_id,
        fence_id: plans.fence_id,
        rally_points_id: plans.rally_id,
    })
}

fn orbit_execution_status(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let o = ap.orbit()?;
    let center = ap.local_frame().to_geo(&o.center_ned());
    Some(MavMessage::ORBIT_EXECUTION_STATUS(
        ORBIT_EXECUTION_STATUS_DATA {
            time_usec: time_usec(ap),
            radius: o.signed_radius_m() as f32,
            x: deg_e7(center.lat_deg),
            y: deg_e7(center.lon_deg),
            z: center.alt_amsl_m as f32,
            frame: MavFrame::MAV_FRAME_GLOBAL,
        },
    ))
}
