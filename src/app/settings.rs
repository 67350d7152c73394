//! The run's settings: the command line checked into a [`RunConfig`], the links placed for
//! each vehicle, and what each vehicle of a fleet gets from its instance number (system id,
//! ports, state and log directories, boot point). Pure: no socket, file or clock.

use crate::mavlink::signing::SecretKey;
use crate::params::{ParamSet, parse_overlay};
use crate::server::pacing::Pace;
use crate::vehicle::geo::GeoPoint;
use std::net::SocketAddr;
use std::path::PathBuf;

/// A link to open.
#[derive(Clone, Debug, PartialEq)]
pub enum LinkSpec {
    /// UDP to a fixed peer, sent from a local address.
    UdpClient {
        /// Where it sends.
        peer: SocketAddr,
        /// The local address it sends from (port 0: any free one).
        from: SocketAddr,
    },
    /// UDP server.
    UdpServer(SocketAddr),
    /// TCP server.
    TcpServer(SocketAddr),
}

/// Everything needed to start the vehicles, validated.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// System id of the first vehicle.
    pub sysid: u8,
    /// The links asked for; each vehicle's are [`RunConfig::links_of`].
    pub links: LinkPlan,
    /// Number of vehicles.
    pub count: usize,
    /// All vehicles share the first vehicle's links (traffic routed by system id).
    pub shared_links: bool,
    /// Pacing.
    pub pace: Pace,
    /// Home of instance 0 (`--home`).
    pub home: GeoPoint,
    /// Heading at start, rad.
    pub home_yaw_rad: f64,
    /// Metres north from one instance's boot point to the next one's.
    pub spacing_m: f64,
    /// Parameters.
    pub params: ParamSet,
    /// Telemetry log to write.
    pub tlog: Option<PathBuf>,
    /// Simulation time after which to stop, s.
    pub duration_s: Option<f64>,
    /// The state directory given with `--state-dir` (None: the default per instance).
    pub state_dir: Option<PathBuf>,
    /// Delete the saved parameters before starting.
    pub wipe: bool,
    /// `--log-dir`: where flight logs go (None: `log/` in each state directory; `off`: none).
    pub log_dir: Option<PathBuf>,
    /// Plans loaded with `--mission`, and the file they came from.
    pub mission: Option<(PathBuf, crate::mavlink::mission_files::PlanSet)>,
    /// The signing key of `--signing-key`.
    pub signing_key: Option<SecretKey>,
    /// Where the live view is served.
    pub web: WebChoice,
    /// `--web-control`.
    pub web_control: bool,
    /// `--web-token`.
    pub web_token: Option<crate::web::ControlToken>,
    /// `--cold-start`: the links open before the estimator has converged.
    pub cold_start: bool,
}

