//! `svquad bench`: speed figures anyone can reproduce with one command.
//!
//! Measures, without sockets: one vehicle's plant + controller step for each model variant
//! (steps per second and real-time factor at the configured rate), one complete vehicle
//! flown through its autopilot by MAVLink commands (and the same watched by the live view), a
//! headless scenario with its CSV written at 50 Hz, batches of vehicles stepped together as
//! `svquad.Batch` steps them ([`crate::lab::Batch`]), and fleets of complete vehicles
//! (autopilot, telemetry built and encoded as it would go on the wire). The wall clock is read
//! here to time the runs.
//!
//! Depends on: params, control, flight, vehicle, mavlink, server, scenario, lab, web.

use crate::control::{PlateMode, PlateSetpoint, Setpoint};
use crate::flight::FlightLoop;
use crate::mavlink::codec::encode;
use crate::mavlink::{Node, NodeConfig, Outgoing, ground};
use crate::params::ParamSet;
use crate::scenario;
use crate::vehicle::{AutoMode, FlightMode};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::time::Instant;

/// Why a measurement could not be made.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The batch could not be made.
    #[error(transparent)]
    Batch(#[from] crate::lab::BatchError),
    /// The headless scenario failed.
    #[error(transparent)]
    Scenario(#[from] scenario::ScenarioError),
    /// The vehicle the autopilot was told to fly did not fly, so its figure would mean nothing.
    #[error("the benchmark's vehicle did not fly (armed: {armed}, {alt_m:.1} m above home)")]
    DidNotFly {
        /// Armed at the end of the run.
        armed: bool,
        /// Altitude above home at the end of the run, m.
        alt_m: f64,
    },
}

/// What to measure and for how long.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    /// Simulated seconds per single-vehicle figure.
    pub seconds: f64,
    /// Fleet sizes to measure.
    pub fleets: Vec<usize>,
    /// Simulated seconds per fleet figure.
    pub fleet_seconds: f64,
    /// Batch sizes to measure ([`crate::lab::Batch`], the Python package's).
    pub batches: Vec<usize>,
    /// The measurements to run; empty for all.
    pub only: Vec<Workload>,
}

/// One of the measurements.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Workload {
    /// Plant + controller, paper model.
    Paper,
    /// Plant + controller, multibody model.
    Multibody,
    /// One complete vehicle flown through its autopilot, telemetry encoded.
    Vehicle,
    /// The headless scenario with its CSV.
    Headless,
    /// The fleets.
    Fleets,
    /// Batches of paper-model vehicles flying targets, stepped together on one thread and
    /// then on every core (`svquad.Batch`'s engine).
    Batch,
    /// One vehicle as `vehicle`, without and then with the live view's camera taking snapshots
    /// at 60 Hz of wall time and a reader turning each into the page's JSON.
    View,
}

fn rtf_line(name: &str, steps: u64, sim_s: f64, wall_s: f64) -> String {
    format!(
        "{name:<34} {:>12.0} steps/s {:>9.0}x real time ({:.0} ns/step)",
        steps as f64 / wall_s,
        sim_s / wall_s,
        wall_s * 1e9 / steps as f64
    )
}

/// One vehicle, plant and controller, flying toward a moving target with a plate in motion.
fn flight_loop(model: i32, seconds: f64) -> String {
    let params = ParamSet {
        model,
        ..ParamSet::default()
    };
    let mut fl = FlightLoop::new(&params);
    fl.plant.place(Vector3::new(0.0, 0.0, -10.0), 0.0);
    let steps = (seconds / fl.dt_s()).round() as u64;
    // A new target every 5 s so that the loops never sit idle.
    let per_leg = (5.0 / fl.dt_s()).round() as u64;
    let leg = |k: u64| {
        let a = (k / per_leg) as f64;
        let sp = Setpoint::hold(Vector3::new(10.0 * a.sin(), 10.0 * a.cos(), -10.0), 0.0);
        let plates = PlateSetpoint {
            mode: PlateMode::Manual,
            pos_m: [0.1 * a.cos(), -0.05],
        };
        (sp, plates)
    };
    let started = Instant::now();
    let (mut sp, mut plates) = leg(0);
    for k in 0..steps {
        if k % per_leg == 0 {
            (sp, plates) = leg(k);
        }
        fl.step(&sp, &plates);
    }
    let wall = started.elapsed().as_secs_f64();
    let name = if model == 1 { "multibody" } else { "paper" };
    rtf_line(&format!("plant + controller, {name}"), steps, seconds, wall)
}

