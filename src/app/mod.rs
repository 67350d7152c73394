//! Starting the vehicles from their [`settings`]: state directories and nodes, bound sockets,
//! the simulation thread.
//!
//! Reads the wall clock once, for SYSTEM_TIME's epoch; the pacing thread ([`crate::server`])
//! reads it from then on.
//!
//! Depends on: textfile, params, control, vehicle, ulog, mavlink, server, web, cli.

mod settings;

pub use settings::{
    ConfigError, LinkChoice, LinkPlan, LinkSpec, RunConfig, WebChoice, load_params, parse_home,
    parse_pace,
};

use crate::mavlink::{Node, NodeConfig};
use crate::server::links::{self, InboundSink, LinkSender, Stats, UdpRole};
use crate::server::pacing::{Runner, WiredNode};
use anyhow::Context as _;
use std::sync::Arc;

/// Inbound frames queued for the simulation before new ones are dropped.
const INBOUND_QUEUE: usize = 8192;

impl RunConfig {
    /// Vehicle `i`'s node: its saved parameters on top of the defaults and `--params`, the
    /// state directory that keeps them (locked while it runs), and the `--mission` plans.
    /// A state file that cannot be read is an error and is left as it is.
    fn node_of(
        &self,
        i: usize,
        unix_start_us: u64,
        log_writer: &crate::ulog::writer::LogWriter,
    ) -> anyhow::Result<Node> {
        let dir = self.state_dir_of(i)?;
        let store = crate::params::StateDir::open(&dir, self.wipe)?;
        tracing::info!(
            "state directory {}: {} saved parameter(s)",
            dir.display(),
            store.saved().len()
        );
        let params = store.overlay(&self.params);
        if let Some(c) = params.conflict() {
            anyhow::bail!(
                "state directory {}: its saved parameters and --params together break a rule: \
                 {c} (change --params, or start with --wipe to forget the saved values)",
                dir.display()
            );
        }
        let mut node = Node::new(NodeConfig {
            sysid: self.sysid_of(i),
            params,
            home: self.home_of(i),
            home_yaw_rad: self.home_yaw_rad,
            unix_start_us,
        });
        node.attach_param_store(Box::new(store), self.params.clone());
        if let Some(logs) = self.log_dir_of(i, &dir) {
            node.attach_flight_logs(logs, log_writer.clone());
        }
        if let Some(key) = &self.signing_key {
            node.set_signing_key(key.clone());
        }
        if let Some((path, plans)) = &self.mission
            && let Err(e) = node.load_plans(plans)
        {
            // Where the file has it, when the file said (a WPL line).
            let written = (e.plan == "mission")
                .then(|| plans.mission_sources.get(e.seq))
                .flatten();
            match written {
                Some(at) => anyhow::bail!(
                    "--mission {}: {at} (mission item {}): {}",
                    path.display(),
                    e.seq,
                    e.error
                ),
                None => anyhow::bail!("--mission {}: {e}", path.display()),
            }
        }
        Ok(node)
    }
}

async fn open_link(
    spec: &LinkSpec,
    index: usize,
    sink: &InboundSink,
) -> anyhow::Result<(LinkSender, String)> {
    // Which link failed, and for a port in use the likely reason.
    let what = match *spec {
        LinkSpec::UdpClient { peer, from } => format!("udp to {peer} (sending from {from})"),
        LinkSpec::UdpServer(at) => format!("udp {at}"),
        LinkSpec::TcpServer(at) => format!("tcp {at}"),
    };
    let context = |e: std::io::Error| {
        let hint = if e.kind() == std::io::ErrorKind::AddrInUse {
            " (another svquad on the same ports? --instance N moves them all)"
        } else {
            ""
        };
        anyhow::anyhow!("cannot open link {what}: {e}{hint}")
    };
    Ok(match *spec {
        LinkSpec::UdpClient { peer, from } => {
            let (l, s) = links::spawn_udp(from, UdpRole::Client(peer), index, sink.clone())
                .await
                .map_err(context)?;
            (s, format!("svquad: sending udp {peer} from {l}"))
        }
        LinkSpec::UdpServer(at) => {
            let (l, s) = links::spawn_udp(at, UdpRole::Server, index, sink.clone())
                .await
                .map_err(context)?;
            (s, format!("svquad: listening udp {l}"))
        }
        LinkSpec::TcpServer(at) => {
            let (l, s) = links::spawn_tcp(at, index, sink.clone())
                .await
                .map_err(context)?;
            (s, format!("svquad: listening tcp {l}"))
        }
    })
}

/// Binds every link, prints where each listens, and runs the vehicles until SIGINT or SIGTERM.
/// Longest a vehicle's estimator is given to converge before the links open, s of simulation
/// time (it takes about EKF2_REQ_GPS_H, 10 s, by default).
const SETTLE_MAX_S: f64 = 60.0;

/// Lets every vehicle's estimator converge, unpaced, on every core, before the links open
/// (unless `--cold-start`).
fn settle(nodes: &mut [Node]) {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let per = nodes.len().div_ceil(cores).max(1);
    std::thread::scope(|scope| {
        for chunk in nodes.chunks_mut(per) {
            scope.spawn(move || chunk.iter_mut().for_each(|n| n.settle(SETTLE_MAX_S)));
        }
    });
}