/// Where the live view is served.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WebChoice {
    /// Nowhere (`--web off`).
    Off,
    /// At the default address of the instance; a port in use only skips the view.
    Default(SocketAddr),
    /// At this address; a failure to listen there is an error.
    At(SocketAddr),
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
    #[error("--home: '{value}' {why}")]
    Home {
        /// What was given.
        value: String,
        /// What is wrong with it.
        why: String,
    },
    /// The parameter file could not be read.
    #[error("--params {path}: {source}")]
    ParamsRead {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A bad duration.
    #[error("--duration: {0} is not a positive number of seconds")]
    Duration(f64),
    /// A bad spacing.
    #[error("--spacing: {0} is not a distance of zero metres or more")]
    Spacing(f64),
    /// Too many vehicles for the links.
    #[error("--count {count}: {why}")]
    Count {
        /// What was asked.
        count: usize,
        /// Why it cannot be done.
        why: &'static str,
    },
    /// The mission file could not be read or parsed.
    #[error("--mission {0}")]
    Mission(crate::mavlink::mission_files::LoadError),
    /// A bad signing key file.
    #[error("--signing-key: {0}")]
    SigningKey(#[from] crate::mavlink::signing::KeyError),
    /// `--web-token` is not a usable token.
    #[error(transparent)]
    WebToken(#[from] crate::web::TokenError),
    /// The parameter file has a bad line.
    #[error("--params {path}: {source}")]
    ParamsLine {
        /// The file.
        path: PathBuf,
        /// The line and what is wrong.
        source: crate::params::ParamFileError,
    },
}

/// An address `IP:PORT`; `localhost:PORT` is 127.0.0.1 (svquad resolves no other name).
fn addr(flag: &'static str, value: &str) -> Result<SocketAddr, ConfigError> {
    let localhost = || {
        let port = value.strip_prefix("localhost:")?.parse::<u16>().ok()?;
        Some(SocketAddr::from(([127, 0, 0, 1], port)))
    };
    value
        .parse()
        .ok()
        .or_else(localhost)
        .ok_or_else(|| ConfigError::Address {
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
    let bad = |why: String| ConfigError::Home {
        value: s.to_string(),
        why,
    };
    let fields: Vec<&str> = s.split(',').map(str::trim).collect();
    let v: Vec<f64> = fields
        .iter()
        .map(|x| {
            x.parse::<f64>()
                .map_err(|_| bad(format!("has '{x}', not a number")))
        })
        .collect::<Result<_, _>>()?;
    let [lat, lon, alt, yaw] = v[..] else {
        return Err(bad(format!(
            "has {} field(s), not the 4 of LAT,LON,ALT,YAW",
            v.len()
        )));
    };
    let p = GeoPoint {
        lat_deg: lat,
        lon_deg: lon,
        alt_amsl_m: alt,
    };
    if !p.is_valid() || !yaw.is_finite() {
        return Err(bad(
            "is not LAT,LON,ALT,YAW with latitude within ±90° and longitude within ±180°".into(),
        ));
    }
    Ok((p, crate::control::wrap_pi(yaw.to_radians())))
}

/// Loads `--params` on top of the defaults.
pub fn load_params(path: Option<&PathBuf>) -> Result<ParamSet, ConfigError> {
    let base = ParamSet::default();
    let Some(path) = path else {
        return Ok(base);
    };
    let text = crate::textfile::read(path).map_err(|source| ConfigError::ParamsRead {
        path: path.clone(),
        source,
    })?;
    parse_overlay(&text, &base).map_err(|source| ConfigError::ParamsLine {
        path: path.clone(),
        source,
    })
}

pub use crate::cli::PortScheme;

/// One link flag: `off`, an address, or the default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkChoice {
    /// No such link.
    Off,
    /// Where the port scheme puts it.
    Default,
    /// At this address (for the first vehicle; see [`RunConfig::links_of`] for the others).
    At(SocketAddr),
}

/// The links asked for on the command line, before they are placed for each vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkPlan {
    /// How the default ports move with the instance.
    pub scheme: PortScheme,
    /// The first vehicle's instance number.
    pub instance: u8,
    /// The ground-station link (UDP client).
    pub gcs: LinkChoice,
    /// The API link (UDP client).
    pub api: LinkChoice,
    /// The TCP server.
    pub tcp: LinkChoice,
    /// Extra UDP servers.
    pub udp: Vec<SocketAddr>,
    /// `--bind`: the local address the UDP client links send from.
    pub bind: Option<SocketAddr>,
}

fn link_choice(flag: &'static str, value: Option<&str>) -> Result<LinkChoice, ConfigError> {
    match value {
        Some(v) if v.eq_ignore_ascii_case("off") => Ok(LinkChoice::Off),
        Some(v) => addr(flag, v).map(LinkChoice::At),
        None => Ok(LinkChoice::Default),
    }
}

fn loopback(port: u16) -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], port))
}

