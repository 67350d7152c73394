//! Flight logs as PX4 keeps them: one ULog file per flight (arming to disarming) under
//! `log/YYYY-MM-DD/HH_MM_SS.ulg`, with the topics Flight Review and PlotJuggler plot for a
//! PX4 multicopter, plus the plates. With the simulated sensors on (EKF2_EN = 1) the sensors'
//! samples (`sensor_combined`, `vehicle_gps_position`, `sensor_baro`, `sensor_mag`) and the
//! estimator's state (`estimator_status`, `estimator_innovations`) are logged too;
//! `vehicle_attitude` and `vehicle_local_position` carry the estimate, and
//! `vehicle_attitude_groundtruth` and `vehicle_local_position_groundtruth` the plant's truth,
//! as PX4 SITL logs them, so that a plot shows the estimator's error.
//!
//! Reads the autopilot after each step (never changes it); the bytes go to the process's one
//! writer thread ([`writer`]), so a step does no file I/O. Reads the vehicle's state and the
//! controller's setpoint types, and writes the ULog encoding ([`format`]); never MAVLink.
//!
//! Depends on: params, model, control, sensors, estimator, vehicle.

pub mod format;
pub mod writer;

use crate::control::{Horizontal, PlateMode, Vertical};
use crate::estimator::Status;
use crate::model::PlantState;
use crate::params::{DEFS, ParamValue};
use crate::sensors::FixType;
use crate::vehicle::{Autopilot, FlightMode, LandedState, Severity, StatusEvent};
use format::{Encoder, Field, Packed};
use std::path::{Path, PathBuf};
use writer::{LogFile, LogWriter};

/// How often the topics are sampled, in simulation time, Hz.
const RATE_HZ: f64 = 50.0;

/// The logged topics: PX4's names and fields (a subset of each), and svquad's plates.
const TOPICS: &[(&str, &[Field])] = &[
    (
        "vehicle_attitude",
        &[("uint64_t", "timestamp"), ("float[4]", "q")],
    ),
    (
        "vehicle_attitude_setpoint",
        &[
            ("uint64_t", "timestamp"),
            ("float", "roll_body"),
            ("float", "pitch_body"),
            ("float", "yaw_body"),
            ("float[4]", "q_d"),
            ("float[3]", "thrust_body"),
        ],
    ),
    (
        "vehicle_angular_velocity",
        &[("uint64_t", "timestamp"), ("float[3]", "xyz")],
    ),
    (
        "vehicle_local_position",
        &[
            ("uint64_t", "timestamp"),
            ("float", "x"),
            ("float", "y"),
            ("float", "z"),
            ("float", "vx"),
            ("float", "vy"),
            ("float", "vz"),
            ("float", "ax"),
            ("float", "ay"),
            ("float", "az"),
            ("float", "heading"),
            ("bool", "xy_valid"),
            ("bool", "z_valid"),
        ],
    ),
    (
        "vehicle_local_position_setpoint",
        &[
            ("uint64_t", "timestamp"),
            ("float", "x"),
            ("float", "y"),
            ("float", "z"),
            ("float", "vx"),
            ("float", "vy"),
            ("float", "vz"),
            ("float", "yaw"),
        ],
    ),
    (
        "vehicle_global_position",
        &[
            ("uint64_t", "timestamp"),
            ("double", "lat"),
            ("double", "lon"),
            ("float", "alt"),
        ],
    ),
    (
        "actuator_outputs",
        &[
            ("uint64_t", "timestamp"),
            ("uint32_t", "noutputs"),
            ("float[16]", "output"),
        ],
    ),
    (
        "actuator_motors",
        &[("uint64_t", "timestamp"), ("float[12]", "control")],
    ),
    (
        "battery_status",
        &[
            ("uint64_t", "timestamp"),
            ("float", "voltage_v"),
            ("float", "current_a"),
            ("float", "discharged_mah"),
            ("float", "remaining"),
            ("bool", "connected"),
        ],
    ),
    (
        "vehicle_status",
        &[
            ("uint64_t", "timestamp"),
            ("uint8_t", "nav_state"),
            ("uint8_t", "arming_state"),
            ("bool", "failsafe"),
        ],
    ),
    (
        "vehicle_land_detected",
        &[
            ("uint64_t", "timestamp"),
            ("bool", "landed"),
            ("bool", "maybe_landed"),
            ("bool", "ground_contact"),
        ],
    ),
    (
        "plate_status",
        &[
            ("uint64_t", "timestamp"),
            ("float", "ep1_pos"),
            ("float", "ep2_pos"),
            ("float", "ep1_vel"),
            ("float", "ep2_vel"),
            ("float", "ep1_setpoint"),
            ("float", "ep2_setpoint"),
            ("float", "ep1_force"),
            ("float", "ep2_force"),
            ("float", "com_x"),
            ("float", "com_y"),
            ("float", "ixx"),
            ("float", "iyy"),
            ("float", "izz"),
            ("uint8_t", "mode"),
        ],
    ),
    (
        "vehicle_attitude_groundtruth",
        &[("uint64_t", "timestamp"), ("float[4]", "q")],
    ),
    ("vehicle_local_position_groundtruth", LOCAL_POSITION),
];

