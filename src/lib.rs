//! svquad: a software-in-the-loop simulator of a structure-varying quadrotor that presents
//! itself as a PX4 autopilot over MAVLink.
//!
//! # The rooms
//!
//! The module map (what each room is, and the order in which rooms may depend on each other)
//! and how data flows through `svquad run` are written once, in `docs/architecture.md`; each
//! room's header says which rooms it uses, and `tests/architecture.rs` checks both against
//! the code. Everything from the MAVLink node down is synchronous and deterministic, on
//! simulation time; the wall clock is read only by [`server`] (see [`vehicle::inputs`] for
//! the one place the vehicle hears of it).

pub mod app;
pub mod bench;
pub mod cli;
pub mod control;
pub mod estimator;
pub mod flight;
pub mod lab;
pub mod mavlink;
pub mod model;
pub mod params;
pub mod scenario;
pub mod sensors;
pub mod server;
pub mod textfile;
pub mod ulog;
pub mod vehicle;
pub mod web;