impl LinkPlan {
    /// The links of vehicle `i` of the fleet, which runs as instance `instance + i`.
    ///
    /// With the PX4 scheme the defaults are PX4's ports for that instance (see
    /// [`PortScheme::Px4`]); an address given is the first vehicle's, the ground station's
    /// shared by every vehicle (as 14550 is) and the others moved by `i`. With the stride
    /// scheme every port, default or given, moves by 10·i (10·N from the defaults). Port 0
    /// stays 0: any free port.
    pub fn links_of(&self, i: usize) -> Vec<LinkSpec> {
        let k = usize::from(self.instance) + i;
        let port = |p: usize| u16::try_from(p).unwrap_or(u16::MAX);
        let mut out = Vec::new();
        match self.scheme {
            PortScheme::Px4 => {
                let from = |local: usize| self.bind.unwrap_or(loopback(port(local)));
                match self.gcs {
                    LinkChoice::Off => {}
                    LinkChoice::Default => out.push(LinkSpec::UdpClient {
                        peer: loopback(14550),
                        from: from(18570 + k),
                    }),
                    LinkChoice::At(a) => out.push(LinkSpec::UdpClient {
                        peer: a,
                        from: from(18570 + k),
                    }),
                }
                let api_local = from(14580 + k);
                match self.api {
                    LinkChoice::Off => {}
                    LinkChoice::Default => out.push(LinkSpec::UdpClient {
                        peer: loopback(if k <= 9 { port(14540 + k) } else { 14549 }),
                        from: api_local,
                    }),
                    LinkChoice::At(a) => out.push(LinkSpec::UdpClient {
                        peer: shifted(a, port(i)),
                        from: api_local,
                    }),
                }
                match self.tcp {
                    LinkChoice::Off => {}
                    LinkChoice::Default => out.push(LinkSpec::TcpServer(loopback(port(5760 + k)))),
                    LinkChoice::At(a) => out.push(LinkSpec::TcpServer(shifted(a, port(i)))),
                }
                out.extend(
                    self.udp
                        .iter()
                        .map(|&a| LinkSpec::UdpServer(shifted(a, port(i)))),
                );
            }
            PortScheme::Stride => {
                let from = self.bind.unwrap_or(loopback(0));
                let place = |choice: LinkChoice, default: usize| match choice {
                    LinkChoice::Off => None,
                    LinkChoice::Default => Some(loopback(port(default + 10 * k))),
                    LinkChoice::At(a) => Some(shifted(a, port(10 * i))),
                };
                if let Some(peer) = place(self.gcs, 14550) {
                    out.push(LinkSpec::UdpClient { peer, from });
                }
                if let Some(peer) = place(self.api, 14540) {
                    out.push(LinkSpec::UdpClient { peer, from });
                }
                if let Some(at) = place(self.tcp, 5760) {
                    out.push(LinkSpec::TcpServer(at));
                }
                out.extend(
                    self.udp
                        .iter()
                        .map(|&a| LinkSpec::UdpServer(shifted(a, port(10 * i)))),
                );
            }
        }
        out
    }

    /// The most vehicles whose ports this plan can place, from its instance on.
    fn capacity(&self) -> usize {
        match self.scheme {
            // The API links' local ports (14580+N) must stay below the GCS links' (18570+N).
            PortScheme::Px4 => 18570 - 14580,
            // The shifted ports would run past 65535.
            PortScheme::Stride => 4000,
        }
    }
}

