//! The simulation thread: steps every vehicle at the fixed rate, paced to real time × speed-up
//! (or as fast as possible), feeding inbound frames in and outbound frames out.
//!
//! The wall clock is read here, for pacing only; the vehicles see simulation time alone.

use crate::mavlink::codec::{encode, encode_raw_command_ack};
use crate::mavlink::{Dest, Node, Outgoing};
use crate::transport::{Inbound, LinkSender};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// How simulation time relates to the wall clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pace {
    /// Real time multiplied by this factor.
    Speedup(f64),
    /// As fast as the machine allows.
    Max,
}

/// Steps run between two looks at the inbound queue when running flat out.
const MAX_BATCH: usize = 200;
/// If the simulation falls this far behind its schedule, it stops trying to catch up.
const MAX_LAG_S: f64 = 0.5;

/// The links of one vehicle, as the simulation thread sees them.
pub struct VehicleLinks {
    /// One sender per link, in the vehicle's link-id order.
    pub links: Vec<LinkSender>,
    seq: Vec<u8>,
}

impl VehicleLinks {
    /// The links of a vehicle.
    pub fn new(links: Vec<LinkSender>) -> VehicleLinks {
        let seq = vec![0; links.len()];
        VehicleLinks { links, seq }
    }
}

/// The running simulation: vehicles, their links, and the inbound queue.
pub struct Runner {
    nodes: Vec<Node>,
    links: Vec<VehicleLinks>,
    inbound: Receiver<Inbound>,
    pace: Pace,
    steps: u64,
    dt_s: f64,
}

impl Runner {
    /// A runner for `nodes` (all with the same step) with their links.
    pub fn new(
        nodes: Vec<Node>,
        links: Vec<VehicleLinks>,
        inbound: Receiver<Inbound>,
        pace: Pace,
    ) -> Runner {
        let dt_s = nodes
            .first()
            .map_or(1e-3, |n| n.autopilot().flight().dt_s());
        Runner {
            nodes,
            links,
            inbound,
            pace,
            steps: 0,
            dt_s,
        }
    }

    /// Simulation time, s.
    pub fn sim_time_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }

    fn handle(&mut self, ev: Inbound) {
        if let Some(node) = self.nodes.get_mut(ev.node) {
            node.handle(ev.link, ev.frame);
        }
    }

    /// Encodes and sends what every vehicle has queued, one batch per link and kind.
    fn flush(&mut self) {
        for (node, vl) in self.nodes.iter_mut().zip(self.links.iter_mut()) {
            let n = vl.links.len();
            let mut tel: Vec<Vec<u8>> = vec![Vec::new(); n];
            let mut rel: Vec<Vec<u8>> = vec![Vec::new(); n];
            let header = node.header();
            for q in node.drain() {
                let targets = match q.dest {
                    Dest::All => 0..n,
                    Dest::Link(l) if l < n => l..l + 1,
                    Dest::Link(_) => continue,
                };
                for l in targets {
                    let mut h = header;
                    h.sequence = vl.seq[l];
                    vl.seq[l] = vl.seq[l].wrapping_add(1);
                    let buf = if q.reliable { &mut rel[l] } else { &mut tel[l] };
                    match &q.item {
                        Outgoing::Msg(m) => encode(buf, h, m),
                        Outgoing::RawAck {
                            command,
                            result,
                            target_system,
                            target_component,
                        } => encode_raw_command_ack(
                            buf,
                            h,
                            *command,
                            *result,
                            *target_system,
                            *target_component,
                        ),
                    }
                }
            }
            for (l, link) in vl.links.iter().enumerate() {
                link.send(std::mem::take(&mut rel[l]), true);
                link.send(std::mem::take(&mut tel[l]), false);
            }
        }
    }

    fn step_all(&mut self) {
        for n in &mut self.nodes {
            n.step();
        }
        self.steps += 1;
    }

    /// Runs until the inbound queue closes (every link task has ended).
    pub fn run(mut self) {
        let mut wall0 = Instant::now();
        let mut sim0 = self.sim_time_s();
        let mut last_report = Instant::now();
        let mut report_sim = self.sim_time_s();
        loop {
            // Inbound first, so replies go out before the next steps.
            while let Ok(ev) = self.inbound.try_recv() {
                self.handle(ev);
            }
            self.flush();

            let now = Instant::now();
            let target = match self.pace {
                Pace::Max => f64::INFINITY,
                Pace::Speedup(f) => sim0 + now.duration_since(wall0).as_secs_f64() * f,
            };
            if target - self.sim_time_s() > MAX_LAG_S {
                // Too far behind to catch up smoothly: run on from here.
                if let Pace::Speedup(f) = self.pace {
                    sim0 = self.sim_time_s();
                    wall0 = now - Duration::from_secs_f64(MAX_LAG_S / f);
                }
            }
            let mut batch = 0;
            while self.sim_time_s() + 0.5 * self.dt_s < target && batch < MAX_BATCH {
                self.step_all();
                batch += 1;
                if batch % 10 == 0 {
                    self.flush();
                }
            }
            self.flush();

            if last_report.elapsed() >= Duration::from_secs(10) {
                let wall = last_report.elapsed().as_secs_f64();
                let sim = self.sim_time_s() - report_sim;
                tracing::info!(
                    "sim time {:.1} s, achieved speed-up {:.2}",
                    self.sim_time_s(),
                    sim / wall
                );
                last_report = Instant::now();
                report_sim = self.sim_time_s();
            }

            // Wait for the next step's wall time, or for a frame, whichever comes first.
            let wait = match self.pace {
                Pace::Max => Duration::ZERO,
                Pace::Speedup(f) => {
                    let next_wall = wall0
                        + Duration::from_secs_f64(
                            (self.sim_time_s() + self.dt_s - sim0).max(0.0) / f,
                        );
                    next_wall.saturating_duration_since(Instant::now())
                }
            };
            if wait.is_zero() {
                match self.inbound.try_recv() {
                    Ok(ev) => self.handle(ev),
                    Err(std::sync::mpsc::TryRecvError::Empty) => {}
                    Err(std::sync::mpsc::TryRecvError::Disconnected) => return,
                }
            } else {
                match self.inbound.recv_timeout(wait) {
                    Ok(ev) => self.handle(ev),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => return,
                }
            }
        }
    }
}
