//! The headless scenario runner: a TOML file of timed events flown as fast as the machine
//! allows, written out as `trace.csv` and `plot.svg`.
//!
//! Built on [`crate::flight::FlightLoop`] and the parameter declaration; knows nothing of
//! MAVLink, sockets or the autopilot's modes. The simulation itself ([`run`], [`simulate`])
//! is deterministic and file-free; only [`run_file`] touches the disk and the wall clock.
//! The file format is documented in the README ("Headless scenarios").
//!
//! Depends on: textfile, params, model, control, sensors, flight.

mod craft;
mod format;
mod headless;
mod output;
mod raw;
pub mod rules;

pub(crate) use raw::SourceText;
mod trace;

pub use craft::Craft;
pub use format::{DEFAULT_OUTPUT_RATE_HZ, Event, EventAction, ParamOverride, Scenario, Start};
pub use headless::{
    Flown, HARD_TOUCHDOWN_MPS, HARD_TOUCHDOWN_TILT_RAD, PROGRESS_EVERY_STEPS, RunSize, is_hard,
    run, run_size, simulate,
};
pub use output::{CsvSink, PlotData, PlotError, csv_header, push_fixed, push_row, render_svg};
pub use trace::{COLUMNS, DECIMALS, Row, Trace, nearest_row};

use crate::model::{Divergence, Touchdown};
use crate::params::{ParamFileError, ParamSet, parse_overlay};
use std::fmt;
use std::fs;
use std::io::{self, BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};
use std::thread;
use std::time::{Duration, Instant};

/// Where in an input file something is: `origin`, or `origin:line:column`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file's name as given (or another origin name).
    pub origin: String,
    /// 1-based line and column (in characters), when known.
    pub line_col: Option<(usize, usize)>,
}

impl Location {
    /// A position inside `origin`.
    pub fn at(origin: &str, line: usize, column: usize) -> Location {
        Location {
            origin: origin.to_string(),
            line_col: Some((line, column)),
        }
    }

    /// The file as a whole.
    pub fn file(origin: &str) -> Location {
        Location {
            origin: origin.to_string(),
            line_col: None,
        }
    }

    /// The 1-based line, when known.
    pub fn line(&self) -> Option<usize> {
        self.line_col.map(|(l, _)| l)
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line_col {
            Some((l, c)) => write!(f, "{}:{l}:{c}", self.origin),
            None => write!(f, "{}", self.origin),
        }
    }
}

/// Why a scenario could not be run or its results not written.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The scenario or the parameter file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// The scenario is not valid: bad syntax, unknown key, bad value, events out of order.
    #[error("{at}: {message}")]
    Invalid {
        /// Where.
        at: Location,
        /// What is wrong.
        message: String,
    },
    /// The `--params` overlay has a bad line.
    #[error("{path}: {source}")]
    ParamFile {
        /// The overlay file.
        path: PathBuf,
        /// The bad line.
        source: ParamFileError,
    },
    /// An output file could not be written (the existing outputs are left as they were).
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// The plot could not be drawn.
    #[error("cannot draw the plot: {0}")]
    Plot(#[from] PlotError),
    /// The physics diverged under the scenario's parameters (nothing is written).
    #[error(transparent)]
    Diverged(#[from] Divergence),
    /// The run was asked to stop ([`RunOptions::stop`]) before it ended (nothing is written).
    #[error(
        "interrupted after {sim_time_s:.3} s simulated; nothing was written, and the output \
         folder is as it was"
    )]
    Interrupted {
        /// Simulated time when the run stopped, s.
        sim_time_s: f64,
    },
}

impl ScenarioError {
    /// The location of an invalid-scenario error, if that is what this is.
    pub fn location(&self) -> Option<&Location> {
        match self {
            ScenarioError::Invalid { at, .. } => Some(at),
            _ => None,
        }
    }
}