/// vehicle_local_position's fields (and its ground truth's).
const LOCAL_POSITION: &[Field] = &[
    ("uint64_t", "timestamp"),
    ("float", "x"),
    ("float", "y"),
    ("float", "z"),
    ("float", "vx"),
    ("float", "vy"),
    ("float", "vz"),
    ("float", "ax"),
    ("float", "ay"),
    ("float", "az"),
    ("float", "heading"),
    ("bool", "xy_valid"),
    ("bool", "z_valid"),
];

/// The topics of the simulated sensors and the estimator, logged when the vehicle has them
/// (EKF2_EN = 1): PX4's names and fields (a subset of each).
const SENSING_TOPICS: &[(&str, &[Field])] = &[
    (
        "sensor_combined",
        &[
            ("uint64_t", "timestamp"),
            ("float[3]", "gyro_rad"),
            ("uint32_t", "gyro_integral_dt"),
            ("float[3]", "accelerometer_m_s2"),
            ("uint32_t", "accelerometer_integral_dt"),
        ],
    ),
    (
        "vehicle_gps_position",
        &[
            ("uint64_t", "timestamp"),
            ("double", "latitude_deg"),
            ("double", "longitude_deg"),
            ("double", "altitude_msl_m"),
            ("float", "eph"),
            ("float", "epv"),
            ("float", "hdop"),
            ("float", "vel_m_s"),
            ("float", "vel_n_m_s"),
            ("float", "vel_e_m_s"),
            ("float", "vel_d_m_s"),
            ("uint8_t", "fix_type"),
            ("uint8_t", "satellites_used"),
        ],
    ),
    (
        "sensor_baro",
        &[
            ("uint64_t", "timestamp"),
            ("float", "pressure"),
            ("float", "temperature"),
        ],
    ),
    (
        "sensor_mag",
        &[
            ("uint64_t", "timestamp"),
            ("float", "x"),
            ("float", "y"),
            ("float", "z"),
        ],
    ),
    (
        "estimator_status",
        &[
            ("uint64_t", "timestamp"),
            ("uint64_t", "control_mode_flags"),
            ("float", "pos_horiz_accuracy"),
            ("float", "pos_vert_accuracy"),
            ("float", "mag_test_ratio"),
            ("float", "vel_test_ratio"),
            ("float", "pos_test_ratio"),
            ("float", "hgt_test_ratio"),
            ("uint8_t", "reset_count_vel_ne"),
            ("uint8_t", "reset_count_pos_ne"),
            ("uint8_t", "reset_count_pos_d"),
            ("uint8_t", "reset_count_quat"),
            ("float[3]", "gyro_bias"),
            ("float[3]", "accel_bias"),
        ],
    ),
    (
        "estimator_innovations",
        &[
            ("uint64_t", "timestamp"),
            ("float[2]", "gps_hvel"),
            ("float", "gps_vvel"),
            ("float[2]", "gps_hpos"),
            ("float", "gps_vpos"),
            ("float", "baro_vpos"),
            ("float", "heading"),
        ],
    ),
];

