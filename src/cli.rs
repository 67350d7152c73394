//! Command-line flags, turned once into validated settings for `main`.
//!
//! Depends on: bench.

use clap::Parser;
use std::path::PathBuf;

/// svquad: a structure-varying quadrotor SITL that presents itself as a MAVLink autopilot.
#[derive(Debug, Parser)]
#[command(
    version,
    about,
    long_about = None,
    args_conflicts_with_subcommands = true,
    after_help = "The reference is in docs/ (README.md lists its pages): running.md for these flags."
)]
pub struct Cli {
    /// What to do; without a subcommand svquad starts the vehicle (`svquad run`).
    #[command(subcommand)]
    pub command: Option<Subcommand>,
    /// Flags of `run`, accepted without the subcommand name.
    #[command(flatten)]
    pub run: RunArgs,
}

/// The subcommands.
// Parsed once at start; the size of the run flags does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, clap::Subcommand)]
pub enum Subcommand {
    /// Start the simulated vehicle, its MAVLink links and the live view (the default).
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
        /// Then serve the run's replay in the browser (as `svquad view OUT`) until Ctrl-C.
        #[arg(long)]
        view: bool,
        /// With --view: where to serve it.
        #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
        web: String,
    },
    /// Fly a sweep: one scenario over a grid or seeded random draws of its values, on every
    /// core, summed up in one table (summary.csv) with its plots.
    Sweep {
        /// The sweep file (TOML; docs/python.md describes it).
        file: PathBuf,
        /// Output folder for summary.csv, the plots and the runs' traces.
        #[arg(long, default_value = "sweep-out")]
        out: PathBuf,
        /// Threads that fly the runs [default: one per core]; the table is the same for any.
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
        jobs: Option<u16>,
        /// Also write each run's scenario, trace.csv and plot.svg under OUT/runs/NNNN/.
        #[arg(long)]
        traces: bool,
    },
    /// Watch a recorded run in the browser: a scenario's output folder or a trace.csv, with a
    /// timeline (play, pause, speed, scrub).
    View {
        /// The scenario's output folder (holding trace.csv), or a trace.csv.
        path: PathBuf,
        /// Where to serve the view.
        #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8080")]
        web: String,
    },
    /// Print the default parameter file (the declaration, as `params/default.params` holds it).
    Params,
    /// Measure speed: the flight loop per model variant, a complete vehicle (also watched by
    /// the live view), a headless scenario, batches (as `svquad.Batch`) and fleets of vehicles.
    Bench {
        /// Simulated seconds for each single-vehicle figure.
        #[arg(long, default_value_t = 600.0)]
        seconds: f64,
        /// Fleet sizes to measure (complete vehicles with telemetry, no sockets).
        #[arg(long, value_delimiter = ',', default_value = "10,100,1000")]
        fleets: Vec<usize>,
        /// Simulated seconds for each fleet and batch figure.
        #[arg(long, default_value_t = 10.0)]
        fleet_seconds: f64,
        /// Batch sizes to measure (paper-model vehicles stepped together, as `svquad.Batch`).
        #[arg(long, value_delimiter = ',', default_value = "1000,10000")]
        batches: Vec<usize>,
        /// Only these measurements (all by default); one alone is what a profiler such as
        /// `valgrind --tool=callgrind` should be pointed at.
        #[arg(long, value_enum, value_delimiter = ',')]
        only: Vec<crate::bench::Workload>,
    },
}