/// What a run of [`run_file`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// Simulated time, s.
    pub sim_duration_s: f64,
    /// Simulation steps taken.
    pub steps: u64,
    /// Trace rows written.
    pub rows: u64,
    /// Wall-clock time of the whole run, outputs included, s.
    pub wall_s: f64,
    /// Simulated time per wall-clock time, outputs included.
    pub real_time_factor: f64,
    /// The trace written.
    pub trace_csv: PathBuf,
    /// The plot written.
    pub plot_svg: PathBuf,
    /// The touchdowns no real vehicle would survive ([`is_hard`]), in time order.
    pub hard_touchdowns: Vec<Touchdown>,
}

impl RunSummary {
    /// What the user should know about the run beyond the summary: a touchdown no real
    /// vehicle would survive, which the ground model still stopped level and still.
    pub fn warning(&self) -> Option<String> {
        let first = self.hard_touchdowns.first()?;
        let more = match self.hard_touchdowns.len() {
            1 => String::new(),
            2 => " (and once more later)".to_string(),
            n => format!(" (and {} more times later)", n - 1),
        };
        Some(format!(
            "the vehicle hit the ground at t = {:.3} s at {:.1} m/s, tilted {:.2} rad from \
             level{more}: a crash, not a landing (beyond {HARD_TOUCHDOWN_MPS} m/s or \
             {HARD_TOUCHDOWN_TILT_RAD} rad). The ground model stops the vehicle level and still \
             whatever the impact, so the trace after it is not a flight a real vehicle would fly",
            first.time_s, first.speed_mps, first.tilt_rad
        ))
    }
}

impl fmt::Display for RunSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // A run too short to outlast its start-up can be slower than real time: keep its
        // figure's first digits rather than print 0.
        let places = if self.real_time_factor >= 10.0 { 0 } else { 2 };
        write!(
            f,
            "{:.3} s simulated in {} step{}, {:.3} s wall ({:.places$}x real time); wrote {} ({} rows) and {}",
            self.sim_duration_s,
            self.steps,
            if self.steps == 1 { "" } else { "s" },
            self.wall_s,
            self.real_time_factor,
            self.trace_csv.display(),
            self.rows,
            self.plot_svg.display()
        )
    }
}

/// The trace's file name inside the output folder.
pub const TRACE_FILE: &str = "trace.csv";
/// The plot's file name inside the output folder.
pub const PLOT_FILE: &str = "plot.svg";

/// How [`run_file`] runs, beyond what it reads and writes.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Draw a progress bar on stderr when it is a terminal and the run takes a while.
    pub progress: bool,
    /// Once this is set (by a signal handler, say), the run stops at its next trace row, or
    /// within [`PROGRESS_EVERY_STEPS`] steps when the rows are further apart, with
    /// [`ScenarioError::Interrupted`], and its temporary files are removed.
    pub stop: Option<Arc<AtomicBool>>,
}