/// EKF2's control status bits (estimator_status's control_mode_flags) that svquad's
/// estimator has.
fn control_mode_flags(st: &Status, in_air: bool) -> u64 {
    [
        (0, st.tilt_aligned),
        (1, st.yaw_aligned),
        (2, st.gps_fused),
        (4, st.mag_hdg_fused),
        (7, in_air),
        (9, st.baro_hgt_fused),
        (11, st.gps_hgt_fused),
        (29, st.dead_reckoning),
        (32, st.fake_pos_fused),
    ]
    .iter()
    .filter(|(_, on)| *on)
    .fold(0, |flags, (bit, _)| flags | 1 << bit)
}

/// vehicle_local_position's sample of `s`.
fn local_position(t_us: u64, s: &PlantState, xy_valid: bool) -> Vec<u8> {
    let (_, _, yaw) = s.euler();
    Packed::at(t_us)
        .f32(s.pos_ned.x)
        .f32(s.pos_ned.y)
        .f32(s.pos_ned.z)
        .f32(s.vel_ned.x)
        .f32(s.vel_ned.y)
        .f32(s.vel_ned.z)
        .f32(s.accel_ned.x)
        .f32(s.accel_ned.y)
        .f32(s.accel_ned.z)
        .f32(yaw)
        .u8(u8::from(xy_valid))
        .u8(1)
        .0
}

/// The samples of the sensing topics at this step, in [`SENSING_TOPICS`]' order: each
/// sensor's latest sample (its own timestamp), the estimator's status now.
fn sensing_samples(ap: &Autopilot, t_us: u64) -> Option<Vec<Vec<u8>>> {
    let sensing = ap.flight().sensing()?;
    let latest = sensing.latest();
    let nan3 = [f64::NAN; 3];
    let imu = latest.imu;
    let us = |dt_s: f64| (dt_s * 1e6).round() as u32;
    let combined = Packed::at(imu.map_or(t_us, |i| i.time_us))
        .f32s(
            imu.and_then(|i| i.gyro_rad_s)
                .as_ref()
                .map_or(&nan3[..], |g| g.as_slice()),
        )
        .u32(imu.map_or(0, |i| us(i.dt_s)))
        .f32s(
            imu.and_then(|i| i.accel_m_s2)
                .as_ref()
                .map_or(&nan3[..], |a| a.as_slice()),
        )
        .u32(imu.map_or(0, |i| us(i.dt_s)));
    let gps = match latest.gps {
        Some(g) => Packed::at(g.time_us)
            .f64(g.lat_deg)
            .f64(g.lon_deg)
            .f64(g.alt_amsl_m)
            .f32(g.eph_m)
            .f32(g.epv_m)
            .f32(g.hdop)
            .f32(g.vel_ned.xy().norm())
            .f32s(g.vel_ned.as_slice())
            // PX4's fix_type: 0 none, 3 a 3D fix.
            .u8(match g.fix_type {
                FixType::NoFix => 0,
                FixType::Fix3D => 3,
            })
            .u8(g.satellites_used),
        None => Packed::at(t_us)
            .f64(f64::NAN)
            .f64(f64::NAN)
            .f64(f64::NAN)
            .f32s(&[f64::NAN; 7])
            .u8(0)
            .u8(0),
    };
    let baro = match latest.baro {
        Some(b) => Packed::at(b.time_us)
            .f32(b.pressure_pa)
            .f32(b.temperature_c),
        None => Packed::at(t_us).f32(f64::NAN).f32(f64::NAN),
    };
    let mag = match latest.mag {
        Some(m) => Packed::at(m.time_us).f32s(m.field_gauss.as_slice()),
        None => Packed::at(t_us).f32s(&nan3),
    };
    let st = sensing.estimator.status();
    let e = sensing.estimator.estimate();
    let r = st.resets;
    let count = |n: u32| n.min(255) as u8;
    let status = Packed::at(t_us)
        .u64(control_mode_flags(
            st,
            ap.landed_state() != LandedState::OnGround,
        ))
        .f32(st.pos_horiz_accuracy_m)
        .f32(st.pos_vert_accuracy_m)
        .f32(st.test_ratios.mag)
        .f32(st.test_ratios.vel)
        .f32(st.test_ratios.pos_horiz)
        .f32(st.test_ratios.pos_vert)
        .u8(count(r.vel))
        .u8(count(r.pos_horiz))
        .u8(count(r.pos_vert))
        .u8(count(r.yaw))
        .f32s(e.gyro_bias.as_slice())
        .f32s(e.accel_bias.as_slice());
    let i = st.innovations;
    let innovations = Packed::at(t_us)
        .f32(i.gps_vel.x)
        .f32(i.gps_vel.y)
        .f32(i.gps_vel.z)
        .f32(i.gps_pos.x)
        .f32(i.gps_pos.y)
        .f32(i.gps_pos.z)
        .f32(i.baro_hgt)
        .f32(i.heading);
    Some(vec![
        combined.0,
        gps.0,
        baro.0,
        mag.0,
        status.0,
        innovations.0,
    ])
}

