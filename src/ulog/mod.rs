//! Flight logs as PX4 keeps them: one ULog file per flight (arming to disarming) under
//! `log/YYYY-MM-DD/HH_MM_SS.ulg`, with the topics Flight Review and PlotJuggler plot for a
//! PX4 multicopter, plus the plates.
//!
//! Reads the autopilot after each step (never changes it); the bytes go to the process's one
//! writer thread ([`writer`]), so a step does no file I/O. Reads the vehicle's state and the
//! controller's setpoint types, and writes the ULog encoding ([`format`]); never MAVLink.
//!
//! Depends on: params, control, vehicle.

pub mod format;
pub mod writer;

use crate::control::{Horizontal, PlateMode, Vertical};
use crate::params::{DEFS, ParamValue};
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
];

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
    let (_, _, yaw) = s.euler();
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
            .u8(u8::from(ap.has_position()))
            .u8(1)
            .0,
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
    ]
}

/// A file being written: the encoder, and the file on the shared writer.
struct OpenLog {
    path: PathBuf,
    enc: Encoder,
    file: LogFile,
}

impl OpenLog {
    fn create(path: PathBuf, enc: Encoder, writer: &LogWriter) -> std::io::Result<OpenLog> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        let file = writer.create(&path)?;
        let mut log = OpenLog { path, enc, file };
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
        for (name, fields) in TOPICS {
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
        for (id, (name, _)) in TOPICS.iter().enumerate() {
            enc.subscribe(id as u16, name);
        }
        OpenLog::create(path, enc, &self.writer)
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
