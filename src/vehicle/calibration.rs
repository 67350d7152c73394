//! The sensor calibrations MAV_CMD_PREFLIGHT_CALIBRATION starts, run as PX4's commander runs
//! them in SITL, stepped on simulation time: the gyro calibration (`gyro_calibration.cpp`:
//! 250 raw samples at rest averaged into CAL_GYRO0_*OFF, a median check for motion), the
//! level-horizon calibration (`do_level_calibration`: half a second of the attitude estimate,
//! which at rest is the accelerometer's tilt, averaged into SENS_BOARD_X_OFF and _Y_OFF), and
//! the accelerometer and magnetometer calibrations, which on a vehicle nobody can turn over
//! end as PX4 SITL's do (`calibrate_from_orientation`: the down side is measured, then no
//! other side ever comes, "timeout: no motion"; the magnetometer waits for a rotation that
//! never comes, "This calibration requires rotation").
//!
//! Every text is PX4's, word for word where QGroundControl and MAVSDK parse it (the `[cal] `
//! messages of PX4's `calibration_messages.h`). Where PX4 sleeps (`px4_usleep`) the procedure
//! waits on simulation time; nothing blocks the simulation step.
//!
//! May depend on the vehicle's types, the flight loop's IMU correction and nalgebra; speaks no
//! MAVLink.

use super::{Autopilot, Outcome, Refusal, Severity};
use crate::flight::board_rotation;
use crate::params::index_of;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use std::collections::VecDeque;

/// What a calibration calibrates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CalibrationKind {
    /// The rate gyro's offsets (param1 = 1).
    Gyro,
    /// The magnetometer (param2 = 1).
    Mag,
    /// The accelerometer, six sides (param5 = 1).
    Accel,
    /// The board's level horizon (param5 = 2).
    Level,
}

impl CalibrationKind {
    /// The name PX4's messages give it.
    fn name(self) -> &'static str {
        match self {
            CalibrationKind::Gyro => "gyro",
            CalibrationKind::Mag => "mag",
            CalibrationKind::Accel => "accel",
            CalibrationKind::Level => "level",
        }
    }
}

/// What a PREFLIGHT_CALIBRATION request asks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CalibrationRequest {
    /// Start a calibration.
    Start(CalibrationKind),
    /// Every parameter 0: cancel the calibration running.
    Cancel,
}

/// Samples the gyro calibration averages (PX4's CALIBRATION_COUNT).
const GYRO_SAMPLES: u32 = 250;
/// Samples of the gyro's last ones whose median is checked against the mean (PX4's median
/// filter).
const GYRO_MEDIAN_LEN: usize = 9;
/// Largest difference of that median from the mean, rad/s (PX4: 0.6°/s).
const GYRO_MAX_OFFSET_DIFF: f64 = 0.6 * std::f64::consts::PI / 180.0;
/// Gyro calibration attempts before "Motion during calibration".
const GYRO_MAX_TRIES: u32 = 20;
/// How long the level calibration averages the attitude, s.
const LEVEL_WINDOW_S: f64 = 0.5;
/// Largest roll or pitch swing within the level window, rad (PX4: 0.5°).
const LEVEL_MAX_SWING: f64 = 0.5 * std::f64::consts::PI / 180.0;
/// Level windows tried before "motion during calibration".
const LEVEL_MAX_TRIES: u32 = 50;
/// Largest roll or pitch the level calibration accepts, rad.
const LEVEL_MAX_ANGLE: f64 = 0.8;
/// How long the worker stays busy after its last message (PX4: "give this message enough
/// time to propagate"), s.
const CLOSING_S: f64 = 0.6;
/// PX4's pause after most calibration messages, s.
const MESSAGE_PAUSE_S: f64 = 0.02;
/// Longest wait for a sensor sample before "reading sensor", s.
const SENSOR_TIMEOUT_S: f64 = 100.0;
/// Standard gravity, m/s² (PX4's CONSTANTS_ONE_G).
const ONE_G: f64 = 9.80665;
/// Accelerometer samples measured on each side (PX4's accel worker).
const ACCEL_SIDE_SAMPLES: u32 = 750;
/// How long the magnetometer worker asks for each side to be rotated, s (PX4: 42 s over six
/// sides).
const MAG_SIDE_S: f64 = 7.0;
/// The gyro integral, rad, that tells the magnetometer worker the vehicle turns.
const MAG_ROTATION_RAD: f64 = 0.5;
/// The sides, in PX4's order (detect_orientation_str).
const SIDES: [&str; 6] = ["back", "front", "left", "right", "up", "down"];