/// `n` paper-model vehicles flown together for `seconds` on `threads` threads, each flying a
/// target of its own that moves every 5 s, with EP1 moving: the line, and vehicle-steps/s.
fn batch(
    n: usize,
    seconds: f64,
    threads: usize,
    sensing: Sensing,
) -> Result<(String, f64), BenchError> {
    use crate::lab::Batch;
    use crate::scenario::{EventAction, Start};
    let params = sensing.params(ParamSet::headless());
    let start = Start::new(0.0, 0.0, 10.0, 0.0, [0.0; 2], "bench");
    let mut b = Batch::new(n.max(1), &params, &start, Some(threads))?;
    let per_leg = (5.0 * f64::from(params.rate_hz)).round() as u64;
    let steps = (seconds * f64::from(params.rate_hz)).round() as u64;
    let started = Instant::now();
    let mut done = 0;
    let mut leg = 1.0_f64;
    while done < steps {
        b.apply_each(|i| {
            let a = leg + i as f64 * 0.01;
            EventAction::Position {
                north_m: Some(10.0 * a.sin()),
                east_m: Some(10.0 * a.cos()),
            }
        });
        let ep1 = 0.1 * leg.cos();
        b.apply_each(|_| EventAction::Plates {
            ep1_m: Some(ep1),
            ep2_m: Some(-0.05),
        });
        let k = per_leg.min(steps - done);
        b.step(k);
        done += k;
        leg += 1.0;
    }
    let wall = started.elapsed().as_secs_f64();
    // The figure means something only if they flew.
    let mut states = vec![0.0; b.len() * crate::lab::STATE_COLUMNS];
    b.states_into(&mut states);
    let moved = states
        .chunks(crate::lab::STATE_COLUMNS)
        .filter(|s| s[1].hypot(s[2]) > 1.0)
        .count();
    if moved < b.len() && seconds >= 1.0 {
        return Err(BenchError::DidNotFly {
            armed: true,
            alt_m: states[21],
        });
    }
    let vsteps = (b.len() as u64 * steps) as f64 / wall;
    let line = format!(
        "batch of {} flying, paper{}, {threads} thread(s) {:>12.0} vehicle-steps/s {:>8.2}x real time ({:.0} ns per vehicle-step)",
        b.len(),
        sensing.label(),
        vsteps,
        seconds / wall,
        1e9 / vsteps
    );
    Ok((line, vsteps))
}

/// Sends what `node` queued through the encoder, as a link would; returns the frame count.
fn encode_outbox(node: &mut Node, bytes: &mut Vec<u8>) -> u64 {
    let header = node.header();
    let mut frames = 0;
    for q in node.drain() {
        if let Outgoing::Msg(m) = &q.item {
            encode(bytes, header, m);
            frames += 1;
        }
    }
    if bytes.len() > (1 << 19) {
        bytes.clear();
    }
    frames
}

/// One complete vehicle as `svquad run` steps it, without sockets: a ground station on one
/// link arms it, takes off and sends it to a new point every 5 s (DO_REPOSITION), beating
/// its heartbeat at 1 Hz; the default telemetry streams are built and encoded.
fn vehicle(seconds: f64, sensing: Sensing) -> Result<String, BenchError> {
    vehicle_with(seconds, None, sensing).map(|(line, _)| line)
}

