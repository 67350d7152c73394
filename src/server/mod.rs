//! The real-time side of `svquad run`: socket links, the thread that paces the vehicles to the
//! wall clock, and the telemetry log.
//!
//! May depend on [`crate::mavlink`] (the nodes it steps and the frames it carries) and on the
//! standard library's clocks; nothing below it depends on this module. The vehicles inside
//! never read a clock: see [`pacing`] for how the two clocks meet.
//!
//! Depends on: mavlink.

pub mod links;
pub mod pacing;
pub mod tlog;
