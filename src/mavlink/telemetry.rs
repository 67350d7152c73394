//! Telemetry: the streams a vehicle sends without being asked, their per-link rates, and the
//! builders that turn the vehicle's state into MAVLink messages (wire units happen here).

use super::dialect::mavlink_core::MessageData;
use super::dialect::*;
use super::mode::px4_custom_mode;
use crate::control::PlateMode as DomainPlateMode;
use crate::vehicle::px4_mode::px4_mode;
use crate::vehicle::{Autopilot, FlightMode, LandedState, Severity};

/// A message the vehicle can stream, with its default rate (0 = off until asked).
#[derive(Clone, Copy, Debug)]
pub struct Stream {
    /// MAVLink message id.
    pub id: u32,
    /// Default rate, Hz.
    pub default_hz: f64,
}

/// Every streamable message. Ids outside this table cannot be streamed.
pub const STREAMS: &[Stream] = &[
    Stream {
        id: HEARTBEAT_DATA::ID,
        default_hz: 1.0,
    }, // HEARTBEAT
    Stream {
        id: SYS_STATUS_DATA::ID,
        default_hz: 2.0,
    }, // SYS_STATUS
    Stream {
        id: SYSTEM_TIME_DATA::ID,
        default_hz: 1.0,
    }, // SYSTEM_TIME
    Stream {
        id: GPS_RAW_INT_DATA::ID,
        default_hz: 5.0,
    }, // GPS_RAW_INT
    Stream {
        id: ATTITUDE_DATA::ID,
        default_hz: 50.0,
    }, // ATTITUDE
    Stream {
        id: ATTITUDE_QUATERNION_DATA::ID,
        default_hz: 50.0,
    }, // ATTITUDE_QUATERNION
    Stream {
        id: LOCAL_POSITION_NED_DATA::ID,
        default_hz: 30.0,
    }, // LOCAL_POSITION_NED
    Stream {
        id: GLOBAL_POSITION_INT_DATA::ID,
        default_hz: 30.0,
    }, // GLOBAL_POSITION_INT
    Stream {
        id: SERVO_OUTPUT_RAW_DATA::ID,
        default_hz: 10.0,
    }, // SERVO_OUTPUT_RAW
    Stream {
        id: MISSION_CURRENT_DATA::ID,
        default_hz: 1.0,
    }, // MISSION_CURRENT
    Stream {
        id: VFR_HUD_DATA::ID,
        default_hz: 4.0,
    }, // VFR_HUD
    Stream {
        id: ALTITUDE_DATA::ID,
        default_hz: 10.0,
    }, // ALTITUDE
    Stream {
        id: BATTERY_STATUS_DATA::ID,
        default_hz: 1.0,
    }, // BATTERY_STATUS
    Stream {
        id: HOME_POSITION_DATA::ID,
        default_hz: 0.5,
    }, // HOME_POSITION
    Stream {
        id: EXTENDED_SYS_STATE_DATA::ID,
        default_hz: 1.0,
    }, // EXTENDED_SYS_STATE
    Stream {
        id: PLATE_STATUS_DATA::ID,
        default_hz: 10.0,
    }, // PLATE_STATUS
    Stream {
        id: ORBIT_EXECUTION_STATUS_DATA::ID,
        default_hz: 2.0,
    }, // ORBIT_EXECUTION_STATUS, only while orbiting (as PX4)
    Stream {
        id: RC_CHANNELS_DATA::ID,
        default_hz: 0.0,
    }, // RC_CHANNELS
    Stream {
        id: HIGHRES_IMU_DATA::ID,
        default_hz: 0.0,
    }, // HIGHRES_IMU
    Stream {
        id: ODOMETRY_DATA::ID,
        default_hz: 0.0,
    }, // ODOMETRY
    Stream {
        id: CURRENT_MODE_DATA::ID,
        default_hz: 0.0,
    }, // CURRENT_MODE
];

