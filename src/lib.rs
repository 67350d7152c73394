//! svquad: a software-in-the-loop simulator of a structure-varying quadrotor.
//!
//! The library holds the deterministic core — plant ([`model`]), control laws ([`control`]),
//! parameters ([`params`]) — and the headless scenario runner ([`scenario`]).

pub mod app;
pub mod bench;
pub mod cli;
pub mod control;
pub mod flight;
pub mod mavlink;
pub mod mission_files;
pub mod model;
pub mod params;
pub mod scenario;
pub mod server;
pub mod textfile;
pub mod vehicle;
