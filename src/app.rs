//! Starting a vehicle: validated settings, bound sockets, the simulation thread.
//!
//! The only place that reads the wall clock for anything but pacing (SYSTEM_TIME's epoch).

use crate::mavlink::{Node, NodeConfig};
use crate::params::{ParamSet, parse_overlay};
use crate::sim::runner::{Pace, Runner, VehicleLinks};
use crate::transport::{self, InboundSink, Stats, UdpRole};
use crate::vehicle::geo::GeoPoint;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

/// Inbound frames queued for the simulation before new ones are dropped.
const INBOUND_QUEUE: usize = 8192;

/// A link to open.
#[derive(Clone, Debug, PartialEq)]
pub enum LinkSpec {
    /// UDP to a fixed peer.
    UdpClient(SocketAddr),
    /// UDP server.
    UdpServer(SocketAddr),
    /// TCP server.
    TcpServer(SocketAddr),
}

/// Everything needed to start a vehicle, validated.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// System id.
    pub sysid: u8,
    /// Links to open.
    pub links: Vec<LinkSpec>,
    /// Local address of the UDP client links.
    pub bind: SocketAddr,
    /// Pacing.
    pub pace: Pace,
    /// Home.
    pub home: GeoPoint,
    /// Heading at start, rad.
    pub home_yaw_rad: f64,
    /// Parameters.
    pub params: ParamSet,
}

/// Why the settings are not usable.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// A bad address.
    #[error("{flag}: '{value}' is not an address like 127.0.0.1:14550")]
    Address {
        /// The flag.
        flag: &'static str,
        /// What was given.
        value: String,
    },
    /// A bad speed-up.
    #[error("--speedup: '{0}' is not a positive number or 'max'")]
    Speedup(String),
    /// A bad home.
    #[error(
        "--home: '{0}' is not LAT,LON,ALT,YAW with latitude within ±90° and longitude within ±180°"
    )]
    Home(String),
    /// The parameter file could not be read.
    #[error("--params {path}: {source}")]
    ParamsRead {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The parameter file has a bad line.
    #[error("--params {path}: {source}")]
    ParamsLine {
        /// The file.
        path: PathBuf,
        /// The line and what is wrong.
        source: crate::params::ParamFileError,
    },
}

fn addr(flag: &'static str, value: &str) -> Result<SocketAddr, ConfigError> {
    value.parse().map_err(|_| ConfigError::Address {
        flag,
        value: value.to_string(),
    })
}

/// Parses `--speedup`.
pub fn parse_pace(s: &str) -> Result<Pace, ConfigError> {
    if s.eq_ignore_ascii_case("max") {
        return Ok(Pace::Max);
    }
    match s.parse::<f64>() {
        Ok(f) if f.is_finite() && f > 0.0 => Ok(Pace::Speedup(f)),
        _ => Err(ConfigError::Speedup(s.to_string())),
    }
}

/// Parses `--home LAT,LON,ALT,YAW` (degrees, m, degrees).
pub fn parse_home(s: &str) -> Result<(GeoPoint, f64), ConfigError> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| ConfigError::Home(s.to_string()))?;
    let [lat, lon, alt, yaw] = v[..] else {
        return Err(ConfigError::Home(s.to_string()));
    };
    let p = GeoPoint {
        lat_deg: lat,
        lon_deg: lon,
        alt_amsl_m: alt,
    };
    if !p.is_valid() || !yaw.is_finite() {
        return Err(ConfigError::Home(s.to_string()));
    }
    Ok((p, crate::control::wrap_pi(yaw.to_radians())))
}

/// Loads `--params` on top of the defaults.
pub fn load_params(path: Option<&PathBuf>) -> Result<ParamSet, ConfigError> {
    let base = ParamSet::default();
    let Some(path) = path else {
        return Ok(base);
    };
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::ParamsRead {
        path: path.clone(),
        source,
    })?;
    parse_overlay(&text, &base).map_err(|source| ConfigError::ParamsLine {
        path: path.clone(),
        source,
    })
}

