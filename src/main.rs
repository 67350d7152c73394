//! The svquad binary: parses flags and hands over to the library.

use anyhow::Result;
use clap::Parser;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use svquad::cli::{Cli, Subcommand};
use svquad::scenario::{RunOptions, ScenarioError};

fn main() -> ExitCode {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .init();
    // The signal that stopped a scenario, if one did.
    let signal = Arc::new(AtomicUsize::new(0));
    match run(cli.command, &cli.run, &signal) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("Error: {}", report(&e));
            match e.downcast_ref::<ScenarioError>() {
                // What a shell reports for a program a signal stopped: 128 + its number.
                Some(ScenarioError::Interrupted { .. }) => {
                    ExitCode::from(128 + signal.load(Ordering::Relaxed).min(127) as u8)
                }
                _ => ExitCode::FAILURE,
            }
        }
    }
}

fn run(
    command: Option<Subcommand>,
    default_run: &svquad::cli::RunArgs,
    signal: &Arc<AtomicUsize>,
) -> Result<()> {
    match command {
        Some(Subcommand::Params) => {
            print!("{}", svquad::params::defaults_file_text());
            Ok(())
        }
        Some(Subcommand::View { path, web }) => svquad::web::serve_replay(&path, &web),
        Some(Subcommand::Scenario {
            file,
            out,
            params,
            view,
            web,
        }) => {
            let stop = Arc::new(AtomicBool::new(false));
            watch_stop_signals(Arc::clone(&stop), Arc::clone(signal))?;
            let opts = RunOptions {
                progress: true,
                stop: Some(stop),
            };
            let summary = svquad::scenario::run_file(&file, &out, params.as_deref(), &opts)?;
            println!("{summary}");
            if let Some(warning) = summary.warning() {
                eprintln!("warning: {warning}");
            }
            if view {
                return svquad::web::serve_replay(&out, &web);
            }
            Ok(())
        }
        Some(Subcommand::Sweep {
            file,
            out,
            jobs,
            traces,
        }) => {
            let summary = svquad::lab::run(&file, &out, jobs.map(usize::from), traces)?;
            println!("{summary}");
            Ok(())
        }
        Some(Subcommand::Bench {
            seconds,
            fleets,
            fleet_seconds,
            batches,
            only,
        }) => {
            let cfg = svquad::bench::BenchConfig {
                seconds,
                fleets,
                fleet_seconds,
                batches,
                only,
            };
            print!("{}", svquad::bench::run(&cfg)?);
            Ok(())
        }
        Some(Subcommand::Run(args)) => svquad::app::run(svquad::app::RunConfig::from_args(&args)?),
        None => svquad::app::run(svquad::app::RunConfig::from_args(default_run)?),
    }
}

/// A second SIGINT or SIGTERM this soon after the first is the same request again:
/// GNU `timeout` signals the process and then its process group, which holds the process,
/// so one timeout delivers two.
const SAME_REQUEST_WITHIN: Duration = Duration::from_secs(1);

/// Watches for SIGINT and SIGTERM on a thread of its own. The first asks the scenario run to
/// stop and clean up, and is remembered for the exit status; one that follows within
/// [`SAME_REQUEST_WITHIN`] is ignored; one after that ends the process at once, should the
/// clean-up hang (its temporary files are then left for the next run to remove).
fn watch_stop_signals(stop: Arc<AtomicBool>, signal: Arc<AtomicUsize>) -> Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            let mut first: Option<Instant> = None;
            for sig in signals.forever() {
                match first {
                    None => {
                        signal.store(sig as usize, Ordering::Relaxed);
                        stop.store(true, Ordering::Relaxed);
                        first = Some(Instant::now());
                    }
                    Some(at) if at.elapsed() >= SAME_REQUEST_WITHIN => {
                        std::process::exit(128 + sig);
                    }
                    Some(_) => {}
                }
            }
        })?;
    Ok(())
}

/// The error, followed by those of its causes that add to what it already says, on one line.
/// No backtrace: these are errors in what the program was given or found, not in it.
fn report(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}
