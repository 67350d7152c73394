//! The estimator and the truth it estimates: ESTIMATOR_STATUS (its solution flags, innovation
//! test ratios and accuracies, as PX4's EKF2 reports them) and SIM_STATE (#108, the plant's
//! true state, as ArduPilot's SITL sends it, for tests and tools that need ground truth).
//! May depend on the dialect, the vehicle, the estimator's status and the sensors' types.

use super::{Build, Sources, Stream};
use crate::estimator::Status;
use crate::mavlink::dialect::mavlink_core::MessageData;
use crate::mavlink::dialect::{
    ESTIMATOR_STATUS_DATA, EstimatorStatusFlags, MavDataStream, MavMessage, SIM_STATE_DATA,
};
use crate::mavlink::units::{deg_e7, time_usec};
use crate::sensors::Truth;

/// ESTIMATOR_STATUS at 0.5 Hz (PX4's normal mode); not sent on the truth, which has no
/// estimator.
pub const ESTIMATOR_STATUS: Stream = Stream {
    id: ESTIMATOR_STATUS_DATA::ID,
    default_hz: Some(0.5),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS),
    build: Build::State(estimator_status),
};

/// SIM_STATE, off until asked: PX4 has no such message, and the clients that want the
/// truth (tests, tools) ask for it by SET_MESSAGE_INTERVAL.
pub const SIM_STATE: Stream = Stream {
    id: SIM_STATE_DATA::ID,
    default_hz: Some(0.0),
    group: None,
    build: Build::State(sim_state),
};

/// The solution flags as EKF2 derives them from its control status (its
/// `get_ekf_soln_status`, published as estimator_status.solution_status_flags, which the
/// ESTIMATOR_STATUS stream sends as they are: the bits are ESTIMATOR_STATUS_FLAGS').
pub(super) fn solution_flags(st: &Status) -> EstimatorStatusFlags {
    use EstimatorStatusFlags as F;
    let mut f = F::empty();
    if !(st.initialised && st.imu_ok) {
        return f;
    }
    if st.tilt_aligned {
        f |= F::ESTIMATOR_ATTITUDE;
    }
    // Horizontal velocity and position need horizontal aiding: GPS (the fake position
    // holds them, which is the constant position mode).
    if st.gps_fused {
        f |= F::ESTIMATOR_VELOCITY_HORIZ
            | F::ESTIMATOR_POS_HORIZ_REL
            | F::ESTIMATOR_POS_HORIZ_ABS
            | F::ESTIMATOR_PRED_POS_HORIZ_REL
            | F::ESTIMATOR_PRED_POS_HORIZ_ABS;
    } else {
        f |= F::ESTIMATOR_CONST_POS_MODE;
    }
    if st.baro_hgt_fused || st.gps_hgt_fused {
        f |= F::ESTIMATOR_VELOCITY_VERT | F::ESTIMATOR_POS_VERT_ABS;
    }
    // EKF2 calls it a glitch when the GPS velocity or position fails its innovation test.
    if st.gps_fused && (st.test_ratios.vel > 1.0 || st.test_ratios.pos_horiz > 1.0) {
        f |= F::ESTIMATOR_GPS_GLITCH;
    }
    f
}

fn estimator_status(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let st = ap.flight().sensing()?.estimator.status();
    let r = &st.test_ratios;
    Some(MavMessage::ESTIMATOR_STATUS(ESTIMATOR_STATUS_DATA {
        time_usec: time_usec(ap),
        vel_ratio: r.vel as f32,
        pos_horiz_ratio: r.pos_horiz as f32,
        pos_vert_ratio: r.pos_vert as f32,
        mag_ratio: r.mag as f32,
        hagl_ratio: 0.0,
        tas_ratio: 0.0,
        pos_horiz_accuracy: st.pos_horiz_accuracy_m as f32,
        pos_vert_accuracy: st.pos_vert_accuracy_m as f32,
        flags: solution_flags(st),
    }))
}

/// SIM_STATE as ArduPilot's SITL fills it: the true attitude (quaternion and Euler angles),
/// specific force and body rates in the body frame, position (degrees and AMSL metres, and
/// degE7 in the extension) and NED velocity; no position uncertainty (0).
fn sim_state(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let t = ap.truth();
    let (roll, pitch, yaw) = t.attitude.euler_angles();
    let f = Truth::from(t).specific_force_frd(ap.params().gravity);
    let geo = ap.local_frame().to_geo(&t.pos_ned);
    let q = t.attitude;
    Some(MavMessage::SIM_STATE(SIM_STATE_DATA {
        q1: q.w as f32,
        q2: q.i as f32,
        q3: q.j as f32,
        q4: q.k as f32,
        roll: roll as f32,
        pitch: pitch as f32,
        yaw: yaw as f32,
        xacc: f.x as f32,
        yacc: f.y as f32,
        zacc: f.z as f32,
        xgyro: t.omega_frd.x as f32,
        ygyro: t.omega_frd.y as f32,
        zgyro: t.omega_frd.z as f32,
        lat: geo.lat_deg as f32,
        lon: geo.lon_deg as f32,
        alt: geo.alt_amsl_m as f32,
        std_dev_horz: 0.0,
        std_dev_vert: 0.0,
        vn: t.vel_ned.x as f32,
        ve: t.vel_ned.y as f32,
        vd: t.vel_ned.z as f32,
        lat_int: deg_e7(geo.lat_deg),
        lon_int: deg_e7(geo.lon_deg),
    }))
}