/// Index of message `id` in [`STREAMS`].
pub fn stream_index(id: u32) -> Option<usize> {
    STREAMS.iter().position(|s| s.id == id)
}

/// One link's schedule: the interval of each stream and when it is next due (sim time).
#[derive(Clone, Debug)]
pub struct Schedule {
    interval_s: Vec<Option<f64>>,
    next_due_s: Vec<f64>,
    /// The earliest `next_due_s` of a stream that is on (infinite when none is): most steps
    /// come before it and need not look at each stream.
    earliest_due_s: f64,
}

impl Default for Schedule {
    fn default() -> Self {
        let mut s = Schedule {
            interval_s: STREAMS
                .iter()
                .map(|s| (s.default_hz > 0.0).then(|| 1.0 / s.default_hz))
                .collect(),
            next_due_s: vec![0.0; STREAMS.len()],
            earliest_due_s: 0.0,
        };
        s.find_earliest();
        s
    }
}

impl Schedule {
    /// A schedule with every stream off: replies and events only (the web view's link).
    pub fn silent() -> Schedule {
        let mut s = Schedule::default();
        s.interval_s.iter_mut().for_each(|iv| *iv = None);
        s.find_earliest();
        s
    }

    /// Sets stream `index` to `interval_s` (None = off), due at once.
    pub fn set_interval(&mut self, index: usize, interval_s: Option<f64>, now_s: f64) {
        self.interval_s[index] = interval_s;
        self.next_due_s[index] = now_s;
        self.find_earliest();
    }

    fn find_earliest(&mut self) {
        self.earliest_due_s = self
            .interval_s
            .iter()
            .zip(&self.next_due_s)
            .filter(|(iv, _)| iv.is_some())
            .fold(f64::INFINITY, |t, (_, &due)| t.min(due));
    }

    /// Resets stream `index` to its default rate.
    pub fn set_default(&mut self, index: usize, now_s: f64) {
        let hz = STREAMS[index].default_hz;
        self.set_interval(index, (hz > 0.0).then(|| 1.0 / hz), now_s);
    }

    /// The interval of stream `index`, s (None = off).
    pub fn interval(&self, index: usize) -> Option<f64> {
        self.interval_s[index]
    }

    /// Calls `f` with the id of every stream due at `now_s` and reschedules it. A stream
    /// that fell behind by more than one interval is not bursted: it resumes from now.
    pub fn due(&mut self, now_s: f64, mut f: impl FnMut(u32)) {
        if now_s + 1e-9 < self.earliest_due_s {
            return;
        }
        for (i, s) in STREAMS.iter().enumerate() {
            let Some(iv) = self.interval_s[i] else {
                continue;
            };
            if now_s + 1e-9 >= self.next_due_s[i] {
                f(s.id);
                let next = self.next_due_s[i] + iv;
                self.next_due_s[i] = if next <= now_s { now_s + iv } else { next };
            }
        }
        self.find_earliest();
    }
}

/// Milliseconds since boot, as the 32-bit wire field.
pub fn time_boot_ms(ap: &Autopilot) -> u32 {
    (ap.time_s() * 1000.0).round() as u32
}

fn time_usec(ap: &Autopilot) -> u64 {
    (ap.time_s() * 1e6).round() as u64
}

fn deg_e7(deg: f64) -> i32 {
    (deg * 1e7).round() as i32
}

fn mm(m: f64) -> i32 {
    (m * 1000.0).round() as i32
}

fn cm_s(v: f64) -> i16 {
    (v * 100.0).round().clamp(-32767.0, 32767.0) as i16
}

/// Heading in centidegrees 0…35999.
fn cdeg_heading(yaw: f64) -> u16 {
    (yaw.to_degrees().rem_euclid(360.0) * 100.0).round() as u16 % 36000
}

