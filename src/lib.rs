//! svquad: a software-in-the-loop simulator of a structure-varying quadrotor that presents
//! itself as a PX4 autopilot over MAVLink.
//!
//! # The rooms, lowest first
//!
//! Each depends only on the rooms above it in this list (the test `tests/architecture.rs`
//! keeps the files free of import cycles):
//!
//! | module | what it is |
//! |---|---|
//! | [`params`] | the parameter declaration, files and persistent store |
//! | [`model`] | the plant: rigid body, plates, motors, environment (paper and multibody) |
//! | [`control`] | pure control laws: PID, attitude, position, mixer, plate PID and assist |
//! | [`flight`] | the flight loop: plant and controller stepped together at the fixed rate |
//! | [`vehicle`] | the autopilot: commander, navigator, land detector, failsafes, setpoints |
//! | [`ulog`] | flight logs: PX4's ULog format, one file per flight, written off the step |
//! | [`mavlink`] | one vehicle as a MAVLink node: codec, signing, one file per service, and mission files (QGC `.plan`, `QGC WPL 110`) |
//! | [`server`] | the real-time side: socket links, the pacing thread, the telemetry log |
//! | [`scenario`] | the headless runner: format, trace, output files, the [`scenario::Craft`] it flies |
//! | [`lab`] | the research interface: batches of vehicles and parameter sweeps on every core |
//! | [`web`] | the live view in the browser: HTTP and WebSocket server, snapshots, replays |
//! | [`bench`], [`app`], [`cli`] | the benchmarks, `svquad run` put together, the flags |
//!
//! # How data flows in `svquad run`
//!
//! ```text
//! sockets ─▶ server::links (frames out of bytes) ─▶ server::pacing (one thread, paced)
//!   ─▶ mavlink::Node::receive (codec, signing, services) ─▶ vehicle::Autopilot::command
//!   ─▶ Autopilot::step: failsafes → navigator → setpoint → flight::FlightLoop::step
//!        (control::Controller → model::Plant) → battery → land detector
//!   ─▶ mavlink telemetry and replies ─▶ Node::write_frames (numbered, signed bytes)
//!   ─▶ server::links ─▶ sockets
//! ```
//!
//! Everything from the node down is synchronous and deterministic, on simulation time; the
//! wall clock is read only by [`server`] (see [`vehicle::inputs`] for the one place the
//! vehicle hears of it).

pub mod app;
pub mod bench;
pub mod cli;
pub mod control;
pub mod flight;
pub mod lab;
pub mod mavlink;
pub mod model;
pub mod params;
pub mod scenario;
pub mod server;
pub mod textfile;
pub mod ulog;
pub mod vehicle;
pub mod web;