/// PX4's vehicle_status nav_state of `mode`.
fn nav_state(mode: FlightMode) -> u8 {
    crate::vehicle::px4_mode::px4_mode(mode).nav_state
}

/// The syslog level PX4 logs a STATUSTEXT of `severity` at.
fn level(severity: Severity) -> u8 {
    match severity {
        Severity::Emergency => 0,
        Severity::Critical => 2,
        Severity::Error => 3,
        Severity::Warning => 4,
        Severity::Notice => 5,
        Severity::Info => 6,
    }
}

/// The samples of every topic at this step, in [`TOPICS`]' order.
fn samples(ap: &Autopilot, t_us: u64) -> Vec<Vec<u8>> {
    let s = ap.state();
    let q = s.attitude;
    let out = ap.flight().last_output();
    let [r_sp, p_sp, y_sp] = out.attitude_sp_rad;
    let q_sp = nalgebra::UnitQuaternion::from_euler_angles(r_sp, p_sp, y_sp);
    let max = ap.params().thrust_max.max(1e-6);
    let collective = out.collective_n / max;
    let sp = ap.controller_setpoint();
    let (x_sp, y_sp_ne, vel_ff) = match sp.horizontal {
        Horizontal::Position { ne_m, vel_ff_mps } => (ne_m.x, ne_m.y, (vel_ff_mps.x, vel_ff_mps.y)),
        Horizontal::Velocity { ne_mps, .. } => (f64::NAN, f64::NAN, (ne_mps.x, ne_mps.y)),
        _ => (f64::NAN, f64::NAN, (f64::NAN, f64::NAN)),
    };
    let (z_sp, vz_sp) = match sp.vertical {
        Vertical::Altitude {
            alt_m,
            climb_ff_mps,
        } => (-alt_m, -climb_ff_mps),
        Vertical::ClimbRate(c) => (f64::NAN, -c),
        _ => (f64::NAN, f64::NAN),
    };
    let heading_sp = match sp.heading {
        crate::control::Heading::Angle(y) => y,
        crate::control::Heading::Rate(_) => f64::NAN,
    };
    let geo = ap.position_geo();
    let bat = ap.battery();
    let plates = ap.plate_setpoint();
    let landed = ap.landed_state() == LandedState::OnGround;
    let mut outputs = Packed::at(t_us).u32(4);
    let mut motors = Packed::at(t_us);
    for k in 0..16 {
        let thrust = s.thrust_n.get(k).copied();
        outputs = outputs.f32(thrust.map_or(0.0, |t| 1000.0 + 1000.0 * (t / max).clamp(0.0, 1.0)));
    }
    for k in 0..12 {
        motors = motors.f32(s.thrust_n.get(k).map_or(f64::NAN, |t| t / max));
    }
    let truth = ap.truth();
    let tq = truth.attitude;
    let truth_att = Packed::at(t_us).f32s(&[tq.w, tq.i, tq.j, tq.k]);
    let mut att = Packed::at(t_us);
    let mut att_sp = Packed::at(t_us).f32(r_sp).f32(p_sp).f32(y_sp);
    for (a, b) in [(q.w, q_sp.w), (q.i, q_sp.i), (q.j, q_sp.j), (q.k, q_sp.k)] {
        att = att.f32(a);
        att_sp = att_sp.f32(b);
    }
    vec![
        att.0,
        att_sp.f32(0.0).f32(0.0).f32(-collective).0,
        Packed::at(t_us)
            .f32(s.omega_frd.x)
            .f32(s.omega_frd.y)
            .f32(s.omega_frd.z)
            .0,
        local_position(t_us, s, ap.has_position()),
        Packed::at(t_us)
            .f32(x_sp)
            .f32(y_sp_ne)
            .f32(z_sp)
            .f32(vel_ff.0)
            .f32(vel_ff.1)
            .f32(vz_sp)
            .f32(heading_sp)
            .0,
        Packed::at(t_us)
            .f64(geo.lat_deg)
            .f64(geo.lon_deg)
            .f32(geo.alt_amsl_m)
            .0,
        outputs.0,
        motors.0,
        Packed::at(t_us)
            .f32(bat.voltage_v())
            .f32(bat.current_a())
            .f32(bat.consumed_mah())
            .f32(bat.remaining())
            .u8(1)
            .0,
        Packed::at(t_us)
            .u8(nav_state(ap.mode()))
            .u8(if ap.armed() { 2 } else { 1 })
            .u8(u8::from(ap.in_failsafe()))
            .0,
        Packed::at(t_us)
            .u8(u8::from(landed))
            .u8(u8::from(landed))
            .u8(u8::from(s.on_ground))
            .0,
        Packed::at(t_us)
            .f32(s.plate_pos_m[0])
            .f32(s.plate_pos_m[1])
            .f32(s.plate_vel_mps[0])
            .f32(s.plate_vel_mps[1])
            .f32(out.plate_sp_m[0])
            .f32(out.plate_sp_m[1])
            .f32(s.plate_force_n[0])
            .f32(s.plate_force_n[1])
            .f32(s.com_frd.x)
            .f32(s.com_frd.y)
            .f32(s.inertia_diag.x)
            .f32(s.inertia_diag.y)
            .f32(s.inertia_diag.z)
            .u8(match plates.mode {
                PlateMode::Manual => 0,
                PlateMode::Assist => 1,
                PlateMode::Locked => 2,
            })
            .0,
        truth_att.0,
        local_position(t_us, truth, true),
    ]
}