/// The mode flags of the HEARTBEAT, as PX4 sets them for a multicopter in each mode
/// (`get_mavlink_navigation_mode`; the kind of each mode is in the mode table).
pub fn base_mode(ap: &Autopilot) -> MavModeFlag {
    let mut m = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mode_flags(ap.mode());
    if ap.armed() {
        m |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    m
}

/// The flags that say what kind of mode `mode` is.
fn mode_flags(mode: FlightMode) -> MavModeFlag {
    let kind = px4_mode(mode).kind;
    let mut flags = MavModeFlag::empty();
    for (on, flag) in [
        (
            kind.manual_input,
            MavModeFlag::MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
        ),
        (
            kind.stabilized,
            MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED,
        ),
        (kind.guided, MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED),
        (kind.auto, MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED),
    ] {
        if on {
            flags |= flag;
        }
    }
    flags
}

/// HEARTBEAT: PX4 identity, mode and state.
pub fn heartbeat(ap: &Autopilot) -> MavMessage {
    let system_status = if ap.diverged().is_some() {
        MavState::MAV_STATE_EMERGENCY
    } else if ap.in_failsafe() || !ap.failures().none() {
        MavState::MAV_STATE_CRITICAL
    } else if ap.armed() {
        MavState::MAV_STATE_ACTIVE
    } else {
        MavState::MAV_STATE_STANDBY
    };
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: px4_custom_mode(ap.mode()),
        mavtype: MavType::MAV_TYPE_QUADROTOR,
        autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: base_mode(ap),
        system_status,
        mavlink_version: 3,
    })
}

fn sensors() -> MavSysStatusSensor {
    MavSysStatusSensor::MAV_SYS_STATUS_SENSOR_3D_GYRO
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
        | MavSysStatusSensor::MAV_SYS_STATUS_PREARM_CHECK
}