/// What the calibration reads in one step.
#[derive(Clone, Copy, Debug)]
pub(super) struct Input {
    /// Simulation time, s.
    pub time_s: f64,
    /// The raw gyro sample of this step, if the IMU gave one.
    pub raw_gyro: Option<Vector3<f64>>,
    /// The calibrated accelerometer sample of this step, if any.
    pub accel: Option<Vector3<f64>>,
    /// Whether the attitude estimate was updated this step.
    pub attitude_updated: bool,
    /// The attitude the vehicle knows.
    pub attitude: UnitQuaternion<f64>,
    /// The board offsets in force, degrees (SENS_BOARD_X_OFF, _Y_OFF).
    pub board_offset_deg: (f64, f64),
    /// Whether the vehicle has sensors (EKF2_EN = 1); on the truth it has none to calibrate.
    pub has_sensors: bool,
}

/// What a calibration asks of the vehicle.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Effect {
    /// Tell the users.
    Say(Severity, String),
    /// Take these gyro offsets (CAL_GYRO0_XOFF, _YOFF, _ZOFF), rad/s.
    GyroOffsets(Vector3<f64>),
    /// Take these board offsets (SENS_BOARD_X_OFF, _Y_OFF), degrees.
    BoardOffsets {
        /// Roll, degrees.
        roll_deg: f64,
        /// Pitch, degrees.
        pitch_deg: f64,
    },
}

/// The gyro worker's state.
#[derive(Clone, Debug)]
struct GyroRun {
    sum: Vector3<f64>,
    count: u32,
    recent: VecDeque<Vector3<f64>>,
    reported_tenths: Option<u32>,
    tries: u32,
}

impl GyroRun {
    fn new(tries: u32) -> GyroRun {
        GyroRun {
            sum: Vector3::zeros(),
            count: 0,
            recent: VecDeque::with_capacity(GYRO_MEDIAN_LEN),
            reported_tenths: None,
            tries,
        }
    }

    fn median(&self, axis: usize) -> f64 {
        let mut v: Vec<f64> = self.recent.iter().map(|g| g[axis]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    }
}

/// The level worker's state: one window of the attitude.
#[derive(Clone, Debug)]
struct LevelRun {
    window_start_s: f64,
    min: [f64; 2],
    max: [f64; 2],
    sum: [f64; 2],
    count: u32,
    last_report: i32,
    tries: u32,
    board: Rotation3<f64>,
}

impl LevelRun {
    fn new(time_s: f64, tries: u32, board: Rotation3<f64>) -> LevelRun {
        LevelRun {
            window_start_s: time_s,
            min: [100.0; 2],
            max: [-100.0; 2],
            sum: [0.0; 2],
            count: 0,
            last_report: -100,
            tries,
            board,
        }
    }
}

/// PX4's still detector (`detect_orientation`): an exponential average of the accelerometer
/// and a max-hold of its dispersion.
#[derive(Clone, Debug)]
struct Detector {
    started_s: f64,
    prev_s: f64,
    ema: Vector3<f64>,
    disp: Vector3<f64>,
    still_since_s: Option<f64>,
    /// How long the vehicle must be still, s (1.3 s; 0.5 s lenient, for the magnetometer).
    still_s: f64,
    /// The still threshold, squared.
    thr2: f64,
}

/// What the detector makes of a sample.
enum Detected {
    /// Not yet.
    Waiting,
    /// Still long enough: this side is down (an index into [`SIDES`]), or none fits.
    Side(Option<usize>),
    /// Motion after a rest: PX4 pauses 200 ms.
    Moved,
}

impl Detector {
    fn new(time_s: f64, lenient: bool) -> Detector {
        let thr: f64 = if lenient { 0.75 } else { 0.25 };
        Detector {
            started_s: time_s,
            prev_s: time_s,
            ema: Vector3::zeros(),
            disp: Vector3::zeros(),
            still_since_s: None,
            still_s: if lenient { 0.5 } else { 1.3 },
            thr2: thr * thr,
        }
    }