/// A file being written: the encoder, and the file on the shared writer.
struct OpenLog {
    path: PathBuf,
    enc: Encoder,
    file: LogFile,
    /// The sensing topics are logged (the vehicle had sensors when the flight began).
    sensing: bool,
}

impl OpenLog {
    fn create(
        path: PathBuf,
        enc: Encoder,
        writer: &LogWriter,
        sensing: bool,
    ) -> std::io::Result<OpenLog> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let file = writer.create(&path)?;
        let mut log = OpenLog {
            path,
            enc,
            file,
            sensing,
        };
        log.flush();
        Ok(log)
    }

    fn flush(&mut self) {
        let bytes = self.enc.take();
        if !bytes.is_empty() {
            // A failed write is reported when the file is closed.
            let _ = self.file.write(bytes);
        }
    }

    /// Writes what is left and waits for the file to be complete.
    fn close(mut self) -> std::io::Result<PathBuf> {
        self.flush();
        self.file.close().map(|()| self.path)
    }
}

/// Writes one ULog file per flight into a log directory.
pub struct FlightRecorder {
    dir: PathBuf,
    writer: LogWriter,
    unix_start_us: u64,
    open: Option<OpenLog>,
    next_sample_s: f64,
    /// Written logs (the last one complete), for the users.
    written: Vec<PathBuf>,
}

impl FlightRecorder {
    /// A recorder writing under `dir` (PX4's `log/`) through `writer`, dating files from the
    /// vehicle's boot at `unix_start_us` plus simulation time.
    pub fn new(dir: PathBuf, writer: LogWriter, unix_start_us: u64) -> FlightRecorder {
        FlightRecorder {
            dir,
            writer,
            unix_start_us,
            open: None,
            next_sample_s: 0.0,
            written: Vec::new(),
        }
    }

    /// The log directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The file being written, if a flight is being logged.
    pub fn current(&self) -> Option<&Path> {
        self.open.as_ref().map(|o| o.path.as_path())
    }