/// The healthy sensors and subsystems: all but what an injected failure broke, and the
/// pre-arm checks when they fail.
fn health(ap: &Autopilot) -> MavSysStatusSensor {
    let f = ap.failures();
    let mut h = sensors() | MavSysStatusSensor::MAV_SYS_STATUS_GEOFENCE;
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

fn build(id: u32, ap: &Autopilot, mission: &MissionSummary) -> Option<MavMessage> {
    let s = ap.state();
    let (roll, pitch, yaw) = s.euler();
    let geo = ap.position_geo();
    let bat = ap.battery();
    Some(match id {
        HEARTBEAT_DATA::ID => heartbeat(ap),
        SYS_STATUS_DATA::ID => MavMessage::SYS_STATUS(SYS_STATUS_DATA {
            onboard_control_sensors_present: sensors(),
            onboard_control_sensors_enabled: sensors(),
            // GEOFENCE healthy (not breached) although no fence is "present": MAVProxy's fence
            // module starts out "healthy" and announces "fence breach" on the first SYS_STATUS
            // that lacks this health bit (mavproxy_fence.py handle_sys_status).
            onboard_control_sensors_health: health(ap),
            load: 100,
            voltage_battery: (bat.voltage_v() * 1000.0).round() as u16,
            current_battery: (bat.current_a() * 100.0).round() as i16,
            battery_remaining: (bat.remaining() * 100.0).round() as i8,
            ..Default::default()
        }),
        SYSTEM_TIME_DATA::ID => MavMessage::SYSTEM_TIME(SYSTEM_TIME_DATA {
            time_unix_usec: mission.unix_start_us + time_usec(ap),
            time_boot_ms: time_boot_ms(ap),
        }),
        // Without a position fix there is no position estimate to publish (as PX4).
        LOCAL_POSITION_NED_DATA::ID | GLOBAL_POSITION_INT_DATA::ID if !ap.has_position() => {
            return None;
        }
        GPS_RAW_INT_DATA::ID if !ap.has_position() => MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
            time_usec: time_usec(ap),
            eph: u16::MAX,
            epv: u16::MAX,
            vel: u16::MAX,
            cog: u16::MAX,
            fix_type: GpsFixType::GPS_FIX_TYPE_NO_FIX,
            satellites_visible: 0,
            ..Default::default()
        }),
        GPS_RAW_INT_DATA::ID => MavMessage::GPS_RAW_INT(GPS_RAW_INT_DATA {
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
        }),
        ATTITUDE_DATA::ID => MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: time_boot_ms(ap),
            roll: roll as f32,
            pitch: pitch as f32,
            yaw: yaw as f32,
            rollspeed: s.omega_frd.x as f32,
            pitchspeed: s.omega_frd.y as f32,
            yawspeed: s.omega_frd.z as f32,
        }),
        ATTITUDE_QUATERNION_DATA::ID => MavMessage::ATTITUDE_QUATERNION(ATTITUDE_QUATERNION_DATA {
            time_boot_ms: time_boot_ms(ap),
            q1: s.attitude.w as f32,
            q2: s.attitude.i as f32,
            q3: s.attitude.j as f32,
            q4: s.attitude.k as f32,
            rollspeed: s.omega_frd.x as f32,
            pitchspeed: s.omega_frd.y as f32,
            yawspeed: s.omega_frd.z as f32,
            repr_offset_q: [0.0; 4],
        }),
        LOCAL_POSITION_NED_DATA::ID => MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: time_boot_ms(ap),
            x: s.pos_ned.x as f32,
            y: s.pos_ned.y as f32,
            z: s.pos_ned.z as f32,
            vx: s.vel_ned.x as f32,
            vy: s.vel_ned.y as f32,
            vz: s.vel_ned.z as f32,
        }),
        GLOBAL_POSITION_INT_DATA::ID => MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: time_boot_ms(ap),
            lat: deg_e7(geo.lat_deg),
            lon: deg_e7(geo.lon_deg),
            alt: mm(geo.alt_amsl_m),
            relative_alt: mm(ap.alt_above_home_m()),
            vx: cm_s(s.vel_ned.x),
            vy: cm_s(s.vel_ned.y),
            vz: cm_s(s.vel_ned.z),
            hdg: cdeg_heading(yaw),
        }),
        SERVO_OUTPUT_RAW_DATA::ID => {
            let max = ap.params().thrust_max.max(1e-6);
            let pwm = |t: f64| (1000.0 + 1000.0 * (t / max).clamp(0.0, 1.0)).round() as u16;
            let t = s.thrust_n;
            MavMessage::SERVO_OUTPUT_RAW(SERVO_OUTPUT_RAW_DATA {
                time_usec: time_usec(ap) as u32,
                servo1_raw: pwm(t[0]),
                servo2_raw: pwm(t[1]),
                servo3_raw: pwm(t[2]),
                servo4_raw: pwm(t[3]),
                ..Default::default()
            })
        }
        MISSION_CURRENT_DATA::ID => MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq: mission.current,
            // "UINT16_MAX if no mission is present" (0 would mean "not supported").
            total: if mission.total == 0 {
                u16::MAX
            } else {
                mission.total
            },
            mission_state: mission.state,
            mission_mode: u8::from(
                ap.mode() == FlightMode::Auto(crate::vehicle::AutoMode::Mission),
            ),
            mission_id: mission.mission_id,
            fence_id: mission.fence_id,
            rally_points_id: mission.rally_id,
        }),
        VFR_HUD_DATA::ID => MavMessage::VFR_HUD(VFR_HUD_DATA {
            airspeed: s.vel_ned.norm() as f32,
            groundspeed: s.vel_ned.xy().norm() as f32,
            alt: geo.alt_amsl_m as f32,
            climb: -s.vel_ned.z as f32,
            heading: (yaw.to_degrees().rem_euclid(360.0)).round() as i16 % 360,
            throttle: (s.thrust_n.iter().sum::<f64>() / (4.0 * ap.params().thrust_max.max(1e-6))
                * 100.0)
                .round() as u16,
        }),
        ALTITUDE_DATA::ID => MavMessage::ALTITUDE(ALTITUDE_DATA {
            time_usec: time_usec(ap),
            altitude_monotonic: geo.alt_amsl_m as f32,
            altitude_amsl: geo.alt_amsl_m as f32,
            altitude_local: -s.pos_ned.z as f32,
            altitude_relative: ap.alt_above_home_m() as f32,
            altitude_terrain: f32::NAN,
            bottom_clearance: -s.pos_ned.z as f32,
        }),
        BATTERY_STATUS_DATA::ID => {
            let cells = bat.cells().min(10) as usize;
            let mut voltages = [u16::MAX; 10];
            for v in voltages.iter_mut().take(cells) {
                *v = (bat.cell_voltage_v() * 1000.0).round() as u16;
            }
            MavMessage::BATTERY_STATUS(BATTERY_STATUS_DATA {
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
                charge_state: {
                    let (left, p) = (bat.remaining(), ap.params());
                    if left <= p.bat_emergen_thr {
                        MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_EMERGENCY
                    } else if left <= p.bat_crit_thr {
                        MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_CRITICAL
                    } else if left <= p.bat_low_thr {
                        MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_LOW
                    } else {
                        MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_OK
                    }
                },
                voltages_ext: [0; 4],
                mode: MavBatteryMode::MAV_BATTERY_MODE_UNKNOWN,
                fault_bitmask: MavBatteryFault::empty(),
            })
        }
        HOME_POSITION_DATA::ID => home_position(ap),
        EXTENDED_SYS_STATE_DATA::ID => MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
            vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
            landed_state: match ap.landed_state() {
                LandedState::OnGround => MavLandedState::MAV_LANDED_STATE_ON_GROUND,
                LandedState::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
                LandedState::InAir => MavLandedState::MAV_LANDED_STATE_IN_AIR,
                LandedState::Landing => MavLandedState::MAV_LANDED_STATE_LANDING,
            },
        }),
        PLATE_STATUS_DATA::ID => plate_status(ap),
        RC_CHANNELS_DATA::ID => MavMessage::RC_CHANNELS(RC_CHANNELS_DATA {
            time_boot_ms: time_boot_ms(ap),
            chancount: 0,
            rssi: u8::MAX,
            ..Default::default()
        }),
        HIGHRES_IMU_DATA::ID => {
            let f = s.attitude.inverse()
                * (s.accel_ned - nalgebra::Vector3::new(0.0, 0.0, ap.params().gravity));
            MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
                time_usec: time_usec(ap),
                xacc: f.x as f32,
                yacc: f.y as f32,
                zacc: f.z as f32,
                xgyro: s.omega_frd.x as f32,
                ygyro: s.omega_frd.y as f32,
                zgyro: s.omega_frd.z as f32,
                abs_pressure: 1013.25,
                pressure_alt: geo.alt_amsl_m as f32,
                temperature: 20.0,
                fields_updated: HighresImuUpdatedFlags::all(),
                ..Default::default()
            })
        }
        ODOMETRY_DATA::ID => MavMessage::ODOMETRY(ODOMETRY_DATA {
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
            vx: s.vel_ned.x as f32,
            vy: s.vel_ned.y as f32,
            vz: s.vel_ned.z as f32,
            rollspeed: s.omega_frd.x as f32,
            pitchspeed: s.omega_frd.y as f32,
            yawspeed: s.omega_frd.z as f32,
            pose_covariance: [f32::NAN; 21],
            velocity_covariance: [f32::NAN; 21],
            frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
            child_frame_id: MavFrame::MAV_FRAME_LOCAL_NED,
            ..Default::default()
        }),
        ORBIT_EXECUTION_STATUS_DATA::ID => {
            let o = ap.orbit()?;
            let center = ap.local_frame().to_geo(&o.center_ned());
            MavMessage::ORBIT_EXECUTION_STATUS(ORBIT_EXECUTION_STATUS_DATA {
                time_usec: time_usec(ap),
                radius: o.signed_radius_m() as f32,
                x: deg_e7(center.lat_deg),
                y: deg_e7(center.lon_deg),
                z: center.alt_amsl_m as f32,
                frame: MavFrame::MAV_FRAME_GLOBAL,
            })
        }
        CURRENT_MODE_DATA::ID => MavMessage::CURRENT_MODE(CURRENT_MODE_DATA {
            custom_mode: px4_custom_mode(ap.mode()),
            intended_custom_mode: px4_custom_mode(ap.mode()),
            standard_mode: standard_mode(ap.mode()),
        }),
        _ => return None,
    })
}