    fn sample(&mut self, t: f64, a: &Vector3<f64>, out: &mut Vec<Effect>) -> Detected {
        let w = (t - self.prev_s) / 0.5;
        self.prev_s = t;
        for i in 0..3 {
            let d = a[i] - self.ema[i];
            self.ema[i] += d * w;
            let d2 = (d * d).min(self.thr2 * 8.0);
            self.disp[i] *= 1.0 - w;
            if d2 > self.disp[i] {
                self.disp[i] = d2;
            }
        }
        if self.disp.iter().all(|d| *d < self.thr2) {
            match self.still_since_s {
                None => {
                    out.push(info("[cal] detected rest position, hold still..."));
                    self.still_since_s = Some(t);
                }
                Some(since) if t > since + self.still_s => {
                    return Detected::Side(self.side());
                }
                Some(_) => {}
            }
        } else if self.disp.iter().any(|d| *d > self.thr2 * 4.0) && self.still_since_s.is_some() {
            out.push(info("[cal] detected motion, hold still..."));
            self.still_since_s = None;
            return Detected::Moved;
        }
        Detected::Waiting
    }

    /// Which side is down, from the averaged specific force (FRD: at rest, level, it reads
    /// −g on z).
    fn side(&self) -> Option<usize> {
        let e = &self.ema;
        let near = |v: f64, want: f64| (v - want).abs() < 5.0;
        let fits = |want: [f64; 3]| (0..3).all(|i| near(e[i], want[i]));
        [
            [ONE_G, 0.0, 0.0],
            [-ONE_G, 0.0, 0.0],
            [0.0, ONE_G, 0.0],
            [0.0, -ONE_G, 0.0],
            [0.0, 0.0, ONE_G],
            [0.0, 0.0, -ONE_G],
        ]
        .iter()
        .position(|w| fits(*w))
    }
}

/// Where the six-side procedure is.
#[derive(Clone, Debug)]
enum SideStep {
    /// The top of PX4's loop: give up, or ask for a pending side.
    Ask,
    /// Waiting for the vehicle to be still on a side.
    Detect(Detector),
    /// The accelerometer worker measuring `side`.
    Measure {
        side: usize,
        sum: Vector3<f64>,
        count: u32,
    },
    /// The magnetometer worker waiting for `side` to be rotated.
    Rotate {
        deadline_s: f64,
        integral: Vector3<f64>,
        last_s: Option<f64>,
    },
}

/// The six-side procedure's state (accelerometer or magnetometer).
#[derive(Clone, Debug)]
struct SidesRun {
    collected: [bool; 6],
    failures: u32,
    done: u32,
    step: SideStep,
}

/// What the procedure is doing.
#[derive(Clone, Debug)]
enum Phase {
    Gyro(GyroRun),
    Level(LevelRun),
    Sides(SidesRun),
    /// Finished; the worker stays busy until then (PX4's last sleep).
    Closing {
        until_s: f64,
    },
}

/// A calibration running.
#[derive(Clone, Debug)]
pub(super) struct Calibration {
    kind: CalibrationKind,
    phase: Phase,
    /// Messages due later (PX4's pauses between them), with their time.
    queue: VecDeque<(f64, Effect)>,
    /// Nothing more happens before this time (PX4's `px4_usleep`).
    resume_s: f64,
    /// When a sensor sample last came, s.
    last_sample_s: f64,
}

fn info(text: impl Into<String>) -> Effect {
    Effect::Say(Severity::Info, text.into())
}

fn critical(text: impl Into<String>) -> Effect {
    Effect::Say(Severity::Critical, text.into())
}

impl Calibration {
    /// Starts `kind` at `input`'s time: the "started" message is the first effect.
    pub fn start(kind: CalibrationKind, input: &Input, out: &mut Vec<Effect>) -> Calibration {
        out.push(info(format!(
            "[cal] calibration started: 2 {}",
            kind.name()
        )));
        let t = input.time_s;
        let phase = match kind {
            CalibrationKind::Gyro => Phase::Gyro(GyroRun::new(0)),
            CalibrationKind::Level => {
                let (r, p) = input.board_offset_deg;
                Phase::Level(LevelRun::new(t, 0, board_rotation(r, p, 0.0)))
            }
            CalibrationKind::Accel | CalibrationKind::Mag => Phase::Sides(SidesRun {
                collected: [false; 6],
                failures: 0,
                done: 0,
                step: SideStep::Ask,
            }),
        };
        let mut cal = Calibration {
            kind,
            phase,
            queue: VecDeque::new(),
            resume_s: t,
            last_sample_s: t,
        };
        // The level calibration reads the attitude, which the truth gives too; the others
        // need the simulated sensors.
        if !input.has_sensors && kind != CalibrationKind::Level {
            out.push(critical(
                "No sensors to calibrate: the vehicle flies on the truth (EKF2_EN = 0)",
            ));
            cal.fail(t, out);
        }
        cal
    }

