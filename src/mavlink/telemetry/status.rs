//! The vehicle's health and state: SYS_STATUS (its sensor and estimator health bits from
//! the sensors' failures and the estimator's status when sensing), SYSTEM_TIME, BATTERY_STATUS and
//! EXTENDED_SYS_STATE; and STATUSTEXT, the events' message (sent when something happens, not
//! streamed).

use super::sensing::fresh;
use super::{Build, Sources, Stream};
use crate::flight::Sensing;
use crate::mavlink::dialect::mavlink_core::MessageData;
use crate::mavlink::dialect::{
    BATTERY_STATUS_DATA, EXTENDED_SYS_STATE_DATA, MavBatteryChargeState, MavBatteryFault,
    MavBatteryFunction, MavBatteryMode, MavBatteryType, MavDataStream, MavLandedState, MavMessage,
    MavSeverity, MavSysStatusSensor, MavVtolState, STATUSTEXT_DATA, SYS_STATUS_DATA,
    SYSTEM_TIME_DATA,
};
use crate::mavlink::units::{time_boot_ms, time_usec};
use crate::sensors::{Failure, FixType, Unit};
use crate::vehicle::{Autopilot, LandedState, Severity};

/// SYS_STATUS at 2 Hz.
pub const SYS_STATUS: Stream = Stream {
    id: SYS_STATUS_DATA::ID,
    default_hz: Some(2.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS),
    build: Build::State(sys_status),
};

/// SYSTEM_TIME at 1 Hz.
pub const SYSTEM_TIME: Stream = Stream {
    id: SYSTEM_TIME_DATA::ID,
    default_hz: Some(1.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTRA3),
    build: Build::State(system_time),
};

/// BATTERY_STATUS at 1 Hz.
pub const BATTERY_STATUS: Stream = Stream {
    id: BATTERY_STATUS_DATA::ID,
    default_hz: Some(1.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS),
    build: Build::State(battery_status),
};

/// EXTENDED_SYS_STATE at 1 Hz (and at once when the landed state changes).
pub const EXTENDED_SYS_STATE: Stream = Stream {
    id: EXTENDED_SYS_STATE_DATA::ID,
    default_hz: Some(1.0),
    group: Some(MavDataStream::MAV_DATA_STREAM_EXTENDED_STATUS),
    build: Build::State(|src| Some(extended_sys_state(src.ap))),
};

/// The sensors and subsystems the vehicle has and enables: with sensing (EKF2_EN = 1) the
/// estimator too (AHRS), as PX4 reports its EKF.
fn sensors(sensing: bool) -> MavSysStatusSensor {
    let all = MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_ACCEL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_MAG
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_YAW_POSITION
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
        | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_BATTERY
        | MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK;
    if sensing {
        all | MavSysStatusSensor::MAV_SYS_STATUS_AHRS
    } else {
        all
    }
}

/// What the sensors and the estimator make unhealthy: a sensor with a failure in force (OFF,
/// STUCK, WRONG, DRIFT: QGroundControl's indicators show the truth of the simulation), a GPS
/// without a current 3D fix; the AHRS until the attitude is aligned (tilt and heading) and
/// while the IMU gives nothing; the position and altitude control while the estimate has no
/// horizontal aiding or no height source.
pub(super) fn sensing_faults(sensing: &Sensing, now_us: u64) -> MavSysStatusSensor {
    use MavSysStatusSensor as S;
    let failed = |u: Unit| sensing.sensors.failure(u) != Failure::Ok;
    let mut faults = S::empty();
    for (unit, bit) in [
        (Unit::Gyro, S::MAV_SYS_STATUS_SENSOR_3D_GYRO),
        (Unit::Accel, S::MAV_SYS_STATUS_SENSOR_3D_ACCEL),
        (Unit::Mag, S::MAV_SYS_STATUS_SENSOR_3D_MAG),
        (Unit::Baro, S::MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
        (Unit::Gps, S::MAV_SYS_STATUS_SENSOR_GPS),
    ] {
        if failed(unit) {
            faults |= bit;
        }
    }
    let fix = sensing
        .latest()
        .gps
        .is_some_and(|g| g.fix_type == FixType::Fix3D && fresh(g.time_us, now_us));
    if !fix {
        faults |= S::MAV_SYS_STATUS_SENSOR_GPS;
    }
    let st = sensing.estimator.status();
    if !(st.initialised && st.imu_ok && st.tilt_aligned && st.yaw_aligned) {
        faults |= S::MAV_SYS_STATUS_AHRS;
    }
    if !st.gps_fused {
        faults |= S::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL;
    }
    if st.height_ref.is_none() {
        faults |= S::MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL;
    }
    faults
}

/// The healthy sensors and subsystems: all but what an injected failure broke or the
/// estimator cannot give, and the pre-arm checks when they fail.
fn health(ap: &Autopilot) -> MavSysStatusSensor {
    let f = ap.failures();
    let sensing = ap.flight().sensing();
    let mut h = sensors(sensing.is_some()) | MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE;
    if let Some(s) = sensing {
        h -= sensing_faults(s, time_usec(ap));
    }
    if f.gps_off {
        h -= MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_GPS
            | MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL;
    }
    if f.motor_off.iter().any(|&off| off) {
        h -= MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    }
    // Healthy when the vehicle would arm now (and always once armed), as QGroundControl's
    // "Ready to fly" reads it.
    if !ap.armed() && ap.prearm_check().is_err() {
        h -= MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK;
    }
    h
}

fn sys_status(src: &Sources<'_>) -> Option<MavMessage> {
    let bat = src.ap.battery();
    let present = sensors(src.ap.flight().sensing().is_some());
    Some(MavMessage::SYS_STATUS(SYS_STATUS_DATA {
        onboard_control_sensors_present: present,
        onboard_control_sensors_enabled: present,
        // GEOFENCE healthy (not breached) although no fence is "present": MAVProxy's fence
        // module starts out "healthy" and announces "fence breach" on the first SYS_STATUS
        // that lacks this health bit (mavproxy_fence.py handle_sys_status).
        onboard_control_sensors_health: health(src.ap),
        load: 100,
        voltage_battery: (bat.voltage_v() * 1000.0).round() as u16,
        current_battery: (bat.current_a() * 100.0).round() as i16,
        battery_remaining: (bat.remaining() * 100.0).round() as i8,
        ..Default::default()
    }))
}

fn system_time(src: &Sources<'_>) -> Option<MavMessage> {
    Some(MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
        time_unix_usec: src.unix_start_us + time_usec(src.ap),
        time_boot_ms: time_boot_ms(src.ap),
    }))
}