/// What MISSION_CURRENT reports; filled in by the mission service.
#[derive(Clone, Copy, Debug)]
pub struct MissionSummary {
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
    /// Unix time at boot, µs (for SYSTEM_TIME).
    pub unix_start_us: u64,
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

/// Builds message `id` from the vehicle's state, if it is one the vehicle can produce.
pub fn message(id: u32, ap: &Autopilot, mission: &MissionSummary) -> Option<MavMessage> {
    build(id, ap, mission)
}

/// PROTOCOL_VERSION: MAVLink 2, and 1 understood.
pub fn protocol_version() -> MavMessage {
    MavMessage::PROTOCOL_VERSION(PROTOCOL_VERSION_DATA {
        version: 200,
        min_version: 100,
        max_version: 200,
        spec_version_hash: [0; 8],
        library_version_hash: [0; 8],
    })
}

/// GPS_GLOBAL_ORIGIN: where LOCAL_POSITION_NED's origin is, the boot point.
pub fn gps_global_origin(ap: &Autopilot) -> MavMessage {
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

/// PLATE_STATUS.
pub fn plate_status(ap: &Autopilot) -> MavMessage {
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
        DomainPlateMode::Manual if stuck.iter().all(Option::is_none) => sp.pos_m,
        _ => out.plate_sp_m,
    };
    MavMessage::PLATE_STATUS(PLATE_STATUS_DATA {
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
        mode: match sp.mode {
            DomainPlateMode::Manual => PlateMode::PLATE_MODE_MANUAL,
            DomainPlateMode::Assist => PlateMode::PLATE_MODE_ASSIST,
            DomainPlateMode::Locked => PlateMode::PLATE_MODE_LOCKED,
        },
        flags,
    })
}

/// The MAVLink standard mode closest to `mode`.
pub fn standard_mode(mode: FlightMode) -> MavStandardMode {
    use crate::vehicle::AutoMode;
    match mode {
        FlightMode::PosCtl => MavStandardMode::MAV_STANDARD_MODE_POSITION_HOLD,
        FlightMode::AltCtl => MavStandardMode::MAV_STANDARD_MODE_ALTITUDE_HOLD,
        FlightMode::Orbit => MavStandardMode::MAV_STANDARD_MODE_ORBIT,
        FlightMode::Auto(AutoMode::Mission) => MavStandardMode::MAV_STANDARD_MODE_MISSION,
        FlightMode::Auto(AutoMode::Rtl) => MavStandardMode::MAV_STANDARD_MODE_SAFE_RECOVERY,
        FlightMode::Auto(AutoMode::Land) => MavStandardMode::MAV_STANDARD_MODE_LAND,
        FlightMode::Auto(AutoMode::Takeoff) => MavStandardMode::MAV_STANDARD_MODE_TAKEOFF,
        _ => MavStandardMode::MAV_STANDARD_MODE_NON_STANDARD,
    }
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
    use crate::vehicle::AutoMode;

    #[test]
    fn each_mode_has_the_flags_px4_gives_it() {
        // PX4's get_mavlink_navigation_mode for a multicopter, as numbers: MANUAL_INPUT 64,
        // STABILIZE 16, GUIDED 8, AUTO 4 (CUSTOM_MODE 1 and SAFETY_ARMED 128 come on top).
        let px4 = [
            (FlightMode::Manual, 64 | 16),
            (FlightMode::Acro, 64),
            (FlightMode::Stabilized, 64 | 16),
            (FlightMode::AltCtl, 64 | 16),
            (FlightMode::PosCtl, 64 | 16 | 8),
            (FlightMode::Offboard, 4 | 16 | 8),
            (FlightMode::Auto(AutoMode::Takeoff), 4 | 16 | 8),
            (FlightMode::Auto(AutoMode::Loiter), 4 | 16 | 8),
            (FlightMode::Auto(AutoMode::Mission), 4 | 16 | 8),
            (FlightMode::Auto(AutoMode::Rtl), 4 | 16 | 8),
            (FlightMode::Auto(AutoMode::Land), 4 | 16 | 8),
        ];
        for (mode, bits) in px4 {
            assert_eq!(mode_flags(mode).bits(), bits, "{mode:?}");
        }
    }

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

    #[test]
    fn default_schedule_sends_each_stream_at_its_rate() {
        let mut s = Schedule::default();
        let mut counts = std::collections::HashMap::new();
        for k in 0..10_000 {
            s.due(k as f64 * 1e-3, |id| *counts.entry(id).or_insert(0) += 1);
        }
        assert_eq!(counts[&0], 10);
        assert_eq!(counts[&30], 500);
        assert_eq!(counts[&32], 300);
        assert_eq!(counts[&242], 5);
        assert!(!counts.contains_key(&331));
    }

    /// Every stream checked at every call, as the schedule would do without its earliest
    /// due time: what it must agree with.
    struct EveryStream {
        interval_s: Vec<Option<f64>>,
        next_due_s: Vec<f64>,
    }

    impl EveryStream {
        fn due(&mut self, now_s: f64, out: &mut Vec<u32>) {
            for (i, s) in STREAMS.iter().enumerate() {
                if let Some(iv) = self.interval_s[i]
                    && now_s + 1e-9 >= self.next_due_s[i]
                {
                    out.push(s.id);
                    let next = self.next_due_s[i] + iv;
                    self.next_due_s[i] = if next <= now_s { now_s + iv } else { next };
                }
            }
        }
    }

    #[test]
    fn the_schedule_sends_what_checking_every_stream_at_every_step_would() {
        let mut s = Schedule::default();
        let mut every = EveryStream {
            interval_s: s.interval_s.clone(),
            next_due_s: s.next_due_s.clone(),
        };
        // Rates changed now and then, streams turned off and on, and some steps skipped.
        let mut rng = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        let (mut got, mut want) = (Vec::new(), Vec::new());
        let mut sent = 0;
        let mut k = 0u64;
        while k < 200_000 {
            let now = k as f64 * 1e-3;
            if next() % 500 == 0 {
                let i = (next() % STREAMS.len() as u64) as usize;
                let iv = match next() % 4 {
                    0 => None,
                    r => Some(1e-3 * (next() % 2000 + 1) as f64 / r as f64),
                };
                s.set_interval(i, iv, now);
                every.interval_s[i] = iv;
                every.next_due_s[i] = now;
            }
            s.due(now, |id| got.push(id));
            every.due(now, &mut want);
            assert_eq!(got, want, "at {now} s");
            sent += got.len();
            got.clear();
            want.clear();
            k += 1 + next() % 3;
        }
        assert!(sent > 10_000, "{sent}");
    }

    #[test]
    fn a_changed_interval_takes_effect_and_off_stops_it() {
        let mut s = Schedule::default();
        let i = stream_index(30).unwrap_or_default();
        s.set_interval(i, Some(0.1), 0.0);
        let mut n = 0;
        for k in 0..10_000 {
            s.due(k as f64 * 1e-3, |id| n += usize::from(id == 30));
        }
        assert_eq!(n, 100);
        s.set_interval(i, None, 10.0);
        let mut n = 0;
        for k in 10_000..11_000 {
            s.due(k as f64 * 1e-3, |id| n += usize::from(id == 30));
        }
        assert_eq!(n, 0);
    }
}