    /// Whether a cancel request reaches this calibration: PX4's level calibration never looks
    /// for one, so it cannot be cancelled; nor can one that has finished.
    pub fn cancellable(&self) -> bool {
        self.kind != CalibrationKind::Level && !matches!(self.phase, Phase::Closing { .. })
    }

    /// Cancels at `time_s`, as PX4's `calibrate_cancel_check` does, and the worker then
    /// fails.
    pub fn cancel(&mut self, time_s: f64, out: &mut Vec<Effect>) {
        self.queue.clear();
        out.push(critical("[cal] calibration cancelled"));
        self.fail(time_s, out);
    }

    /// Ends with PX4's failure message.
    fn fail(&mut self, time_s: f64, out: &mut Vec<Effect>) {
        out.push(critical(format!(
            "[cal] calibration failed: {}",
            self.kind.name()
        )));
        self.close(time_s);
    }

    fn close(&mut self, time_s: f64) {
        self.phase = Phase::Closing {
            until_s: time_s + CLOSING_S,
        };
    }

    /// Says `text` now, then pauses as PX4 does after it.
    fn say_then_pause(&mut self, t: f64, effect: Effect, out: &mut Vec<Effect>) {
        let at = self.resume_s.max(t);
        if at <= t {
            out.push(effect);
        } else {
            self.queue.push_back((at, effect));
        }
        self.resume_s = at + MESSAGE_PAUSE_S;
    }

    /// One step of the procedure; false once it has finished and is no longer busy.
    pub fn step(&mut self, input: &Input, out: &mut Vec<Effect>) -> bool {
        let t = input.time_s;
        while let Some((at, _)) = self.queue.front() {
            if *at > t {
                break;
            }
            if let Some((_, e)) = self.queue.pop_front() {
                out.push(e);
            }
        }
        if t < self.resume_s {
            return true;
        }
        if input.raw_gyro.is_some() || input.accel.is_some() {
            self.last_sample_s = t;
        } else if !matches!(self.phase, Phase::Closing { .. } | Phase::Level(_))
            && t - self.last_sample_s > SENSOR_TIMEOUT_S
        {
            out.push(critical("[cal] calibration failed: reading sensor"));
            self.fail(t, out);
            return true;
        }
        let mut phase = std::mem::replace(&mut self.phase, Phase::Closing { until_s: t });
        let next = match &mut phase {
            Phase::Closing { until_s } => return t < *until_s,
            Phase::Gyro(run) => self.gyro_step(run, input, out),
            Phase::Level(run) => self.level_step(run, input, out),
            Phase::Sides(run) => self.sides_step(run, input, out),
        };
        // A step that finished has set the closing phase itself.
        if next {
            self.phase = phase;
        }
        true
    }