/// Reads the scenario at `path`, overlays `params_overlay` (a `NAME VALUE` file) on the
/// default parameters, runs it and writes `trace.csv` and `plot.svg` into `out_dir`
/// (created if missing). Both files are written under temporary names and renamed at the
/// end, so an error leaves the folder's existing files as they were, and a folder the run
/// created is removed again.
pub fn run_file(
    path: &Path,
    out_dir: &Path,
    params_overlay: Option<&Path>,
    opts: &RunOptions,
) -> Result<RunSummary, ScenarioError> {
    let wall = Instant::now();
    let (scenario, params) = read_scenario(path, params_overlay)?;
    let size = run_size(&scenario, &params);

    if out_dir.exists() && !out_dir.is_dir() {
        return Err(write_error(out_dir)(io::ErrorKind::NotADirectory.into()));
    }
    // Each output replaces a file (or is new): were one of them a folder, its rename would
    // fail after the other's had replaced the earlier output, and the two would not match.
    for name in [TRACE_FILE, PLOT_FILE] {
        let dest = out_dir.join(name);
        if dest.is_dir() {
            return Err(write_error(&dest)(io::ErrorKind::IsADirectory.into()));
        }
    }
    // The folders this run creates, innermost first, to be removed again if it fails.
    let created: Vec<&Path> = out_dir
        .ancestors()
        .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
        .collect();
    fs::create_dir_all(out_dir).map_err(write_error(out_dir))?;
    remove_abandoned_temporaries(out_dir);
    let trace_path = out_dir.join(TRACE_FILE);
    let plot_path = out_dir.join(PLOT_FILE);
    let pid = std::process::id();
    let tmp_trace = out_dir.join(temporary_name(TRACE_FILE, pid));
    let tmp_plot = out_dir.join(temporary_name(PLOT_FILE, pid));

    // The open files hold their locks until both are renamed.
    let result = create_locked(&tmp_trace).and_then(|trace| {
        let plot = create_locked(&tmp_plot)?;
        let hard_touchdowns = write_outputs(
            &scenario,
            &params,
            size,
            (&trace, &tmp_trace),
            (&plot, &tmp_plot),
            opts,
        )?;
        rename(&tmp_trace, &trace_path)?;
        rename(&tmp_plot, &plot_path)?;
        Ok(hard_touchdowns)
    });
    let hard_touchdowns = match result {
        Ok(t) => t,
        Err(e) => {
            let _ = fs::remove_file(&tmp_trace);
            let _ = fs::remove_file(&tmp_plot);
            for folder in created {
                // Only if empty: anything else put there meanwhile stays.
                let _ = fs::remove_dir(folder);
            }
            return Err(e);
        }
    };
    let wall_s = wall.elapsed().as_secs_f64();
    Ok(RunSummary {
        sim_duration_s: size.steps as f64 / f64::from(params.rate_hz),
        steps: size.steps,
        rows: size.rows,
        wall_s,
        real_time_factor: size.steps as f64 / f64::from(params.rate_hz) / wall_s.max(1e-9),
        trace_csv: trace_path,
        plot_svg: plot_path,
        hard_touchdowns,
    })
}

/// Reads the scenario at `path` and resolves its parameters: the defaults, the
/// `params_overlay` file (`NAME VALUE` lines) if given, then the scenario's own overrides.
pub fn read_scenario(
    path: &Path,
    params_overlay: Option<&Path>,
) -> Result<(Scenario, ParamSet), ScenarioError> {
    let read = |p: &Path| {
        crate::textfile::read(p).map_err(|source| ScenarioError::Read {
            path: p.to_path_buf(),
            source,
        })
    };
    let text = read(path)?;
    let scenario = Scenario::from_toml_str(&text, &path.display().to_string())?;
    let base = match params_overlay {
        None => ParamSet::headless(),
        Some(p) => {
            let text = read(p)?;
            let in_file = |source| ScenarioError::ParamFile {
                path: p.to_path_buf(),
                source,
            };
            let base = parse_overlay(&text, &ParamSet::headless()).map_err(in_file)?;
            scenario.check_overlay(&text).map_err(in_file)?;
            base
        }
    };
    let params = scenario.resolve_params(&base)?;
    Ok((scenario, params))
}

/// Reads and runs the scenario at `path` as [`run_file`] does, keeping its rows in memory
/// instead of writing them.
pub fn run_path(path: &Path, params_overlay: Option<&Path>) -> Result<Trace, ScenarioError> {
    let (scenario, params) = read_scenario(path, params_overlay)?;
    // The overrides are already in `params`; applying them again changes nothing.
    run(&scenario, &params)
}

/// The name a run with process id `pid` writes `file` under until it renames it.
fn temporary_name(file: &str, pid: u32) -> String {
    format!(".{file}.{pid}.tmp")
}