/// A link flag: `off`, an address, or the default port shifted by the instance.
fn link_flag(
    flag: &'static str,
    value: Option<&str>,
    default_port: u16,
    instance: u8,
) -> Result<Option<SocketAddr>, ConfigError> {
    match value {
        Some(v) if v.eq_ignore_ascii_case("off") => Ok(None),
        Some(v) => addr(flag, v).map(Some),
        None => Ok(Some(SocketAddr::from((
            [127, 0, 0, 1],
            default_port + 10 * u16::from(instance),
        )))),
    }
}

impl RunConfig {
    /// Validates the command line.
    pub fn from_args(a: &crate::cli::RunArgs) -> Result<RunConfig, ConfigError> {
        let mut links = Vec::new();
        if let Some(x) = link_flag("--gcs", a.gcs.as_deref(), 14550, a.instance)? {
            links.push(LinkSpec::UdpClient(x));
        }
        if let Some(x) = link_flag("--api", a.api.as_deref(), 14540, a.instance)? {
            links.push(LinkSpec::UdpClient(x));
        }
        if let Some(x) = link_flag("--tcp", a.tcp.as_deref(), 5760, a.instance)? {
            links.push(LinkSpec::TcpServer(x));
        }
        for u in &a.udp {
            links.push(LinkSpec::UdpServer(addr("--udp", u)?));
        }
        let (home, yaw) = parse_home(&a.home)?;
        Ok(RunConfig {
            sysid: 1 + a.instance,
            links,
            bind: addr("--bind", &a.bind)?,
            pace: parse_pace(&a.speedup)?,
            home,
            home_yaw_rad: yaw,
            params: load_params(a.params.as_ref())?,
        })
    }
}

/// Binds every link, prints where each listens, and runs the vehicle until the process ends.
pub fn run(cfg: RunConfig) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    let stats = Arc::new(Stats::default());
    let (tx, rx) = std::sync::mpsc::sync_channel(INBOUND_QUEUE);
    let sink = InboundSink::new(tx, stats.clone());
    let unix_start_us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64);
    let mut node = Node::new(NodeConfig {
        sysid: cfg.sysid,
        params: cfg.params.clone(),
        home: cfg.home,
        home_yaw_rad: cfg.home_yaw_rad,
        unix_start_us,
    });
    let mut senders = Vec::new();
    let mut lines = Vec::new();
    rt.block_on(async {
        for spec in &cfg.links {
            let link = node.add_link();
            let (local, sender, line) = match spec {
                LinkSpec::UdpClient(peer) => {
                    let (l, s) = transport::spawn_udp(
                        cfg.bind,
                        UdpRole::Client(*peer),
                        0,
                        link,
                        sink.clone(),
                    )
                    .await?;
                    (l, s, format!("svquad: sending udp {peer} from {l}"))
                }
                LinkSpec::UdpServer(at) => {
                    let (l, s) =
                        transport::spawn_udp(*at, UdpRole::Server, 0, link, sink.clone()).await?;
                    (l, s, format!("svquad: listening udp {l}"))
                }
                LinkSpec::TcpServer(at) => {
                    let (l, s) = transport::spawn_tcp(*at, 0, link, sink.clone()).await?;
                    (l, s, format!("svquad: listening tcp {l}"))
                }
            };
            let _ = local;
            senders.push(sender);
            lines.push(line);
        }
        Ok::<(), std::io::Error>(())
    })?;
    drop(sink);
    for l in &lines {
        println!("{l}");
    }
    tracing::info!("system id {}, {} link(s)", cfg.sysid, lines.len());
    println!("svquad: ready");
    use std::io::Write as _;
    let _ = std::io::stdout().flush();
    let runner = Runner::new(vec![node], vec![VehicleLinks::new(senders)], rx, cfg.pace);
    let sim = std::thread::Builder::new()
        .name("sim".into())
        .spawn(move || runner.run())?;
    rt.block_on(async {
        let _ = tokio::signal::ctrl_c().await;
    });
    drop(sim);
    Ok(())
}
