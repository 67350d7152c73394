//! Where the vehicle is and how it moves: GPS_RAW_INT (what the receiver measures), and
//! LOCAL_POSITION_NED, GLOBAL_POSITION_INT, VFR_HUD, ALTITUDE and ODOMETRY (what the vehicle
//! knows: its estimate when sensing, through `Autopilot::state`), HOME_POSITION and
//! GPS_GLOBAL_ORIGIN.

use super::sensing::fresh;
use super::{Build, Sources, Stream};
use crate::mavlink::dialect::mavlink_core::MessageData;
use crate::mavlink::dialect::{
    ALTITUDE_DATA, GLOBAL_POSITION_INT_DATA, GPS_GLOBAL_ORIGIN_DATA, GPS_RAW_INT_DATA, GpsFixType,
    HOME_POSITION_DATA, LOCAL_POSITION_NED_DATA, MavDataStream, MavEstimatorType, MavFrame,
    MavMessage, ODOMETRY_DATA, VFR_HUD_DATA,
};
use crate::mavlink::units::{cdeg_heading, cm_s, deg_e7, mm, time_boot_ms, time_usec};
use crate::sensors::FixType;
use crate::vehicle::Autopilot;

/// GPS_RAW_INT at 5 Hz.
pub const GPS_RAW_INT: Stream = Stream {
    id: GPS_RAW_INT_DATA::ID,
    default_hz: Some(5.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS),
    build: Build::State(gps_raw_int),
};

/// LOCAL_POSITION_NED at 30 Hz.
pub const LOCAL_POSITION_NED: Stream = Stream {
    id: LOCAL_POSITION_NED_DATA::ID,
    default_hz: Some(30.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_POSITION),
    build: Build::State(local_position_ned),
};

/// GLOBAL_POSITION_INT at 30 Hz.
pub const GLOBAL_POSITION_INT: Stream = Stream {
    id: GLOBAL_POSITION_INT_DATA::ID,
    default_hz: Some(30.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_POSITION),
    build: Build::State(global_position_int),
};

/// VFR_HUD at 4 Hz.
pub const VFR_HUD: Stream = Stream {
    id: VFR_HUD_DATA::ID,
    default_hz: Some(4.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTRA2),
    build: Build::State(vfr_hud),
};

/// ALTITUDE at 10 Hz.
pub const ALTITUDE: Stream = Stream {
    id: ALTITUDE_DATA::ID,
    default_hz: Some(10.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTRA3),
    build: Build::State(altitude),
};

/// HOME_POSITION at 0.5 Hz.
pub const HOME_POSITION: Stream = Stream {
    id: HOME_POSITION_DATA::ID,
    default_hz: Some(0.5),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTRA3),
    build: Build::State(|src| Some(home_position(src.ap))),
};

/// ODOMETRY, off until asked.
pub const ODOMETRY: Stream = Stream {
    id: ODOMETRY_DATA::ID,
    default_hz: Some(0.0),
    group: None,
    build: Build::State(odometry),
};

/// GPS_GLOBAL_ORIGIN, on request.
pub const GPS_GLOBAL_ORIGIN: Stream = Stream {
    id: GPS_GLOBAL_ORIGIN_DATA::ID,
    default_hz: None,
    group: None,
    build: Build::State(|src| Some(gps_global_origin(src.ap))),
};

