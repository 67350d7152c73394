//! Command-line flags, turned once into validated settings for `main`.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// svquad: a structure-varying quadrotor SITL that presents itself as a MAVLink autopilot.
#[derive(Debug, Parser)]
#[command(version, about, long_about = None, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// What to do; without a subcommand svquad starts the vehicle (`svquad run`).
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Flags of `run`, accepted without the subcommand name.
    #[command(flatten)]
    pub run: RunArgs,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Start the simulated vehicle and its MAVLink links (the default).
    Run(RunArgs),
    /// Run a scenario file headless, as fast as the machine allows.
    Scenario {
        /// The scenario file (TOML).
        file: PathBuf,
        /// Output folder for trace.csv and plot.svg.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Parameter file overlaid on the defaults before the scenario's own overrides.
        #[arg(long)]
        params: Option<PathBuf>,
    },
    /// Print the default parameter file (the declaration, as `params/default.params` holds it).
    Params,
}

/// Flags of the vehicle run.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Instance number N: system id 1+N and every default port +10·N.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=253))]
    pub instance: u8,
    /// Ground-station link: UDP to this address (`off` to disable) [default: 127.0.0.1:14550+10·N].
    #[arg(long, value_name = "ADDR|off")]
    pub gcs: Option<String>,
    /// API link: UDP to this address, MAVSDK's `udpin://:14540` (`off` to disable)
    /// [default: 127.0.0.1:14540+10·N].
    #[arg(long, value_name = "ADDR|off")]
    pub api: Option<String>,
    /// TCP server address (`off` to disable) [default: 127.0.0.1:5760+10·N].
    #[arg(long, value_name = "ADDR|off")]
    pub tcp: Option<String>,
    /// Extra UDP server that answers whoever speaks to it (repeatable; port 0 picks a free one).
    #[arg(long, value_name = "ADDR")]
    pub udp: Vec<String>,
    /// Local address the outgoing UDP links send from.
    #[arg(long, default_value = "127.0.0.1:0", value_name = "ADDR")]
    pub bind: String,
    /// Simulation speed: a factor of real time (e.g. 20), or `max` for as fast as possible.
    #[arg(long, default_value = "1")]
    pub speedup: String,
    /// Home (and start) position: latitude°, longitude°, altitude AMSL m, heading°.
    #[arg(
        long,
        default_value = "47.397742,8.545594,488.0,0",
        value_name = "LAT,LON,ALT,YAW"
    )]
    pub home: String,
    /// Parameter file (NAME VALUE lines) overlaid on the defaults.
    #[arg(long)]
    pub params: Option<PathBuf>,
}
