//! The extension plates: PLATE_STATUS.

use super::{Build, Sources, Stream};
use crate::control::PlateMode;
use crate::mavlink::dialect::mavlink_core::MessageData;
use crate::mavlink::dialect::{MavDataStream, MavMessage, PLATE_STATUS_DATA, PlateStatusFlags};
use crate::mavlink::units::time_boot_ms;

/// PLATE_STATUS at 10 Hz.
pub const PLATE_STATUS: Stream = Stream {
    id: PLATE_STATUS_DATA::ID,
    default_hz: Some(10.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTRA1),
    build: Build::State(plate_status),
};

fn plate_status(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let s = ap.state();
    let out = ap.flight().last_output();
    let mut flags = PlateStatusFlags::empty();
    if s.plate_at_stop[0] {
        flags |= PlateStatusFlags::PLATE_STATUS_FLAGS_EP1_AT_STOP;
    }
    if s.plate_at_stop[1] {
        flags |= PlateStatusFlags::PLATE_STATUS_FLAGS_EP2_AT_STOP;
    }
    let stuck = ap.failures().plate_stuck_m;
    if stuck[0].is_some() {
        flags |= PlateStatusFlags::PLATE_STATUS_FLAGS_EP1_STUCK;
    }
    if stuck[1].is_some() {
        flags |= PlateStatusFlags::PLATE_STATUS_FLAGS_EP2_STUCK;
    }
    let sp = ap.plate_setpoint();
    let reported_sp = match sp.mode {
        PlateMode::Manual if stuck.iter().all(Option::is_none) => sp.pos_m,
        _ => out.plate_sp_m,
    };
    Some(MavMessage::PLATE_STATUS(PLATE_STATUS_DATA {
        time_boot_ms: time_boot_ms(ap),
        ep1_pos: s.plate_pos_m[0] as f32,
        ep2_pos: s.plate_pos_m[1] as f32,
        ep1_vel: s.plate_vel_mps[0] as f32,
        ep2_vel: s.plate_vel_mps[1] as f32,
        ep1_setpoint: reported_sp[0] as f32,
        ep2_setpoint: reported_sp[1] as f32,
        ep1_force: s.plate_force_n[0] as f32,
        ep2_force: s.plate_force_n[1] as f32,
        com_x: s.com_frd.x as f32,
        com_y: s.com_frd.y as f32,
        ixx: s.inertia_diag.x as f32,
        iyy: s.inertia_diag.y as f32,
        izz: s.inertia_diag.z as f32,
        mode: sp.mode.into(),
        flags,
    }))
}