    /// Logs the STATUSTEXTs `events`, told at `time_s`, in the flight being logged.
    pub fn events(&mut self, time_s: f64, events: &[StatusEvent]) {
        if let Some(log) = self.open.as_mut() {
            for e in events {
                log.enc
                    .log(level(e.severity), (time_s * 1e6) as u64, &e.text);
            }
        }
    }

    /// Looks at the autopilot after a step: opens a file on arming, samples the topics at
    /// 50 Hz of simulation time, and closes the file on disarming. A file that cannot be
    /// created is reported and that flight goes unlogged.
    pub fn after_step(&mut self, ap: &Autopilot) {
        let now_s = ap.time_s();
        let t_us = (now_s * 1e6) as u64;
        if ap.armed() && self.open.is_none() {
            match self.start(ap, t_us) {
                Ok(log) => self.open = Some(log),
                Err(e) => {
                    tracing::warn!("flight log not written: {e}");
                    return;
                }
            }
            self.next_sample_s = now_s;
        }
        let Some(log) = self.open.as_mut() else {
            return;
        };
        if now_s + 1e-9 >= self.next_sample_s || !ap.armed() {
            for (id, sample) in samples(ap, t_us).into_iter().enumerate() {
                log.enc.data(id as u16, &sample);
            }
            if log.sensing
                && let Some(more) = sensing_samples(ap, t_us)
            {
                for (k, sample) in more.into_iter().enumerate() {
                    log.enc.data((TOPICS.len() + k) as u16, &sample);
                }
            }
            self.next_sample_s += 1.0 / RATE_HZ;
            log.flush();
        }
        if !ap.armed() {
            let log = self.open.take().expect("open");
            match log.close() {
                Ok(path) => {
                    tracing::info!("flight log {}", path.display());
                    self.written.push(path);
                }
                Err(e) => tracing::warn!("flight log not completed: {e}"),
            }
        }
    }

    /// A new file for the flight starting at `t_us`: its path from the UTC time, the header,
    /// the formats, the information and the parameters.
    fn start(&self, ap: &Autopilot, t_us: u64) -> std::io::Result<OpenLog> {
        let utc_us = self.unix_start_us + t_us;
        let when = time::OffsetDateTime::from_unix_timestamp_nanos(i128::from(utc_us) * 1000)
            .map_err(std::io::Error::other)?;
        let day = when
            .format(time::macros::format_description!("[year]-[month]-[day]"))
            .map_err(std::io::Error::other)?;
        let clock = when
            .format(time::macros::format_description!(
                "[hour]_[minute]_[second]"
            ))
            .map_err(std::io::Error::other)?;
        let folder = self.dir.join(day);
        let mut path = folder.join(format!("{clock}.ulg"));
        // Two flights in one second of the simulated clock (a fast speed-up) keep both files.
        let mut n = 1;
        while path.exists() {
            path = folder.join(format!("{clock}_{n}.ulg"));
            n += 1;
        }
        let mut enc = Encoder::start(t_us);
        let sensing = ap.flight().sensing().is_some();
        let sensing_topics = if sensing { SENSING_TOPICS } else { &[] };
        for (name, fields) in TOPICS.iter().chain(sensing_topics) {
            enc.format(name, fields);
        }
        enc.info("sys_name", "PX4");
        enc.info("ver_hw", "SITL");
        enc.info("sys_os_name", "svquad");
        enc.info("ver_sw", env!("CARGO_PKG_VERSION"));
        enc.info("sys_toolchain", "rustc");
        enc.info_i32("time_ref_utc", 0);
        for def in DEFS {
            match (def.get)(ap.params()) {
                ParamValue::Int(v) => enc.param_i32(def.name, v),
                ParamValue::Real(v) => enc.param_f32(def.name, v as f32),
            }
        }
        for (id, (name, _)) in TOPICS.iter().chain(sensing_topics).enumerate() {
            enc.subscribe(id as u16, name);
        }
        OpenLog::create(path, enc, &self.writer, sensing)
    }

    /// The logs this recorder completed.
    pub fn written(&self) -> &[PathBuf] {
        &self.written
    }
}

impl Drop for FlightRecorder {
    /// A flight still being logged when svquad stops is completed as it stands.
    fn drop(&mut self) {
        if let Some(log) = self.open.take() {
            let _ = log.close();
        }
    }
}