/// What a benchmark's vehicles fly on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Sensing {
    /// The plant's truth (EKF2_EN = 0).
    Truth,
    /// Simulated sensors and the EKF (EKF2_EN = 1), the estimator converged before the clock
    /// starts, as `svquad run` lets it.
    Ekf,
}

impl Sensing {
    fn params(self, base: ParamSet) -> ParamSet {
        ParamSet {
            ekf2_en: i32::from(self == Sensing::Ekf),
            ..base
        }
    }

    /// What a line says of it.
    fn label(self) -> &'static str {
        match self {
            Sensing::Truth => "",
            Sensing::Ekf => " + sensors + EKF",
        }
    }
}

/// What the benchmarks' ground station sends at step `k`: a heartbeat every second; at the
/// start AUTO.LOITER, arm and take off; then every 5 s a DO_REPOSITION to the next of a ring
/// of points 10 m out and 10 m up.
fn fly(node: &mut Node, link: usize, k: u64, per_second: u64) {
    let per_leg = 5 * per_second;
    // The helpers address vehicle 1; a fleet's vehicles have ids of their own.
    let sysid = node.sysid();
    let to_it = |mut msg: crate::mavlink::dialect::MavMessage| {
        if let crate::mavlink::dialect::MavMessage::COMMAND_LONG(c) = &mut msg {
            c.target_system = sysid;
        }
        ground::frame(msg)
    };
    if k.is_multiple_of(per_second) {
        node.handle(link, ground::frame(ground::heartbeat()));
    }
    if k == 0 {
        let loiter = ground::flight_mode(FlightMode::Auto(AutoMode::Loiter));
        for msg in [loiter, ground::arm(true), ground::takeoff()] {
            node.handle(link, to_it(msg));
        }
    } else if k.is_multiple_of(per_leg) {
        let a = (k / per_leg) as f64;
        let to = node.autopilot().local_frame().to_geo(&Vector3::new(
            10.0 * a.sin(),
            10.0 * a.cos(),
            -10.0,
        ));
        let msg = ground::reposition(to.lat_deg, to.lon_deg, to.alt_amsl_m);
        node.handle(link, to_it(msg));
    }
}

/// A vehicle that never flew would make a flattering figure. Within 5 s it has taken off (to
/// MIS_TAKEOFF_ALT, 2.5 m by default), and from then on it flies between 10 m points.
fn check_flew(node: &Node, steps: u64, per_second: u64) -> Result<(), BenchError> {
    let ap = node.autopilot();
    if steps >= 5 * per_second && (!ap.armed() || ap.alt_above_home_m() < 1.0) {
        return Err(BenchError::DidNotFly {
            armed: ap.armed(),
            alt_m: ap.alt_above_home_m(),
        });
    }
    Ok(())
}

/// One vehicle as [`vehicle`], and the wall time it took; `camera`, if given, looks at it
/// every 10 steps as the simulation thread's observer does.
fn vehicle_with(
    seconds: f64,
    mut camera: Option<&mut dyn crate::server::pacing::Observer>,
    sensing: Sensing,
) -> Result<(String, f64), BenchError> {
    let mut node = Node::new(NodeConfig {
        params: sensing.params(ParamSet::default()),
        ..NodeConfig::default()
    });
    node.settle(SETTLE_MAX_S);
    let link = node.add_link();
    let dt = node.autopilot().flight().dt_s();
    let steps = (seconds / dt).round() as u64;
    let per_second = (1.0 / dt).round() as u64;
    let mut bytes = Vec::with_capacity(1 << 20);
    let mut frames = 0u64;
    let started = Instant::now();
    for k in 0..steps {
        fly(&mut node, link, k, per_second);
        node.step();
        frames += encode_outbox(&mut node, &mut bytes);
        if k % 10 == 0
            && let Some(c) = camera.as_deref_mut()
        {
            c.look(Instant::now(), &mut std::iter::once(&node));
        }
    }
    let wall = started.elapsed().as_secs_f64();
    check_flew(&node, steps, per_second)?;
    Ok((
        format!(
            "{}, {:.0} frames/s of simulation",
            rtf_line(
                &format!("one vehicle{}, autopilot + telemetry", sensing.label()),
                steps,
                seconds,
                wall
            ),
            frames as f64 / seconds
        ),
        wall,
    ))
}