pub fn run(cfg: RunConfig) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    let stats = Arc::new(Stats::default());
    let (tx, rx) = std::sync::mpsc::sync_channel(INBOUND_QUEUE);
    let sink = InboundSink::new(tx, stats.clone(), cfg.tlog.is_some());
    let transport_stats = stats.clone();
    let unix_start_us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64);
    let mut transports: Vec<LinkSender> = Vec::new();
    let mut vehicles = Vec::new();
    let mut lines = Vec::new();
    // One thread writes every vehicle's flight logs.
    let log_writer = crate::ulog::writer::LogWriter::start().context("the flight log writer")?;
    // State directories first: a bad one stops the start before any socket opens.
    let nodes = (0..cfg.count)
        .map(|i| cfg.node_of(i, unix_start_us, &log_writer))
        .collect::<anyhow::Result<Vec<Node>>>()?;
    let mut nodes = nodes;
    if !cfg.cold_start {
        settle(&mut nodes);
    }
    let mut view_line = None;
    let mut camera = None;
    rt.block_on(async {
        let web = match cfg.web {
            WebChoice::Off => None,
            WebChoice::At(at) => Some(
                crate::web::bind(at)
                    .await
                    .map_err(|e| anyhow::anyhow!("--web {at}: cannot listen: {e}"))?,
            ),
            WebChoice::Default(at) => match crate::web::bind(at).await {
                Ok(l) => Some(l),
                Err(e) => {
                    println!(
                        "svquad: no live view: {at}: {e} (--web ADDR serves it elsewhere, --web off \
                         says none)"
                    );
                    None
                }
            },
        };
        for (i, mut node) in nodes.into_iter().enumerate() {
            let mut ids = Vec::new();
            if cfg.shared_links && i > 0 {
                // The same transports as vehicle 0.
                ids = (0..cfg.links_of(0).len()).collect();
                for _ in &ids {
                    node.add_link();
                }
            } else {
                for spec in cfg.links_of(i) {
                    let index = transports.len();
                    let (sender, line) = open_link(&spec, index, &sink).await?;
                    transports.push(sender);
                    node.add_link();
                    ids.push(index);
                    lines.push(line);
                }
            }
            vehicles.push(WiredNode::new(node, ids));
        }
        if let Some(listener) = web {
            // The view's link is one more transport, shared by every vehicle, that streams
            // nothing: the page's state comes from the camera's snapshots.
            let index = transports.len();
            let (sender, inbound, outbound) = links::local_link(index, sink.clone());
            transports.push(sender);
            for v in &mut vehicles {
                v.node.add_quiet_link();
                v.links.push(index);
            }
            let feed = crate::web::feed::Feed::new(vehicles.len());
            let key = cfg.web_control.then(|| cfg.signing_key.clone()).flatten();
            let hub = crate::web::start_hub(inbound, outbound, key, unix_start_us);
            let token = crate::web::control_token(
                listener.local_addr()?,
                cfg.web_control,
                cfg.web_token.clone(),
            );
            let addr = crate::web::spawn(
                listener,
                crate::web::Source::Live {
                    feed: feed.clone(),
                    hub,
                    control_when_signed: cfg.web_control,
                    token: token.clone(),
                },
            )?;
            view_line = Some(crate::web::banner(addr, token.as_ref()));
            camera = Some(crate::web::feed::Camera::new(feed));
        }
        Ok::<(), anyhow::Error>(())
    })?;
    drop(sink);
    // The log too is opened before the vehicle says it is ready.
    let tlog = match &cfg.tlog {
        Some(path) => Some(
            crate::server::tlog::Tlog::create(path)
                .with_context(|| format!("--tlog {}", path.display()))?,
        ),
        None => None,
    };
    for l in lines.iter().chain(&view_line) {
        println!("{l}");
    }
    if let Some(notice) = cfg.id_space_notice() {
        println!("{notice}");
    }
    tracing::info!(
        "{} vehicle(s) from system id {}, {} link(s)",
        cfg.count,
        cfg.sysid,
        transports.len()
    );
    println!("svquad: ready");
    use std::io::Write as _;
    let _ = std::io::stdout().flush();
    let mut runner = Runner::new(vehicles, transports, rx, cfg.pace);
    if let Some(c) = camera {
        runner = runner.with_observer(Box::new(c));
    }
    if let Some(log) = tlog {
        runner = runner.with_tlog(log, unix_start_us);
    }
    if let Some(d) = cfg.duration_s {
        runner = runner.until(d);
    }
    let stop = runner.stop_flag();
    let (done_tx, done_rx) = tokio::sync::oneshot::channel();
    let sim = std::thread::Builder::new()
        .name("sim".into())
        .spawn(move || {
            let stats = runner.run();
            let _ = done_tx.send(());
            stats
        })?;
    rt.block_on(async {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = term.recv() => {}
            _ = done_rx => {}
        }
        Ok::<(), std::io::Error>(())
    })?;
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    if let Ok(stats) = sim.join() {
        use std::sync::atomic::Ordering::Relaxed;
        println!(
            "svquad: {stats}; dropped: {} inbound frames, {} telemetry batches",
            transport_stats.inbound_dropped.load(Relaxed),
            transport_stats.telemetry_dropped.load(Relaxed)
        );
    }
    Ok(())
}