/// GPS_RAW_INT from the receiver's latest fix when sensing (as PX4 fills it from
/// sensor_gps: HDOP/VDOP ×100 in eph/epv, the accuracies in mm and mm/s, the fix's own
/// time), and no fix once the receiver has stopped; on the truth, the true position with
/// fixed accuracies, as before the sensors existed. An injected GPS failure (OFF) is no fix
/// on both.
fn gps_raw_int(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let no_fix = || {
        MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
            time_usec: time_usec(ap),
            eph: u16::MAX,
            epv: u16::MAX,
            vel: u16::MAX,
            cog: u16::MAX,
            fix_type: GpsFixType::GPS_FIX_TYPE_NO_FIX,
            satellites_visible: 0,
            ..Default::default()
        })
    };
    if !ap.has_position() {
        return Some(no_fix());
    }
    if let Some(sensing) = ap.flight().sensing() {
        let now_us = time_usec(ap);
        let Some(g) = sensing.latest().gps.filter(|g| fresh(g.time_us, now_us)) else {
            return Some(no_fix());
        };
        let fix_type = match g.fix_type {
            FixType::NoFix => GpsFixType::GPS_FIX_TYPE_NO_FIX,
            FixType::Fix3D => GpsFixType::GPS_FIX_TYPE_3D_FIX,
        };
        let speed = g.vel_ned.xy().norm();
        let u16_of = |x: f64| x.round().clamp(0.0, f64::from(u16::MAX - 1)) as u16;
        let u32_of = |x: f64| x.round().clamp(0.0, f64::from(u32::MAX)) as u32;
        return Some(MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
            time_usec: g.time_us,
            lat: deg_e7(g.lat_deg),
            lon: deg_e7(g.lon_deg),
            alt: mm(g.alt_amsl_m),
            eph: u16_of(g.hdop * 100.0),
            epv: u16_of(g.vdop * 100.0),
            vel: u16_of(speed * 100.0),
            cog: cdeg_heading(g.vel_ned.y.atan2(g.vel_ned.x)),
            fix_type,
            satellites_visible: g.satellites_used,
            alt_ellipsoid: mm(g.alt_amsl_m),
            h_acc: u32_of(g.eph_m * 1000.0),
            v_acc: u32_of(g.epv_m * 1000.0),
            vel_acc: u32_of(g.speed_accuracy_m_s * 1000.0),
            hdg_acc: 0,
            yaw: 0,
        }));
    }
    let s = ap.state();
    let geo = ap.position_geo();
    Some(MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
        time_usec: time_usec(ap),
        lat: deg_e7(geo.lat_deg),
        lon: deg_e7(geo.lon_deg),
        alt: mm(geo.alt_amsl_m),
        eph: 70,
        epv: 90,
        vel: (s.vel_ned.xy().norm() * 100.0).round() as u16,
        cog: cdeg_heading(s.vel_ned.y.atan2(s.vel_ned.x)),
        fix_type: GpsFixType::GPS_FIX_TYPE_3D_FIX,
        satellites_visible: 14,
        alt_ellipsoid: mm(geo.alt_amsl_m),
        h_acc: 300,
        v_acc: 500,
        vel_acc: 100,
        hdg_acc: 0,
        yaw: 0,
    }))
}

/// Without a position fix there is no position estimate to publish (as PX4).
fn local_position_ned(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    if !ap.has_position() {
        return None;
    }
    let s = ap.state();
    Some(MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms: time_boot_ms(ap),
        x: s.pos_ned.x as f32,
        y: s.pos_ned.y as f32,
        z: s.pos_ned.z as f32,
        vx: s.vel_ned.x as f32,
        vy: s.vel_ned.y as f32,
        vz: s.vel_ned.z as f32,
    }))
}

/// Without a position fix there is no position estimate to publish (as PX4).
fn global_position_int(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    if !ap.has_position() {
        return None;
    }
    let s = ap.state();
    let (_, _, yaw) = s.euler();
    let geo = ap.position_geo();
    Some(MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
        time_boot_ms: time_boot_ms(ap),
        lat: deg_e7(geo.lat_deg),
        lon: deg_e7(geo.lon_deg),
        alt: mm(geo.alt_amsl_m),
        relative_alt: mm(ap.alt_above_home_m()),
        vx: cm_s(s.vel_ned.x),
        vy: cm_s(s.vel_ned.y),
        vz: cm_s(s.vel_ned.z),
        hdg: cdeg_heading(yaw),
    }))
}

fn vfr_hud(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let s = ap.state();
    let (_, _, yaw) = s.euler();
    let geo = ap.position_geo();
    Some(MavMessage::VFR_HUD(VFR_HUD_DATA {
        airspeed: s.vel_ned.norm() as f32,
        groundspeed: s.vel_ned.xy().norm() as f32,
        alt: geo.alt_amsl_m as f32,
        climb: -s.vel_ned.z as f32,
        heading: (yaw.to_degrees().rem_euclid(360.0)).round() as i16 % 360,
        throttle: (s.thrust_n.iter().sum::<f64>() / (4.0 * ap.params().thrust_max.max(1e-6))
            * 100.0)
            .round() as u16,
    }))
}