/// A camera whose looks are timed: what the simulation thread spends on the view.
struct TimedCamera {
    camera: crate::web::feed::Camera,
    spent_s: f64,
}

impl crate::server::pacing::Observer for TimedCamera {
    fn look(&mut self, now: Instant, nodes: &mut dyn Iterator<Item = &Node>) {
        crate::server::pacing::Observer::look(&mut self.camera, now, nodes);
        self.spent_s += now.elapsed().as_secs_f64();
    }
}

/// What the live view costs the simulation: the vehicle flown as `vehicle` with a page's
/// subscription open, so that the camera takes its 60 snapshots a wall second, and a reader
/// thread serialising each as the page's connection does. The time the simulation thread
/// spends in the camera (every 10 steps, due or not) is the cost; the host's noise does not
/// enter it as it would a difference of two runs.
fn view(seconds: f64) -> Result<String, BenchError> {
    use crate::web::feed::{Camera, Feed};
    use std::sync::atomic::{AtomicBool, Ordering};
    let feed = Feed::new(1);
    let mut viewer = feed.subscribe();
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let reader = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let (mut n, mut bytes) = (0u64, 0usize);
            while !stop.load(Ordering::Relaxed) {
                if viewer.rx.has_changed().unwrap_or(false) {
                    let snap = viewer.rx.borrow_and_update().clone();
                    bytes += serde_json::to_string(&*snap).map_or(0, |j| j.len());
                    n += 1;
                } else {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
            }
            (n, bytes)
        })
    };
    let mut camera = TimedCamera {
        camera: Camera::new(feed),
        spent_s: 0.0,
    };
    let (_, wall_s) = vehicle_with(seconds, Some(&mut camera), Sensing::Truth)?;
    stop.store(true, Ordering::Relaxed);
    let (snapshots, bytes) = reader.join().unwrap_or((0, 0));
    Ok(format!(
        "{:<34} {:>9.0}x real time, {:.2} % of the simulation thread's time in the view's \
         camera ({snapshots} snapshots of {} bytes in {wall_s:.2} s)",
        "one vehicle, live view at 60 Hz",
        seconds / wall_s,
        100.0 * camera.spent_s / wall_s,
        bytes / snapshots.max(1) as usize,
    ))
}

