//! Attitude and actuators: ATTITUDE, ATTITUDE_QUATERNION (both from the state the vehicle
//! flies on, its estimate when sensing), SERVO_OUTPUT_RAW and RC_CHANNELS.

use super::{Build, Sources, Stream};
use crate::mavlink::dialect::mavlink_core::MessageData;
use crate::mavlink::dialect::{
    ATTITUDE_DATA, ATTITUDE_QUATERNION_DATA, MavDataStream, MavMessage, RC_CHANNELS_DATA,
    SERVO_OUTPUT_RAW_DATA,
};
use crate::mavlink::units::{time_boot_ms, time_usec};

/// ATTITUDE at 50 Hz.
pub const ATTITUDE: Stream = Stream {
    id: ATTITUDE_DATA::ID,
    default_hz: Some(50.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTRA1),
    build: Build::State(attitude),
};

/// ATTITUDE_QUATERNION at 50 Hz.
pub const ATTITUDE_QUATERNION: Stream = Stream {
    id: ATTITUDE_QUATERNION_DATA::ID,
    default_hz: Some(50.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTRA1),
    build: Build::State(attitude_quaternion),
};

/// SERVO_OUTPUT_RAW at 10 Hz.
pub const SERVO_OUTPUT_RAW: Stream = Stream {
    id: SERVO_OUTPUT_RAW_DATA::ID,
    default_hz: Some(10.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_RC_CHANNELS),
    build: Build::State(servo_output_raw),
};

/// RC_CHANNELS, off until asked (the vehicle has no RC receiver).
pub const RC_CHANNELS: Stream = Stream {
    id: RC_CHANNELS_DATA::ID,
    default_hz: Some(0.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_RC_CHANNELS),
    build: Build::State(rc_channels),
};

fn attitude(src: &Sources<'_>) -> Option<MavMessage> {
    let s = src.ap.state();
    let (roll, pitch, yaw) = s.euler();
    Some(MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: time_boot_ms(src.ap),
        roll: roll as f32,
        pitch: pitch as f32,
        yaw: yaw as f32,
        rollspeed: s.omega_frd.x as f32,
        pitchspeed: s.omega_frd.y as f32,
        yawspeed: s.omega_frd.z as f32,
    }))
}

fn attitude_quaternion(src: &Sources<'_>) -> Option<MavMessage> {
    let s = src.ap.state();
    Some(MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
        time_boot_ms: time_boot_ms(src.ap),
        q1: s.attitude.w as f32,
        q2: s.attitude.i as f32,
        q3: s.attitude.j as f32,
        q4: s.attitude.k as f32,
        rollspeed: s.omega_frd.x as f32,
        pitchspeed: s.omega_frd.y as f32,
        yawspeed: s.omega_frd.z as f32,
        repr_offset_q: [0.0; 4],
    }))
}

/// The motors' thrust as PWM, 1000 µs (none) to 2000 µs (the most).
fn servo_output_raw(src: &Sources<'_>) -> Option<MavMessage> {
    let ap = src.ap;
    let max = ap.params().thrust_max.max(1e-6);
    let pwm = |t: f64| (1000.0 + 1000.0 * (t / max).clamp(0.0, 1.0)).round() as u16;
    let t = ap.state().thrust_n;
    Some(MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
        time_usec: time_usec(ap) as u32,
        servo1_raw: pwm(t[0]),
        servo2_raw: pwm(t[1]),
        servo3_raw: pwm(t[2]),
        servo4_raw: pwm(t[3]),
        ..Default::default()
    }))
}

fn rc_channels(src: &Sources<'_>) -> Option<MavMessage> {
    Some(MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
        time_boot_ms: time_boot_ms(src.ap),
        chancount: 0,
        rssi: u8::MAX,
        ..Default::default()
    }))
}