/// Flags of the vehicle run.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Instance number N: system id 1+N, and its ports as PX4 SITL's instance N
    /// (see --port-scheme).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=253))]
    pub instance: u8,
    /// How instance N's default ports move: `px4` (GCS link to 14550 from 18570+N for every
    /// instance, API link to 14540+N from 14580+N, 14549 above instance 9, TCP 5760+N) or
    /// `stride` (every port +10·N, as ArduPilot's SITL).
    #[arg(long, value_enum, default_value = "px4")]
    pub port_scheme: PortScheme,
    /// Ground-station link: UDP to this address (`off` to disable) [default: 127.0.0.1:14550].
    #[arg(long, value_name = "ADDR|off")]
    pub gcs: Option<String>,
    /// API link: UDP to this address, MAVSDK's `udpin://:14540` (`off` to disable)
    /// [default: 127.0.0.1:14540+N].
    #[arg(long, value_name = "ADDR|off")]
    pub api: Option<String>,
    /// TCP server address (`off` to disable) [default: 127.0.0.1:5760+N].
    #[arg(long, value_name = "ADDR|off")]
    pub tcp: Option<String>,
    /// Extra UDP server that answers whoever speaks to it (repeatable; port 0 picks a free one).
    #[arg(long, value_name = "ADDR")]
    pub udp: Vec<String>,
    /// Local address the outgoing UDP links send from [default: PX4's local ports,
    /// 127.0.0.1:18570+N and 14580+N; any free port with --port-scheme stride].
    #[arg(long, value_name = "ADDR")]
    pub bind: Option<String>,
    /// Simulation speed: a factor of real time (e.g. 20), or `max` for as fast as possible.
    #[arg(long, default_value = "1", allow_hyphen_values = true)]
    pub speedup: String,
    /// Where instance 0 boots, its first home: latitude°, longitude°, altitude AMSL m, heading°
    /// (instance N boots --spacing × N north of it).
    #[arg(
        long,
        default_value = "47.397742,8.545594,488.0,0",
        value_name = "LAT,LON,ALT,YAW"
    )]
    pub home: String,
    /// Metres between instances on the ground: instance N boots N × this far north of --home,
    /// as PX4's Gazebo multi-vehicle script spaces its vehicles (0: all at --home).
    #[arg(
        long,
        default_value_t = 3.0,
        value_name = "METRES",
        allow_negative_numbers = true
    )]
    pub spacing: f64,
    /// Parameter file (NAME VALUE lines) overlaid on the defaults.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Number of vehicles: instances N, N+1, … (system ids 1+N, 2+N, …), each with its own
    /// links where its instance would have them.
    #[arg(long, default_value_t = 1)]
    pub count: usize,
    /// With --count: all vehicles share one set of links, traffic routed by system id (≤ 254).
    #[arg(long)]
    pub shared_links: bool,
    /// Stop after this much simulation time, s, and print what was done (for benchmarks and
    /// scripted runs); without it svquad runs until SIGINT or SIGTERM.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Record every frame in and out to this telemetry log (.tlog).
    #[arg(long, value_name = "FILE")]
    pub tlog: Option<PathBuf>,
    /// Where the parameters a user sets persist between runs (with --count: one
    /// `instance-K` subdirectory per vehicle) [default: $XDG_STATE_HOME/svquad/instance-N, else
    /// ~/.local/state/svquad/instance-N].
    #[arg(long, value_name = "DIR")]
    pub state_dir: Option<PathBuf>,
    /// Where each flight's ULog goes, as `YYYY-MM-DD/HH_MM_SS.ulg` (with --count: one
    /// `instance-K` subdirectory per vehicle); `off` logs nothing [default: `log/` in the state
    /// directory].
    #[arg(long, value_name = "DIR|off")]
    pub log_dir: Option<PathBuf>,
    /// Start fresh: delete the saved parameters in the state directory first.
    #[arg(long)]
    pub wipe: bool,
    /// Open the links at once, the estimator still to level itself and pass its GPS checks
    /// (about 10 s), as a PX4 SITL just powered on. By default svquad first runs each vehicle
    /// on the ground until its estimator has converged, so clients meet it ready to arm.
    #[arg(long)]
    pub cold_start: bool,
    /// Mission file to load at start: a QGC `.plan` (mission, geofence, rally points) or a
    /// `QGC WPL 110` waypoint file.
    #[arg(long, value_name = "FILE")]
    pub mission: Option<PathBuf>,
    /// The live view in the browser: serve it at this address (`off` for none); a default
    /// port already in use only skips the view [default: 127.0.0.1:8080+N].
    #[arg(long, value_name = "ADDR|off")]
    pub web: Option<String>,
    /// Let the page command the vehicle even when it requires signed MAVLink (the page's
    /// frames are then signed with --signing-key); without it such a page is read-only.
    #[arg(long)]
    pub web_control: bool,
    /// With --web-control: the token a page must show to command the vehicle (at least 16
    /// letters, digits, '-' or '_'); served beyond loopback a random one is made and printed
    /// with the view's address when none is given.
    #[arg(long, value_name = "TOKEN", requires = "web_control")]
    pub web_token: Option<String>,
    /// MAVLink 2 signing key file (64 hexadecimal digits): every frame sent is signed and
    /// unsigned or wrongly signed frames are ignored. Without it, signing starts when a
    /// client sends SETUP_SIGNING.
    #[arg(long, value_name = "FILE")]
    pub signing_key: Option<PathBuf>,
}

/// How an instance's default ports move.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PortScheme {
    /// PX4 SITL's (ROMFS `px4-rc.mavlink`): every instance's GCS link goes to 14550 (from
    /// local port 18570+N), so that QGroundControl sees the whole fleet on its default link;
    /// its API link goes to 14540+N (from 14580+N), instances above 9 all to 14549; the TCP
    /// server, which PX4 does not have, listens on 5760+N.
    Px4,
    /// Every port +10·N, as ArduPilot's SITL moves its instances.
    Stride,
}