    /// The gyro worker (true: go on).
    fn gyro_step(&mut self, run: &mut GyroRun, input: &Input, out: &mut Vec<Effect>) -> bool {
        let Some(g) = input.raw_gyro else {
            return true;
        };
        run.sum += g;
        run.count += 1;
        if run.recent.len() == GYRO_MEDIAN_LEN {
            run.recent.pop_front();
        }
        run.recent.push_back(g);
        let tenths = run.count * 10 / GYRO_SAMPLES;
        if run.reported_tenths.is_none_or(|r| tenths > r) {
            run.reported_tenths = Some(tenths);
            out.push(info(format!("[cal] progress <{}>", tenths * 10)));
        }
        if run.count < GYRO_SAMPLES {
            return true;
        }
        let mean = run.sum / f64::from(run.count);
        let moved = (0..3).any(|i| (run.median(i) - mean[i]).abs() > GYRO_MAX_OFFSET_DIFF)
            || !mean.iter().all(|v| v.is_finite());
        if moved {
            out.push(critical("motion, retrying.."));
            let tries = run.tries + 1;
            if tries > GYRO_MAX_TRIES {
                out.push(critical("ERROR: Motion during calibration"));
                self.fail(input.time_s, out);
                return false;
            }
            *run = GyroRun::new(tries);
            return true;
        }
        out.push(Effect::GyroOffsets(mean));
        out.push(info("[cal] calibration done: gyro"));
        self.close(input.time_s);
        false
    }

    /// The level worker (true: go on).
    fn level_step(&mut self, run: &mut LevelRun, input: &Input, out: &mut Vec<Effect>) -> bool {
        let t = input.time_s;
        let elapsed = t - run.window_start_s;
        if elapsed < LEVEL_WINDOW_S {
            if !input.attitude_updated {
                return true;
            }
            let progress = (100.0 * elapsed / LEVEL_WINDOW_S) as i32;
            if progress >= run.last_report + 20 {
                out.push(info(format!("[cal] progress <{progress}>")));
                run.last_report = progress;
            }
            let (roll, pitch, _) = input.attitude.euler_angles();
            for (i, a) in [roll, pitch].into_iter().enumerate() {
                run.min[i] = run.min[i].min(a);
                run.max[i] = run.max[i].max(a);
            }
            // The tilt the board would have to be turned by, the offset in force included.
            let tilt = run.board * Rotation3::from_euler_angles(roll, pitch, 0.0);
            let (r, p, _) = tilt.euler_angles();
            run.sum[0] += r;
            run.sum[1] += p;
            run.count += 1;
            return true;
        }
        let still = (0..2).all(|i| run.max[i] - run.min[i] < LEVEL_MAX_SWING);
        if !still && run.tries + 1 < LEVEL_MAX_TRIES {
            *run = LevelRun::new(t, run.tries + 1, run.board);
            return true;
        }
        out.push(info("[cal] progress <100>"));
        let n = f64::from(run.count.max(1));
        let (roll, pitch) = (run.sum[0] / n, run.sum[1] / n);
        let why = if !still {
            Some("motion during calibration")
        } else if roll.abs() > LEVEL_MAX_ANGLE {
            Some("excess roll angle")
        } else if pitch.abs() > LEVEL_MAX_ANGLE {
            Some("excess pitch angle")
        } else {
            None
        };
        match why {
            Some(why) => {
                out.push(critical(why));
                self.fail(t, out);
            }
            None => {
                out.push(Effect::BoardOffsets {
                    roll_deg: roll.to_degrees(),
                    pitch_deg: pitch.to_degrees(),
                });
                out.push(info("[cal] calibration done: level"));
                self.close(t);
            }
        }
        false
    }