impl RunConfig {
    /// Validates the command line.
    pub fn from_args(a: &crate::cli::RunArgs) -> Result<RunConfig, ConfigError> {
        let links = LinkPlan {
            scheme: a.port_scheme,
            instance: a.instance,
            gcs: link_choice("--gcs", a.gcs.as_deref())?,
            api: link_choice("--api", a.api.as_deref())?,
            tcp: link_choice("--tcp", a.tcp.as_deref())?,
            udp: a
                .udp
                .iter()
                .map(|u| addr("--udp", u))
                .collect::<Result<_, _>>()?,
            bind: a.bind.as_deref().map(|b| addr("--bind", b)).transpose()?,
        };
        let (home, yaw) = parse_home(&a.home)?;
        let count = a.count;
        if count == 0 {
            return Err(ConfigError::Count {
                count,
                why: "at least one vehicle",
            });
        }
        if a.shared_links && usize::from(a.instance) + count > 254 {
            return Err(ConfigError::Count {
                count,
                why: "vehicles sharing links need distinct system ids 1…254",
            });
        }
        if !a.shared_links && usize::from(a.instance) + count > links.capacity() {
            return Err(ConfigError::Count {
                count,
                why: "the instances' ports would run into each other; use --shared-links",
            });
        }
        Ok(RunConfig {
            sysid: 1 + a.instance,
            links,
            count,
            shared_links: a.shared_links,
            pace: parse_pace(&a.speedup)?,
            home,
            home_yaw_rad: yaw,
            spacing_m: match a.spacing {
                d if d.is_finite() && d >= 0.0 => d,
                d => return Err(ConfigError::Spacing(d)),
            },
            params: load_params(a.params.as_ref())?,
            tlog: a.tlog.clone(),
            state_dir: a.state_dir.clone(),
            wipe: a.wipe,
            cold_start: a.cold_start,
            log_dir: a.log_dir.clone(),
            mission: match &a.mission {
                Some(path) => Some((
                    path.clone(),
                    crate::mavlink::mission_files::load(path).map_err(ConfigError::Mission)?,
                )),
                None => None,
            },
            web: match link_choice("--web", a.web.as_deref())? {
                LinkChoice::Off => WebChoice::Off,
                LinkChoice::At(at) => WebChoice::At(at),
                LinkChoice::Default => WebChoice::Default(loopback(
                    crate::web::DEFAULT_PORT.saturating_add(u16::from(a.instance)),
                )),
            },
            web_control: a.web_control,
            web_token: match &a.web_token {
                Some(t) => Some(crate::web::ControlToken::parse(t)?),
                None => None,
            },
            signing_key: match &a.signing_key {
                Some(path) => Some(SecretKey::load(path)?),
                None => None,
            },
            duration_s: match a.duration {
                Some(d) if d.is_finite() && d > 0.0 => Some(d),
                Some(d) => return Err(ConfigError::Duration(d)),
                None => None,
            },
        })
    }
}

/// The address `a` with its port moved by `by` (port 0 stays 0: any free port).
fn shifted(a: SocketAddr, by: u16) -> SocketAddr {
    let mut a = a;
    if a.port() != 0 {
        a.set_port(a.port().saturating_add(by));
    }
    a
}

impl RunConfig {
    /// The links of vehicle `i` (see [`LinkPlan::links_of`]).
    pub fn links_of(&self, i: usize) -> Vec<LinkSpec> {
        self.links.links_of(i)
    }

    /// The state directory of vehicle `i`: `--state-dir` itself for a single vehicle, its
    /// `instance-K` subdirectories with `--count`, else the default of instance K = N+i.
    pub fn state_dir_of(&self, i: usize) -> Result<PathBuf, crate::params::StoreError> {
        let instance = self.instance_of(i);
        match &self.state_dir {
            Some(d) if self.count == 1 => Ok(d.clone()),
            Some(d) => Ok(d.join(format!("instance-{instance}"))),
            None => crate::params::default_state_dir(instance),
        }
    }

    /// Where vehicle `i`'s flight logs go: `--log-dir` (its `instance-K` subdirectories with
    /// `--count`), else `log/` in its state directory; None with `--log-dir off`.
    pub fn log_dir_of(&self, i: usize, state_dir: &std::path::Path) -> Option<PathBuf> {
        let instance = self.instance_of(i);
        match &self.log_dir {
            Some(d) if d.as_os_str() == "off" => None,
            Some(d) if self.count == 1 => Some(d.clone()),
            Some(d) => Some(d.join(format!("instance-{instance}"))),
            None => Some(state_dir.join("log")),
        }
    }
}

impl RunConfig {
    /// What a fleet larger than the system-id space does, said at start: past id 254 the ids
    /// start again at 1, and where every vehicle's ground-station link goes to one port (the
    /// PX4 scheme's 14550) a ground station takes two vehicles with one id for one.
    pub fn id_space_notice(&self) -> Option<String> {
        let last = self.instance_of(self.count);
        if last <= 254 {
            return None;
        }
        let shared_gcs = self.links.scheme == PortScheme::Px4 && self.links.gcs != LinkChoice::Off;
        Some(format!(
            "svquad: {} vehicles from system id {}: ids past 254 start again at 1{}",
            self.count,
            self.sysid,
            if shared_gcs {
                ", and a ground station on the shared GCS port shows each reused id as one \
                 vehicle (--port-scheme stride gives each vehicle its own GCS port)"
            } else {
                " (each vehicle has links of its own, so every link still sees one vehicle per id)"
            }
        ))
    }