/// A headless scenario (hover with the plates moving), CSV at 50 Hz, into a temporary folder.
fn headless(seconds: f64) -> Result<String, scenario::ScenarioError> {
    let text = format!(
        "duration_s = {seconds}\noutput_rate_hz = 50\n[start]\naltitude_m = 10\n\
         [[event]]\nt_s = 1\nplates = {{ ep1_m = 0.1 }}\n"
    );
    let dir = std::env::temp_dir().join(format!("svquad-bench-{}", std::process::id()));
    let file = dir.join("bench.toml");
    let write_err = |path: &std::path::Path, source| scenario::ScenarioError::Write {
        path: path.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(&dir).map_err(|e| write_err(&dir, e))?;
    std::fs::write(&file, text).map_err(|e| write_err(&file, e))?;
    let started = Instant::now();
    let summary = scenario::run_file(
        &file,
        &dir.join("out"),
        None,
        &scenario::RunOptions::default(),
    );
    let wall = started.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    let summary = summary?;
    Ok(rtf_line(
        "headless scenario, CSV at 50 Hz",
        (seconds * 1000.0) as u64,
        seconds,
        wall.max(summary.wall_s),
    ))
}

/// `n` complete vehicles flying together, each flown as [`vehicle`] and its telemetry built
/// and encoded, the fleet shared among the cores as `svquad run --count` shares it.
fn fleet(n: usize, seconds: f64) -> Result<String, BenchError> {
    struct Member {
        node: Node,
        bytes: Vec<u8>,
        frames: u64,
    }
    let mut fleet: Vec<Member> = (0..n)
        .map(|i| {
            let mut node = Node::new(NodeConfig {
                sysid: (i % 254 + 1) as u8,
                ..NodeConfig::default()
            });
            node.add_link();
            Member {
                node,
                bytes: Vec::with_capacity(1 << 16),
                frames: 0,
            }
        })
        .collect();
    // On the estimate, as `svquad run` flies them, each converged before the clock starts.
    crate::server::pacing::step_all_of(&mut fleet, |m| m.node.settle(SETTLE_MAX_S));
    let dt = fleet
        .first()
        .map_or(1e-3, |m| m.node.autopilot().flight().dt_s());
    let steps = (seconds / dt).round() as u64;
    let per_second = (1.0 / dt).round() as u64;
    let started = Instant::now();
    for k in 0..steps {
        crate::server::pacing::step_all_of(&mut fleet, |m| {
            fly(&mut m.node, 0, k, per_second);
            m.node.step();
            m.frames += encode_outbox(&mut m.node, &mut m.bytes);
        });
    }
    let wall = started.elapsed().as_secs_f64();
    for m in &fleet {
        check_flew(&m.node, steps, per_second)?;
    }
    let frames: u64 = fleet.iter().map(|m| m.frames).sum();
    Ok(format!(
        "{:<34} {:>9.2}x real time, {:.0} frames/s of simulation ({:.2} µs per vehicle-step, {} thread(s))",
        format!("{n} vehicles flying, with telemetry"),
        seconds / wall,
        frames as f64 / seconds,
        wall * 1e6 / (steps as f64 * n as f64),
        crate::server::pacing::threads_for(n),
    ))
}

/// Longest a benchmark's vehicle is given for its estimator to converge before the clock
/// starts, s of simulation time.
const SETTLE_MAX_S: f64 = 60.0;

/// Runs every measurement and returns the report, one figure per line.
pub fn run(cfg: &BenchConfig) -> Result<String, BenchError> {
    let wanted = |w| cfg.only.is_empty() || cfg.only.contains(&w);
    let mut out = String::new();
    if wanted(Workload::Paper) {
        let _ = writeln!(out, "{}", flight_loop(0, cfg.seconds));
    }
    if wanted(Workload::Multibody) {
        let _ = writeln!(out, "{}", flight_loop(1, cfg.seconds));
    }
    if wanted(Workload::Vehicle) {
        let _ = writeln!(out, "{}", vehicle(cfg.seconds, Sensing::Truth)?);
        let _ = writeln!(out, "{}", vehicle(cfg.seconds, Sensing::Ekf)?);
    }
    if wanted(Workload::View) {
        let _ = writeln!(out, "{}", view(cfg.seconds)?);
    }
    if wanted(Workload::Headless) {
        let _ = writeln!(out, "{}", headless(cfg.seconds)?);
    }
    if wanted(Workload::Batch) {
        let cores = std::thread::available_parallelism().map_or(1, usize::from);
        for sensing in [Sensing::Truth, Sensing::Ekf] {
            for &n in &cfg.batches {
                let one = batch(n, cfg.fleet_seconds, 1, sensing)?;
                let _ = writeln!(out, "{}", one.0);
                if cores > 1 {
                    let all = batch(n, cfg.fleet_seconds, cores, sensing)?;
                    let _ = writeln!(out, "{} ({:.2}x one thread)", all.0, all.1 / one.1);
                }
            }
        }
    }
    if wanted(Workload::Fleets) {
        for &n in &cfg.fleets {
            let _ = writeln!(out, "{}", fleet(n, cfg.fleet_seconds)?);
        }
    }
    Ok(out)
}