    /// The six-side procedure (true: go on).
    fn sides_step(&mut self, run: &mut SidesRun, input: &Input, out: &mut Vec<Effect>) -> bool {
        let t = input.time_s;
        match &mut run.step {
            SideStep::Ask => {
                if run.failures > 4 {
                    out.push(critical("[cal] calibration failed: timeout: no motion"));
                    // The magnetometer's caller adds its own failure; the accelerometer's
                    // says no more.
                    if self.kind == CalibrationKind::Mag {
                        self.fail(t, out);
                    } else {
                        self.close(t);
                    }
                    return false;
                }
                let pending: String = SIDES
                    .iter()
                    .zip(run.collected)
                    .filter(|(_, done)| !done)
                    .map(|(s, _)| format!(" {s}"))
                    .collect();
                self.say_then_pause(t, info(format!("[cal] pending:{pending}")), out);
                self.say_then_pause(t, info("[cal] hold vehicle still on a pending side"), out);
                run.step = SideStep::Detect(Detector::new(
                    self.resume_s,
                    self.kind == CalibrationKind::Mag,
                ));
            }
            SideStep::Detect(d) => {
                let Some(a) = input.accel else {
                    return true;
                };
                if t - d.started_s > 90.0 + SENSOR_TIMEOUT_S {
                    out.push(critical("[cal] calibration failed: reading sensor"));
                    run.failures += 1;
                    run.step = SideStep::Ask;
                    return true;
                }
                match d.sample(t, &a, out) {
                    Detected::Waiting => {}
                    Detected::Moved => self.resume_s = t + 0.2,
                    Detected::Side(None) => {
                        out.push(critical("ERROR: invalid orientation"));
                        run.failures += 1;
                        self.say_then_pause(t, info("[cal] detected motion, hold still..."), out);
                        run.step = SideStep::Ask;
                    }
                    Detected::Side(Some(side)) if run.collected[side] => {
                        run.failures += 1;
                        let text = format!("[cal] {} side already completed", SIDES[side]);
                        self.say_then_pause(t, info(text), out);
                        run.step = SideStep::Ask;
                    }
                    Detected::Side(Some(side)) => {
                        let text = format!("[cal] {} orientation detected", SIDES[side]);
                        self.say_then_pause(t, info(text.clone()), out);
                        self.say_then_pause(t, info(text), out);
                        run.failures = 0;
                        run.step = self.start_worker(side, t, out);
                    }
                }
            }
            SideStep::Measure { side, sum, count } => {
                let Some(a) = input.accel else {
                    return true;
                };
                *sum += a;
                *count += 1;
                if *count >= ACCEL_SIDE_SAMPLES {
                    let side = *side;
                    let m = *sum / f64::from(*count);
                    out.push(info(format!(
                        "[cal] {} side result: [{:8.4} {:8.4} {:8.4}]",
                        SIDES[side], m.x, m.y, m.z
                    )));
                    run.done += 1;
                    out.push(info(format!("[cal] progress <{}>", 17 * run.done)));
                    self.side_done(run, side, t, out);
                }
            }
            SideStep::Rotate {
                deadline_s,
                integral,
                last_s,
            } => {
                // Disarmed on the ground, nothing turns the vehicle: the deadline ends it.
                if let Some(g) = input.raw_gyro {
                    if let Some(last) = *last_s {
                        *integral += g * (t - last);
                    }
                    *last_s = Some(t);
                }
                let turned = integral.iter().any(|v| v.abs() >= MAG_ROTATION_RAD);
                if t > *deadline_s || turned {
                    out.push(critical("Failed: This calibration requires rotation."));
                    self.fail(t, out);
                    return false;
                }
            }
        }
        true
    }

    /// The worker for a side newly detected: the accelerometer measures it, the
    /// magnetometer asks for it to be rotated.
    fn start_worker(&mut self, side: usize, t: f64, out: &mut Vec<Effect>) -> SideStep {
        let name = SIDES[side];
        match self.kind {
            CalibrationKind::Mag => {
                self.say_then_pause(
                    t,
                    info("[cal] Rotate vehicle around the detected orientation"),
                    out,
                );
                self.say_then_pause(
                    t,
                    info(format!(
                        "[cal] Continue rotation for {name} {MAG_SIDE_S:.1} s"
                    )),
                    out,
                );
                SideStep::Rotate {
                    deadline_s: self.resume_s + 5.0 * MAG_SIDE_S,
                    integral: Vector3::zeros(),
                    last_s: None,
                }
            }
            _ => {
                self.say_then_pause(
                    t,
                    info(format!("[cal] Hold still, measuring {name} side")),
                    out,
                );
                SideStep::Measure {
                    side,
                    sum: Vector3::zeros(),
                    count: 0,
                }
            }
        }
    }