/// Whether `name` is a temporary name of one of the outputs, whatever the process.
fn is_temporary_name(name: &str) -> bool {
    [TRACE_FILE, PLOT_FILE].into_iter().any(|file| {
        name.strip_prefix('.')
            .and_then(|n| n.strip_prefix(file))
            .and_then(|n| n.strip_prefix('.'))
            .and_then(|n| n.strip_suffix(".tmp"))
            .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// A temporary file untouched for this long, and locked by no run, was left by a run that
/// was killed outright.
const ABANDONED_AFTER: Duration = Duration::from_secs(10);

/// Creates a temporary output file and locks it for as long as it is open, which tells
/// [`remove_abandoned_temporaries`] that its run is alive. Where the file system has no
/// locks, the run goes on without one (and its file is then never taken for abandoned).
fn create_locked(path: &Path) -> Result<fs::File, ScenarioError> {
    let file = fs::File::create(path).map_err(write_error(path))?;
    let _ = file.try_lock();
    Ok(file)
}

/// Removes the temporary files that runs killed outright (SIGKILL, the kernel's out-of-memory
/// killer, a power cut) left in `out_dir`: those no live run holds a lock on and that have
/// not been written to for [`ABANDONED_AFTER`]. Other runs' files, and anything that is not
/// a plain file with an output's temporary name, stay.
fn remove_abandoned_temporaries(out_dir: &Path) {
    let Ok(entries) = fs::read_dir(out_dir) else {
        return;
    };
    for entry in entries.flatten() {
        // Only plain files, as a run makes them (not what a symlink points at, say).
        let plain = entry.file_type().is_ok_and(|t| t.is_file());
        if !plain || !entry.file_name().to_str().is_some_and(is_temporary_name) {
            continue;
        }
        let path = entry.path();
        let Ok(file) = fs::File::open(&path) else {
            continue;
        };
        // A run locks its file just after it creates it: only an old file can be one whose
        // lock is not yet taken, and it is one no run holds if the lock can be had.
        let idle = file
            .metadata()
            .and_then(|m| m.modified())
            .is_ok_and(|t| t.elapsed().is_ok_and(|age| age >= ABANDONED_AFTER));
        if idle && file.try_lock().is_ok() {
            let _ = fs::remove_file(&path);
        }
    }
}

fn rename(from: &Path, to: &Path) -> Result<(), ScenarioError> {
    fs::rename(from, to).map_err(write_error(to))
}

/// [`ScenarioError::Write`] of `path`, for `map_err`. The path is copied only when there is
/// an error, which matters for the trace: it is written row by row.
fn write_error(path: &Path) -> impl Fn(io::Error) -> ScenarioError + '_ {
    move |source| ScenarioError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// Rows handed from the simulation to the writer at a time: enough that the hand-over costs
/// nothing measurable per step, few enough to keep little in memory.
const ROWS_PER_BATCH: usize = 256;

/// Why the simulation stopped early inside [`write_outputs`].
enum Halt {
    /// The physics diverged.
    Diverged(Divergence),
    /// The writer stopped; its own result says why.
    Writer,
    /// [`RunOptions::stop`] was set.
    Stopped {
        /// Simulated time of the row or progress tick that saw it, s.
        sim_time_s: f64,
    },
}

impl From<Divergence> for Halt {
    fn from(d: Divergence) -> Halt {
        Halt::Diverged(d)
    }
}

/// Flies the scenario and writes its trace and its plot into these open files (named by
/// their paths, for errors).
///
/// The simulation runs on this thread while a second one formats the CSV and gathers the
/// plot's points, fed rows in batches of [`ROWS_PER_BATCH`]: the rows are the same and in
/// the same order as on one thread, so the files are too. An error on either side stops
/// both.
fn write_outputs(
    scenario: &Scenario,
    params: &ParamSet,
    size: RunSize,
    (trace_file, tmp_trace): (&fs::File, &Path),
    (plot_file, tmp_plot): (&fs::File, &Path),
    opts: &RunOptions,
) -> Result<Vec<Touchdown>, ScenarioError> {
    let file = trace_file.try_clone().map_err(write_error(tmp_trace))?;
    let mut csv = CsvSink::new(
        BufWriter::with_capacity(1 << 16, file),
        scenario.output_decimals,
    )
    .map_err(write_error(tmp_trace))?;
    let mut bar = Progress::new(opts.progress, size.steps);
    // Checked at each row and at each progress tick, whichever comes first.
    let stop_at = |sim_time_s: f64| {
        let asked = opts
            .stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed));
        if asked {
            Err(Halt::Stopped { sim_time_s })
        } else {
            Ok(())
        }
    };
    let rate_hz = f64::from(params.rate_hz);
    let (to_writer, batches) = mpsc::sync_channel::<Vec<Row>>(4);

    let (simulated, written) = thread::scope(|s| {
        let writer = s.spawn(move || {
            let mut plot = PlotData::new(size.rows);
            for batch in batches {
                for row in &batch {
                    plot.push(row);
                    csv.row(row).map_err(write_error(tmp_trace))?;
                }
            }
            csv.finish().map_err(write_error(tmp_trace))?;
            Ok::<PlotData, ScenarioError>(plot)
        });
        let mut batch = Vec::with_capacity(ROWS_PER_BATCH);
        let simulated = simulate(
            scenario,
            params,
            |row: &Row| {
                stop_at(row.t_s)?;
                batch.push(*row);
                if batch.len() == ROWS_PER_BATCH {
                    let full = std::mem::replace(&mut batch, Vec::with_capacity(ROWS_PER_BATCH));
                    to_writer.send(full).map_err(|_| Halt::Writer)?;
                }
                Ok(())
            },
            |done| {
                bar.update(done);
                stop_at(done as f64 / rate_hz)
            },
        )
        .and_then(|flown| {
            to_writer.send(batch).map_err(|_| Halt::Writer)?;
            Ok(flown)
        });
        // Closing the channel ends the writer's loop, after the last rows when all went well.
        drop(to_writer);
        let written = writer
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (simulated, written)
    });
    bar.finish();
    let (flown, plot) = match (simulated, written) {
        (Err(Halt::Diverged(d)), _) => return Err(d.into()),
        (_, Err(e)) => return Err(e),
        (Err(Halt::Stopped { sim_time_s }), Ok(_)) => {
            return Err(ScenarioError::Interrupted { sim_time_s });
        }
        (Ok(flown), Ok(plot)) => (flown, plot),
        (Err(Halt::Writer), Ok(_)) => unreachable!("the writer stops early only on an error"),
    };

    let title = Path::new(&scenario.origin).file_name().map_or_else(
        || scenario.origin.clone(),
        |n| n.to_string_lossy().into_owned(),
    );
    let svg = render_svg(plot, &title)?;
    (&*plot_file)
        .write_all(svg.as_bytes())
        .map_err(write_error(tmp_plot))?;
    Ok(flown.hard_touchdowns)
}

/// A progress bar that appears only on a terminal, and only once the run has shown that
/// it will take longer than [`Progress::SHOW_AFTER`].
struct Progress {
    enabled: bool,
    total: u64,
    started: Instant,
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    const SHOW_AFTER: Duration = Duration::from_millis(500);

    fn new(wanted: bool, total: u64) -> Progress {
        Progress {
            enabled: wanted && io::stderr().is_terminal(),
            total,
            started: Instant::now(),
            bar: None,
        }
    }

    fn update(&mut self, done: u64) {
        if !self.enabled {
            return;
        }
        if self.bar.is_none() {
            let elapsed = self.started.elapsed();
            let fraction = done as f64 / self.total.max(1) as f64;
            // Show the bar once the projected total passes the threshold.
            if fraction <= 0.0 || elapsed.as_secs_f64() / fraction < Self::SHOW_AFTER.as_secs_f64()
            {
                return;
            }
            let bar = indicatif::ProgressBar::with_draw_target(
                Some(self.total),
                indicatif::ProgressDrawTarget::stderr(),
            );
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "{bar:40} {percent:>3}% simulated, eta {eta}",
            ) {
                bar.set_style(style);
            }
            self.bar = Some(bar);
        }
        if let Some(bar) = &self.bar {
            bar.set_position(done);
        }
    }

    fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_keeps_the_digits_of_a_run_slower_than_real_time() {
        let summary = |rtf: f64| RunSummary {
            sim_duration_s: 0.001,
            steps: 1,
            rows: 2,
            wall_s: 0.004,
            real_time_factor: rtf,
            trace_csv: PathBuf::from("out/trace.csv"),
            plot_svg: PathBuf::from("out/plot.svg"),
            hard_touchdowns: Vec::new(),
        };
        assert!(
            summary(0.25)
                .to_string()
                .contains("in 1 step, 0.004 s wall (0.25x real time)")
        );
        assert!(summary(1234.6).to_string().contains("(1235x real time)"));
    }
}