fn battery_status(src: &Sources<'_>) -> Option<MavMessage> {
    let (ap, bat) = (src.ap, src.ap.battery());
    let cells = bat.cells().min(10) as usize;
    let mut voltages = [u16::MAX; 10];
    for v in voltages.iter_mut().take(cells) {
        *v = (bat.cell_voltage_v() * 1000.0).round() as u16;
    }
    let (left, p) = (bat.remaining(), ap.params());
    let charge_state = if left <= p.bat_emergen_thr {
        MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_EMERGENCY
    } else if left <= p.bat_crit_thr {
        MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_CRITICAL
    } else if left <= p.bat_low_thr {
        MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_LOW
    } else {
        MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_OK
    };
    Some(MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
        current_consumed: bat.consumed_mah().round() as i32,
        energy_consumed: -1,
        temperature: i16::MAX,
        voltages,
        current_battery: (bat.current_a() * 100.0).round() as i16,
        id: 0,
        battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
        mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
        battery_remaining: (bat.remaining() * 100.0).round() as i8,
        time_remaining: 0,
        charge_state,
        voltages_ext: [0; 4],
        mode: MavBatteryMode::MAV_BATTERY_MODE_UNKNOWN,
        fault_bitmask: MavBatteryFault::empty(),
    }))
}

/// EXTENDED_SYS_STATE: the landed state.
pub fn extended_sys_state(ap: &Autopilot) -> MavMessage {
    MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
        vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
        landed_state: match ap.landed_state() {
            LandedState::OnGround => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
            LandedState::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
            LandedState::InAir => MavLandedState::MAV_LANDED_STATE_IN_AIR,
            LandedState::Landing => MavLandedState::MAV_LANDED_STATE_LANDING,
        },
    })
}

/// STATUSTEXT for an event: one message when the text fits the 50-byte field, otherwise
/// chunks sharing the non-zero `id`, the last one NUL-terminated (MAVLink 2 multi-chunk).
pub fn statustext(severity: Severity, text: &str, id: u16) -> Vec<MavMessage> {
    let severity = match severity {
        Severity::Emergency => MavSeverity::MAV_SEVERITY_EMERGENCY,
        Severity::Critical => MavSeverity::MAV_SEVERITY_CRITICAL,
        Severity::Error => MavSeverity::MAV_SEVERITY_ERROR,
        Severity::Warning => MavSeverity::MAV_SEVERITY_WARNING,
        Severity::Notice => MavSeverity::MAV_SEVERITY_NOTICE,
        Severity::Info => MavSeverity::MAV_SEVERITY_INFO,
    };
    // In ASCII: pymavlink, MAVProxy and most ground stations read the 50 bytes as ASCII and
    // show any other character's bytes as garbage (± would come out as two of them).
    let ascii = deunicode::deunicode(text);
    // Cut on character boundaries into pieces of at most 50 bytes.
    let mut pieces: Vec<&str> = Vec::new();
    let mut rest = ascii.as_str();
    while !rest.is_empty() {
        let mut end = rest.len().min(50);
        while !rest.is_char_boundary(end) {
            end -= 1;
        }
        pieces.push(&rest[..end]);
        rest = &rest[end..];
    }
    let single = pieces.len() <= 1 && ascii.len() < 50;
    if !single && pieces.last().is_some_and(|p| p.len() == 50) {
        pieces.push("");
    }
    if pieces.is_empty() {
        pieces.push("");
    }
    pieces
        .iter()
        .enumerate()
        .map(|(k, piece)| {
            let mut bytes = [0u8; 50];
            bytes[..piece.len()].copy_from_slice(piece.as_bytes());
            MavMessage::STATUSTEXT(STATUSTEXT_DATA {
                severity,
                text: bytes.into(),
                id: if single { 0 } else { id.max(1) },
                chunk_seq: k as u8,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_texts_go_out_in_ascii() {
        let parts = statustext(Severity::Info, "EP1 0.500 m beyond ±0.150 m; motors 1…4", 5);
        let MavMessage::STATUSTEXT(t) = &parts[0] else {
            panic!()
        };
        let text = t.text.to_str().unwrap();
        assert_eq!(text, "EP1 0.500 m beyond +-0.150 m; motors 1...4");
    }

    #[test]
    fn long_status_texts_are_chunked_and_short_ones_are_not() {
        assert_eq!(statustext(Severity::Info, "Armed", 3).len(), 1);
        let long = "x".repeat(120);
        let parts = statustext(Severity::Info, &long, 3);
        assert_eq!(parts.len(), 3);
        for (k, m) in parts.iter().enumerate() {
            let MavMessage::STATUSTEXT(t) = m else {
                panic!()
            };
            assert_eq!((t.id, t.chunk_seq as usize), (3, k));
        }
        // Exactly 50 bytes: one full chunk plus an empty terminator.
        assert_eq!(statustext(Severity::Info, &"y".repeat(50), 4).len(), 2);
    }
}