    /// Where vehicle `i` boots: its instance's place in the row north of `--home`.
    pub fn home_of(&self, i: usize) -> GeoPoint {
        let north_m = self.spacing_m * self.instance_of(i) as f64;
        crate::vehicle::geo::LocalFrame { origin: self.home }
            .to_geo(&nalgebra::Vector3::new(north_m, 0.0, 0.0))
    }

    /// System id of vehicle `i`: 1+N+i, wrapping within 1…254 when links are not shared
    /// (each vehicle then has links of its own, so ids need only be unique per link).
    pub(super) fn sysid_of(&self, i: usize) -> u8 {
        ((self.instance_of(i) % 254) + 1) as u8
    }

    /// The instance number of vehicle `i`: N+i.
    fn instance_of(&self, i: usize) -> usize {
        usize::from(self.sysid) - 1 + i
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[test]
    fn the_home_flag_defaults_to_the_default_home() {
        let cli = crate::cli::Cli::parse_from(["svquad"]);
        let (home, yaw) = parse_home(&cli.run.home).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(home, crate::vehicle::geo::DEFAULT_HOME);
        assert_eq!(yaw, 0.0);
    }

    #[test]
    fn bad_homes_and_speedups_are_refused_saying_what_is_wrong() {
        let home = |s| parse_home(s).unwrap_err().to_string();
        assert!(home("91,0,0,0").ends_with("latitude within ±90° and longitude within ±180°"));
        assert_eq!(
            home("47,8"),
            "--home: '47,8' has 2 field(s), not the 4 of LAT,LON,ALT,YAW"
        );
        assert_eq!(home("47,x,0,0"), "--home: '47,x,0,0' has 'x', not a number");
        assert!(parse_pace("0").is_err());
        assert!(parse_pace("nan").is_err());
        assert_eq!(parse_pace("max").ok(), Some(Pace::Max));
        // A negative number reaches the check rather than clap's "unexpected argument".
        for args in [
            ["svquad", "--speedup", "-3"],
            ["svquad", "--duration", "-1"],
            ["svquad", "--spacing", "-3"],
            ["svquad", "--spacing", "inf"],
        ] {
            let cli = crate::cli::Cli::try_parse_from(args).unwrap_or_else(|e| panic!("{e}"));
            let e = RunConfig::from_args(&cli.run).unwrap_err().to_string();
            assert!(e.starts_with(&format!("{}: ", args[1])), "{e}");
        }
    }

    #[test]
    fn each_instance_boots_its_spacing_north_of_the_one_before() {
        let frame = crate::vehicle::geo::LocalFrame {
            origin: crate::vehicle::geo::DEFAULT_HOME,
        };
        let north_of_home = |c: &RunConfig, i| frame.to_ned(&c.home_of(i));
        let fleet = run_config(&["--instance", "2", "--count", "3"]);
        for i in 0..3 {
            let d = north_of_home(&fleet, i);
            // Instance 2 + i, 3 m apart by default, at the altitude of home.
            assert!((d.x - 3.0 * (2 + i) as f64).abs() < 1e-6, "{d}");
            assert!(d.y.abs() < 1e-6 && d.z.abs() < 1e-9, "{d}");
        }
        let stacked = run_config(&["--count", "2", "--spacing", "0"]);
        assert_eq!(stacked.home_of(1), crate::vehicle::geo::DEFAULT_HOME);
        assert_eq!(fleet.home_of(0).alt_amsl_m, 488.0);
        assert_eq!(
            run_config(&[]).home_of(0),
            crate::vehicle::geo::DEFAULT_HOME
        );
    }

    fn run_config(args: &[&str]) -> RunConfig {
        let cli =
            crate::cli::Cli::try_parse_from(std::iter::once("svquad").chain(args.iter().copied()))
                .unwrap_or_else(|e| panic!("{e}"));
        RunConfig::from_args(&cli.run).unwrap_or_else(|e| panic!("{e}"))
    }

    fn udp_client(peer: u16, from: u16) -> LinkSpec {
        LinkSpec::UdpClient {
            peer: loopback(peer),
            from: loopback(from),
        }
    }

    #[test]
    fn each_instance_gets_px4_sitls_ports_by_default() {
        // px4-rc.mavlink: GCS to 14550 from 18570+N, API to 14540+N from 14580+N (14549
        // above instance 9); svquad's TCP server on 5760+N.
        for (n, api) in [(0, 14540), (1, 14541), (9, 14549), (10, 14549), (40, 14549)] {
            let instance = n.to_string();
            let cfg = run_config(&["--instance", &instance]);
            assert_eq!(cfg.sysid, 1 + n as u8);
            assert_eq!(
                cfg.links_of(0),
                [
                    udp_client(14550, 18570 + n),
                    udp_client(api, 14580 + n),
                    LinkSpec::TcpServer(loopback(5760 + n)),
                ],
                "instance {n}"
            );
        }
        // A fleet is instances N, N+1, …: vehicle i of `--instance 2 --count 3` is instance 2+i.
        let fleet = run_config(&["--instance", "2", "--count", "3", "--tcp", "off"]);
        assert_eq!(
            fleet.links_of(2),
            [udp_client(14550, 18574), udp_client(14544, 14584)]
        );
        assert_eq!(fleet.sysid_of(2), 5);
    }

    #[test]
    fn the_stride_scheme_moves_every_port_by_ten_per_instance() {
        let cfg = run_config(&["--instance", "1", "--port-scheme", "stride", "--count", "2"]);
        assert_eq!(
            cfg.links_of(1),
            [
                udp_client(14570, 0),
                udp_client(14560, 0),
                LinkSpec::TcpServer(loopback(5780)),
            ]
        );
    }

    #[test]
    fn given_addresses_are_the_first_vehicles_and_the_gcs_one_is_everyones() {
        let cfg = run_config(&[
            "--gcs",
            "127.0.0.1:20000",
            "--api",
            "127.0.0.1:21000",
            "--tcp",
            "off",
            "--udp",
            "127.0.0.1:0",
            "--bind",
            "127.0.0.1:0",
            "--count",
            "3",
        ]);
        assert_eq!(
            cfg.links_of(2),
            [
                udp_client(20000, 0),
                udp_client(21002, 0),
                LinkSpec::UdpServer(loopback(0)),
            ]
        );
    }

    #[test]
    fn a_fleet_past_the_id_space_says_what_it_does() {
        assert_eq!(run_config(&["--count", "254"]).id_space_notice(), None);
        let notice = run_config(&["--count", "300"]).id_space_notice();
        assert!(
            notice
                .as_deref()
                .is_some_and(|n| n.contains("start again at 1") && n.contains("shared GCS port")),
            "{notice:?}"
        );
        let own = run_config(&["--count", "300", "--port-scheme", "stride"]).id_space_notice();
        assert!(own.is_some_and(|n| n.contains("links of its own")));
        // Ports that would run into each other are refused.
        let cli = crate::cli::Cli::try_parse_from(["svquad", "--count", "5000"]).unwrap();
        let e = RunConfig::from_args(&cli.run).unwrap_err().to_string();
        assert!(e.contains("run into each other"), "{e}");
    }

    #[test]
    fn localhost_is_127_0_0_1_and_other_names_are_refused() {
        assert_eq!(
            addr("--tcp", "localhost:5760").ok(),
            Some(SocketAddr::from(([127, 0, 0, 1], 5760)))
        );
        let e = addr("--tcp", "example.org:5760").unwrap_err().to_string();
        assert_eq!(
            e,
            "--tcp: 'example.org:5760' is not an address like 127.0.0.1:14550"
        );
    }
}