    /// A side measured: PX4's two "side done" messages and its pause.
    fn side_done(&mut self, run: &mut SidesRun, side: usize, t: f64, out: &mut Vec<Effect>) {
        let text = format!(
            "[cal] {} side done, rotate to a different side",
            SIDES[side]
        );
        self.say_then_pause(t, info(text.clone()), out);
        self.say_then_pause(t, info(text), out);
        self.resume_s += 0.2;
        run.collected[side] = true;
        run.step = SideStep::Ask;
    }
}

impl Autopilot {
    /// Starts or cancels a calibration (MAV_CMD_PREFLIGHT_CALIBRATION), as PX4's commander
    /// answers it: temporarily rejected while armed or while another calibration runs (a
    /// cancel reaches the one running), accepted otherwise, the procedure then running over
    /// the following steps.
    pub(super) fn calibrate(&mut self, request: CalibrationRequest) -> Outcome {
        if self.commander.armed() {
            return self.reject_for_now("Calibration denied: disarm first");
        }
        let time_s = self.time_s();
        let mut out = Vec::new();
        match (&mut self.calibration, request) {
            (Some(cal), CalibrationRequest::Cancel) if cal.cancellable() => {
                cal.cancel(time_s, &mut out);
            }
            (Some(_), _) => return self.reject_for_now("command denied during calibration"),
            // Nothing runs: there is nothing to cancel.
            (None, CalibrationRequest::Cancel) => {}
            (None, CalibrationRequest::Start(kind)) => {
                let input = self.calibration_input();
                self.calibration = Some(Calibration::start(kind, &input, &mut out));
            }
        }
        self.carry_out_calibration(out);
        Outcome::Accepted
    }

    /// Tells the user `why`, and answers TEMPORARILY_REJECTED (PX4's answer to a calibration
    /// asked for while armed or busy).
    fn reject_for_now(&mut self, why: &str) -> Outcome {
        self.say(Severity::Critical, why);
        Outcome::TemporarilyRejected(Refusal::Request(why.to_string()))
    }

    /// Whether a calibration is running (PX4's `calibration_enabled`).
    pub fn calibrating(&self) -> bool {
        self.calibration.is_some()
    }

    /// The calibration's step, after the flight loop's: it reads what the sensors gave.
    pub(super) fn calibration_step(&mut self) {
        if self.calibration.is_none() {
            return;
        }
        let input = self.calibration_input();
        let mut out = Vec::new();
        let running = self
            .calibration
            .as_mut()
            .is_some_and(|c| c.step(&input, &mut out));
        if !running {
            self.calibration = None;
        }
        self.carry_out_calibration(out);
    }

    /// What the calibration reads now.
    fn calibration_input(&self) -> Input {
        let sensing = self.flight.sensing();
        let imu = sensing.and_then(|s| s.samples().imu);
        Input {
            time_s: self.time_s(),
            raw_gyro: sensing.and_then(|s| s.raw_imu()).and_then(|i| i.gyro_rad_s),
            accel: imu.and_then(|i| i.accel_m_s2),
            // The estimate moves on with each IMU sample; the truth every step.
            attitude_updated: sensing.is_none() || imu.is_some(),
            attitude: self.state().attitude,
            board_offset_deg: (self.params.sens_board_x_off, self.params.sens_board_y_off),
            has_sensors: sensing.is_some(),
        }
    }

    /// Carries out what the calibration asked: its texts, and the offsets it found, which
    /// take effect at once and are reported as changed parameters.
    fn carry_out_calibration(&mut self, effects: Vec<Effect>) {
        for e in effects {
            let mut next = self.params.clone();
            let changed: &[&str] = match e {
                Effect::Say(severity, text) => {
                    self.say(severity, text);
                    continue;
                }
                Effect::GyroOffsets(o) => {
                    (
                        next.cal_gyro0_xoff,
                        next.cal_gyro0_yoff,
                        next.cal_gyro0_zoff,
                    ) = (o.x, o.y, o.z);
                    &["CAL_GYRO0_XOFF", "CAL_GYRO0_YOFF", "CAL_GYRO0_ZOFF"]
                }
                Effect::BoardOffsets {
                    roll_deg,
                    pitch_deg,
                } => {
                    (next.sens_board_x_off, next.sens_board_y_off) = (roll_deg, pitch_deg);
                    &["SENS_BOARD_X_OFF", "SENS_BOARD_Y_OFF"]
                }
            };
            self.set_params(next);
            self.param_changes
                .extend(changed.iter().filter_map(|name| index_of(name)));
        }
    }

    /// The parameters the vehicle changed itself since last asked (a calibration's
    /// results), by index: the parameter service saves and announces them.
    pub fn take_param_changes(&mut self) -> Vec<usize> {
        std::mem::take(&mut self.param_changes)
    }
}

#[cfg(test)]
mod tests;
