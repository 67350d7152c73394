//! The research interface: one vehicle for a program to fly ([`Sim`]), many stepped together
//! ([`Batch`]) and parameter sweeps ([`Sweep`]) on every core: what the Python package and
//! `svquad sweep` are made of.
//!
//! Built on the scenario room's [`crate::scenario::Craft`] and its file format, and on the
//! battery's power model for a sweep's energy; knows nothing of MAVLink, sockets or the
//! autopilot's modes. Deterministic: a batch's states and a sweep's table are the same on any number
//! of threads.
//!
//! Depends on: textfile, params, model, control, vehicle, scenario.

mod batch;
mod error;
mod metrics;
mod sim;
mod spec;
mod sweep;

pub use batch::{Batch, BatchError, STATE_COLUMNS};
pub use error::LabError;
pub use metrics::{Metric, MetricKind};
pub use sim::{Sim, check_action, check_start, params_from, plate_mode, with_param, with_seed};
pub use spec::{MAX_RUNS, PlotSpec, Shown, SpecError, Sweep};
pub use sweep::{
    RunResult, SweepSummary, TABLE_FILE, header, run, run_one, run_range, table_csv, write_files,
};