fn altitude(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let s = ap.state();
    let geo = ap.position_geo();
    Some(MavMessage::ALTITUDE(ALTITUDE_DATA {
        time_usec: time_usec(ap),
        altitude_monotonic: geo.alt_amsl_m as f32,
        altitude_amsl: geo.alt_amsl_m as f32,
        altitude_local: -s.pos_ned.z as f32,
        altitude_relative: ap.alt_above_home_m() as f32,
        altitude_terrain: f32::NAN,
        bottom_clearance: -s.pos_ned.z as f32,
    }))
}

/// ODOMETRY from the state the vehicle flies on, as PX4 sends vehicle_odometry: pose in the
/// local NED frame, velocity and rates in the body frame (child frame FRD), the position
/// variances from the estimator's accuracies (unknown, NaN, elsewhere and on the truth).
fn odometry(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let s = ap.state();
    let v = s.attitude.inverse_transform_vector(&s.vel_ned);
    let mut pose_covariance = [f32::NAN; 21];
    let mut estimator_type = MavEstimatorType::MAV_ESTIMATOR_TYPE_UNKNOWN;
    let mut reset_counter = 0;
    if let Some(sensing) = ap.flight().sensing() {
        let st = sensing.estimator.status();
        let (h, z) = (st.pos_horiz_accuracy_m, st.pos_vert_accuracy_m);
        // The upper triangle of the 6×6 covariance, row by row: x, y and z's variances are
        // elements 0, 6 and 11.
        pose_covariance[0] = (h * h) as f32;
        pose_covariance[6] = (h * h) as f32;
        pose_covariance[11] = (z * z) as f32;
        estimator_type = MavEstimatorType::MAV_ESTIMATOR_TYPE_GPS_INS;
        let r = &st.resets;
        reset_counter = (r.pos_horiz + r.vel + r.pos_vert + r.yaw) as u8;
    }
    Some(MavMessage::ODOMETRY(ODOMETRY_DATA {
        time_usec: time_usec(ap),
        x: s.pos_ned.x as f32,
        y: s.pos_ned.y as f32,
        z: s.pos_ned.z as f32,
        q: [
            s.attitude.w as f32,
            s.attitude.i as f32,
            s.attitude.j as f32,
            s.attitude.k as f32,
        ],
        vx: v.x as f32,
        vy: v.y as f32,
        vz: v.z as f32,
        rollspeed: s.omega_frd.x as f32,
        pitchspeed: s.omega_frd.y as f32,
        yawspeed: s.omega_frd.z as f32,
        pose_covariance,
        velocity_covariance: [f32::NAN; 21],
        frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
        child_frame_id: MavFrame::MAV_FRAME_BODY_FRD,
        reset_counter,
        estimator_type,
        quality: 0,
    }))
}

/// GPS_GLOBAL_ORIGIN: where LOCAL_POSITION_NED's origin is, the boot point.
fn gps_global_origin(ap: &Autopilot) -> MavMessage {
    let o = ap.local_frame().origin;
    MavMessage::GPS_GLOBAL_ORIGIN(GPS_GLOBAL_ORIGIN_DATA {
        latitude: deg_e7(o.lat_deg),
        longitude: deg_e7(o.lon_deg),
        altitude: mm(o.alt_amsl_m),
        time_usec: time_usec(ap),
    })
}

/// HOME_POSITION.
pub fn home_position(ap: &Autopilot) -> MavMessage {
    let h = ap.home();
    let ned = ap.home_ned();
    let q = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, ap.home_yaw_rad());
    MavMessage::HOME_POSITION(HOME_POSITION_DATA {
        latitude: deg_e7(h.lat_deg),
        longitude: deg_e7(h.lon_deg),
        altitude: mm(h.alt_amsl_m),
        x: ned.x as f32,
        y: ned.y as f32,
        z: ned.z as f32,
        q: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
        approach_x: 0.0,
        approach_y: 0.0,
        approach_z: 0.0,
        time_usec: time_usec(ap),
    })
}
