//! The svquad binary: parses flags and hands over to the library.

use anyhow::Result;
use clap::Parser;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use svquad::cli::{Cli, Command};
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
    command: Option<Command>,
    default_run: &svquad::cli::RunArgs,
    signal: &Arc<AtomicUsize>,
) -> Result<()> {
    match command {
        Some(Command::Params) => {
            print!("{}", svquad::params::defaults_file_text());
            Ok(())
        }
        Some(Command::Scenario { file, out, params }) => {
            let stop = Arc::new(AtomicBool::new(false));
            for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
                // The first signal asks the run to stop and clean up; should that hang, a
                // second one ends the process at once (the order of the two matters).
                signal_hook::flag::register_conditional_shutdown(
                    sig,
                    128 + sig,
                    Arc::clone(&stop),
                )?;
                signal_hook::flag::register_usize(sig, Arc::clone(signal), sig as usize)?;
                signal_hook::flag::register(sig, Arc::clone(&stop))?;
            }
            let opts = RunOptions {
                progress: true,
                stop: Some(stop),
            };
            let summary = svquad::scenario::run_file(&file, &out, params.as_deref(), &opts)?;
            println!("{summary}");
            Ok(())
        }
        Some(Command::Bench {
            seconds,
            fleets,
            fleet_seconds,
            only,
        }) => {
            let cfg = svquad::bench::BenchConfig {
                seconds,
                fleets,
                fleet_seconds,
                only,
            };
            print!("{}", svquad::bench::run(&cfg)?);
            Ok(())
        }
        Some(Command::Run(args)) => svquad::app::run(svquad::app::RunConfig::from_args(&args)?),
        None => svquad::app::run(svquad::app::RunConfig::from_args(default_run)?),
    }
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
