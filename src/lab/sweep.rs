//! Running a sweep: its runs on every core, its summary table, its files and plots.
//!
//! Each run is flown alone ([`crate::scenario::run`]), so a run's row of the table is the
//! same whatever thread, process or machine flies it, and the table is in run order
//! whatever the number of workers. Only [`write_files`] touches the disk.

use super::spec::{PlotSpec, Shown, SpecError, Sweep};
use crate::params::ParamSet;
use crate::scenario::{CsvSink, PlotData, PlotError, Row, ScenarioError, render_svg};
use plotters::prelude::*;
use rayon::prelude::*;
use std::fs;
use std::io::{self, IsTerminal};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// One run's line of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// The run's number.
    pub run: usize,
    /// Each metric, in the sweep's order (NaN where undefined or when the run diverged).
    pub metrics: Vec<f64>,
    /// Simulated seconds flown.
    pub sim_s: f64,
    /// `ok`, or why the run ended early (its physics diverged).
    pub status: String,
    /// The trace rows, when the sweep keeps each run's trace.
    pub rows: Option<Vec<Row>>,
}

/// Flies runs `range` of `sweep` on `jobs` threads (`None`: one per core), calling
/// `progress()` after each.
pub fn run_range(
    sweep: &Sweep,
    range: Range<usize>,
    jobs: Option<usize>,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<RunResult>, SpecError> {
    if range.end > sweep.runs.len() || range.start > range.end {
        return Err(SpecError::Invalid {
            origin: sweep.origin.clone(),
            message: format!(
                "runs {}..{} asked for; the sweep has runs 0..{}",
                range.start,
                range.end,
                sweep.runs.len()
            ),
        });
    }
    let work = || {
        range
            .into_par_iter()
            .map(|run| {
                let r = run_one(sweep, run);
                progress();
                r
            })
            .collect::<Result<Vec<_>, _>>()
    };
    match jobs {
        None => work(),
        Some(j) => rayon::ThreadPoolBuilder::new()
            .num_threads(j.max(1))
            .build()
            .map_err(|e| SpecError::Invalid {
                origin: sweep.origin.clone(),
                message: format!("cannot start {j} threads: {e}"),
            })?
            .install(work),
    }
}

/// Flies run `run` of `sweep`.
pub fn run_one(sweep: &Sweep, run: usize) -> Result<RunResult, SpecError> {
    let (scenario, _) = sweep.scenario(run)?;
    // The base the scenario's own overrides go on, as `svquad scenario` without --params.
    let (rows, status) = match crate::scenario::run(&scenario, &ParamSet::headless()) {
        Ok(trace) => (trace.rows, "ok".to_string()),
        Err(ScenarioError::Diverged(d)) => (Vec::new(), d.to_string()),
        Err(source) => {
            return Err(SpecError::Run {
                origin: sweep.origin.clone(),
                run,
                values: sweep.describe(run),
                source: Box::new(source),
            });
        }
    };
    let ok = status == "ok";
    let metrics = sweep
        .metrics
        .iter()
        .map(|(_, m)| if ok { m.of(&rows) } else { f64::NAN })
        .collect();
    let sim_s = if ok {
        rows.last().map_or(0.0, |r| r.t_s)
    } else {
        f64::NAN
    };
    Ok(RunResult {
        run,
        metrics,
        sim_s,
        status,
        rows: sweep.traces.then_some(rows),
    })
}

/// The summary table's header: `run`, the varied keys, the metrics, `sim_s`, `status`.
pub fn header(sweep: &Sweep) -> Vec<String> {
    let mut h = vec!["run".to_string()];
    h.extend(sweep.keys.iter().cloned());
    h.extend(sweep.metrics.iter().map(|(n, _)| n.clone()));
    h.push("sim_s".into());
    h.push("status".into());
    h
}

/// The summary table as CSV: one line per run, in run order; reals as the shortest text
/// that reads back to the same number, so equal tables are equal files.
pub fn table_csv(sweep: &Sweep, results: &[RunResult]) -> String {
    let mut out = header(sweep).join(",");
    out.push('\n');
    for r in results {
        let mut cells = vec![r.run.to_string()];
        cells.extend(
            sweep.runs[r.run]
                .iter()
                .map(|v| csv_cell(&Shown(v).to_string())),
        );
        cells.extend(r.metrics.iter().map(|m| real(*m)));
        cells.push(real(r.sim_s));
        cells.push(csv_cell(&r.status));
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

fn real(v: f64) -> String {
    let a = v.abs();
    if v.is_nan() {
        "NaN".into()
    } else if a != 0.0 && !(1e-5..1e16).contains(&a) {
        // Rust writes every digit of a tiny or huge number without an exponent.
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// What [`run`] did.
#[derive(Clone, Debug)]
pub struct SweepSummary {
    /// Runs flown.
    pub runs: usize,
    /// Runs whose physics diverged.
    pub diverged: usize,
    /// Simulated seconds flown in all.
    pub sim_s: f64,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// The files written.
    pub files: Vec<PathBuf>,
}

impl std::fmt::Display for SweepSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} runs ({} diverged), {:.1} s simulated in {:.2} s wall ({:.0} simulated s per wall s); wrote {}",
            self.runs,
            self.diverged,
            self.sim_s,
            self.wall_s,
            self.sim_s / self.wall_s.max(1e-9),
            self.files
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

/// The summary table's file name in the output folder.
pub const TABLE_FILE: &str = "summary.csv";

/// `svquad sweep`: reads the sweep at `path`, flies every run on `jobs` threads, and writes
/// the summary table, its plots and (when asked) each run's trace into `out_dir`.
pub fn run(
    path: &Path,
    out_dir: &Path,
    jobs: Option<usize>,
    traces: bool,
) -> anyhow::Result<SweepSummary> {
    let wall = Instant::now();
    let mut sweep = Sweep::from_path(path)?;
    sweep.traces |= traces;
    let n = sweep.runs.len();
    let bar = io::stderr().is_terminal().then(|| {
        let bar = indicatif::ProgressBar::new(n as u64);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs, eta {eta}")
        {
            bar.set_style(style);
        }
        bar
    });
    let done = AtomicU64::new(0);
    let tick = || {
        done.fetch_add(1, Ordering::Relaxed);
        if let Some(b) = &bar {
            b.inc(1);
        }
    };
    let results = run_range(&sweep, 0..n, jobs, &tick)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let files = write_files(&sweep, &results, out_dir)?;
    Ok(SweepSummary {
        runs: n,
        diverged: results.iter().filter(|r| r.status != "ok").count(),
        sim_s: results
            .iter()
            .map(|r| r.sim_s)
            .filter(|s| !s.is_nan())
            .sum(),
        wall_s: wall.elapsed().as_secs_f64(),
        files,
    })
}

/// Writes the table, the plots and any traces into `out_dir` (created if missing).
pub fn write_files(
    sweep: &Sweep,
    results: &[RunResult],
    out_dir: &Path,
) -> anyhow::Result<Vec<PathBuf>> {
    let ctx = |p: &Path| format!("cannot write {}", p.display());
    use anyhow::Context;
    fs::create_dir_all(out_dir).with_context(|| ctx(out_dir))?;
    let mut files = Vec::new();
    let table = out_dir.join(TABLE_FILE);
    fs::write(&table, table_csv(sweep, results)).with_context(|| ctx(&table))?;
    files.push(table);
    for p in &sweep.plots {
        let file = out_dir.join(plot_file_name(p));
        let svg = plot_svg(sweep, results, p)
            .map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", file.display()))?;
        fs::write(&file, svg).with_context(|| ctx(&file))?;
        files.push(file);
    }
    for r in results {
        let Some(rows) = &r.rows else { continue };
        let dir = out_dir.join("runs").join(format!("{:04}", r.run));
        fs::create_dir_all(&dir).with_context(|| ctx(&dir))?;
        let scenario = dir.join("scenario.toml");
        fs::write(&scenario, sweep.scenario_text(r.run)?).with_context(|| ctx(&scenario))?;
        let (s, _) = sweep.scenario(r.run)?;
        let trace = dir.join(crate::scenario::TRACE_FILE);
        let mut csv = CsvSink::new(Vec::new(), s.output_decimals)?;
        let mut plot = PlotData::new(rows.len() as u64);
        for row in rows {
            csv.row(row)?;
            plot.push(row);
        }
        fs::write(&trace, csv.finish()?).with_context(|| ctx(&trace))?;
        let svg_path = dir.join(crate::scenario::PLOT_FILE);
        let svg = render_svg(plot, &format!("run {}: {}", r.run, sweep.describe(r.run)))
            .map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", svg_path.display()))?;
        fs::write(&svg_path, svg).with_context(|| ctx(&svg_path))?;
    }
    if results.iter().any(|r| r.rows.is_some()) {
        files.push(out_dir.join("runs"));
    }
    Ok(files)
}

fn plot_file_name(p: &PlotSpec) -> String {
    p.file.clone().unwrap_or_else(|| {
        let x = p.x.rsplit('.').next().unwrap_or(&p.x);
        format!("{}_vs_{x}.svg", p.y)
    })
}

/// Why a sweep's plot could not be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
enum SweepPlotError {
    /// The plot's x is not a varied key (the sweep file's check refuses that first).
    #[error("no such key {0}")]
    NoSuchKey(String),
    /// The plot's y is not a metric (the sweep file's check refuses that first).
    #[error("no such metric {0}")]
    NoSuchMetric(String),
    /// The key along x takes values that are not numbers.
    #[error("{0} takes values that are not numbers")]
    NotNumbers(String),
    /// No run gave the metric a finite value.
    #[error("{0} has no finite value to plot")]
    NothingFinite(String),
    /// The drawing library's error.
    #[error(transparent)]
    Draw(#[from] PlotError),
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for SweepPlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> SweepPlotError {
        SweepPlotError::Draw(e.into())
    }
}

/// A metric against a varied key, one line per value of the series key.
fn plot_svg(sweep: &Sweep, results: &[RunResult], p: &PlotSpec) -> Result<String, SweepPlotError> {
    let key_index = |k: &str| sweep.keys.iter().position(|x| x == k);
    let xi = key_index(&p.x).ok_or_else(|| SweepPlotError::NoSuchKey(p.x.clone()))?;
    let yi = sweep
        .metrics
        .iter()
        .position(|(n, _)| *n == p.y)
        .ok_or_else(|| SweepPlotError::NoSuchMetric(p.y.clone()))?;
    let si = p.series.as_deref().and_then(key_index);
    let number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    // (series label, points in x order)
    let mut lines: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for r in results {
        let values = &sweep.runs[r.run];
        let x = number(&values[xi]).ok_or_else(|| SweepPlotError::NotNumbers(p.x.clone()))?;
        let label = si.map_or_else(String::new, |s| Shown(&values[s]).to_string());
        let y = r.metrics[yi];
        let line = match lines.iter_mut().find(|(l, _)| *l == label) {
            Some(line) => line,
            None => {
                lines.push((label, Vec::new()));
                lines.last_mut().expect("just pushed")
            }
        };
        line.1.push((x, y));
    }
    for (_, pts) in &mut lines {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let finite = || {
        lines
            .iter()
            .flat_map(|(_, p)| p.iter())
            .filter(|p| p.1.is_finite())
    };
    let (x0, x1) = finite().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let (y0, y1) = finite().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.1), b.max(p.1))
    });
    if !x0.is_finite() {
        return Err(SweepPlotError::NothingFinite(p.y.clone()));
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a {
            (b - a) * 0.05
        } else {
            a.abs().max(1.0) * 0.05
        };
        (a - d, b + d)
    };
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = pad(y0, y1);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 440)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{} against {}", p.y, p.x), ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(p.x.as_str())
            .y_desc(p.y.as_str())
            .draw()?;
        for (i, (label, pts)) in lines.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let pts: Vec<(f64, f64)> = pts.iter().copied().filter(|p| p.1.is_finite()).collect();
            let series = chart.draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))?;
            if !label.is_empty() {
                let name = format!("{} = {label}", p.series.as_deref().unwrap_or(""));
                series.label(name).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                });
            }
            chart.draw_series(
                pts.iter()
                    .map(|&(x, y)| Circle::new((x, y), 3, color.filled())),
            )?;
        }
        if si.is_some() {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
        }
        root.present()?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENARIO: &str = "duration_s = 1.5\nmodel = \"paper\"\n[start]\naltitude_m = 10\n\
        [[event]]\nt_s = 0\nattitude = { roll_rad = 0.0, pitch_rad = 0.0 }\n\
        [[event]]\nt_s = 0.5\nplates = { ep1_m = 0.15 }\n";

    #[test]
    fn the_table_is_the_same_on_one_thread_as_on_two() {
        let spec = "scenario = \"sc.toml\"\n[grid]\n\"event.1.plates.ep1_m\" = [0.0, 0.05, 0.15]\n\
            [random]\ncount = 2\nseed = 9\nSIM_GUST_STD = { uniform = [0, 2] }\n\
            [metrics]\nroll = { kind = \"at\", column = \"roll_rad\", t_s = 1.5 }\n\
            tilt = { kind = \"max_tilt\", from_s = 0.5 }\nenergy = { kind = \"energy\" }\n";
        let sweep = Sweep::from_texts(spec, "s.toml", SCENARIO, "sc.toml").unwrap();
        let table = |jobs| {
            table_csv(
                &sweep,
                &run_range(&sweep, 0..6, Some(jobs), &|| ()).unwrap(),
            )
        };
        let one = table(1);
        assert_eq!(one, table(2));
        let lines: Vec<&str> = one.lines().collect();
        assert_eq!(
            lines[0],
            "run,event.1.plates.ep1_m,params.SIM_GUST_STD,energy,roll,tilt,sim_s,status"
        );
        assert_eq!(lines.len(), 7);
        // More plate, more roll (right side down), a run at a time.
        let roll = |l: &str| l.split(',').nth(4).unwrap().parse::<f64>().unwrap();
        assert!(
            roll(lines[5]) > roll(lines[3]) && roll(lines[3]) > 0.0,
            "{one}"
        );
    }
}
