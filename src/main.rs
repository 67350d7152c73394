//! The svquad binary: parses flags and hands over to the library.

use anyhow::Result;
use clap::Parser;
use svquad::cli::{Cli, Command};

fn main() -> Result<()> {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .init();
    match cli.command {
        Some(Command::Params) => {
            print!("{}", svquad::params::defaults_file_text());
            Ok(())
        }
        Some(Command::Scenario { file, out, params }) => {
            let summary = svquad::scenario::run_file(&file, &out, params.as_deref(), true)?;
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
        None => svquad::app::run(svquad::app::RunConfig::from_args(&cli.run)?),
    }
}
