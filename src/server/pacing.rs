//! The simulation thread: steps every vehicle at the fixed rate, paced to real time × speed-up
//! (or as fast as possible), feeding inbound frames in and outbound frames out. A large fleet's
//! step, with the framing of what each vehicle sends, is shared among the cores (rayon); the
//! inbound queue, the replies to it and handing bytes to the links stay on this thread.
//!
//! The wall clock is read here, for pacing and to tell the vehicles the wall time for the
//! timers that wait for a client (the rule of the two clocks is [`crate::vehicle::inputs`]'s).
//! A transport link may serve one vehicle or several (a shared link carries every vehicle's
//! traffic, and inbound frames go to the vehicles they are addressed to).

use super::links::{Inbound, LinkSender};
use super::tlog::Tlog;
use crate::mavlink::{FrameSink, LinkId, Node};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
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
/// With many vehicles, telemetry is sent in batches this far apart in simulation time (s), so
/// that each link gets a few large datagrams instead of one per stream message.
const MANY_VEHICLES_BATCH_S: f64 = 0.01;
/// From this many vehicles on, telemetry is batched.
const MANY_VEHICLES: usize = 10;
/// From this many vehicles on, a step is shared among the cores: a step of fewer takes less
/// time than handing it out.
const SHARDED_FROM: usize = 256;

/// The threads [`step_all_of`] uses for `n` items.
pub fn threads_for(n: usize) -> usize {
    if n < SHARDED_FROM {
        1
    } else {
        rayon::current_num_threads().clamp(1, n)
    }
}

/// Runs `step` on every item, shared among the cores (rayon's pool) from [`SHARDED_FROM`]
/// items on, one contiguous shard per core. Each item is stepped alone, so the result is the
/// same whatever the number of cores or the order they finish in.
pub fn step_all_of<T: Send>(items: &mut [T], step: impl Fn(&mut T) + Sync) {
    let threads = threads_for(items.len());
    if threads == 1 {
        items.iter_mut().for_each(step);
        return;
    }
    use rayon::prelude::*;
    let shard = items.len().div_ceil(threads);
    items
        .par_chunks_mut(shard)
        .for_each(|chunk| chunk.iter_mut().for_each(&step));
}

/// Where simulation time should be at each wall-clock moment: real time × the speed-up from
/// an origin, or as far as the machine gets. Reads no clock: the pacing thread passes the
/// wall time in, as a duration since the run started, and tests pass any time they like.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pacer {
    pace: Pace,
    /// Wall time of the origin, since the run started.
    wall0: Duration,
    /// Simulation time at the origin, s.
    sim0_s: f64,
}

impl Pacer {
    /// Pacing `pace` from simulation time `sim_s` at wall time `now`.
    pub fn new(pace: Pace, now: Duration, sim_s: f64) -> Pacer {
        Pacer {
            pace,
            wall0: now,
            sim0_s: sim_s,
        }
    }

    /// The simulation time due at wall time `now`, with the simulation at `sim_s`, and never
    /// past `until_s`. More than [`MAX_LAG_S`] behind, the simulation gives up catching up:
    /// the origin moves so that from then on it is due only that far ahead of where it is
    /// (the target returned this once is still the old one; the caller steps toward it a
    /// bounded batch at a time).
    pub fn target(&mut self, now: Duration, sim_s: f64, until_s: Option<f64>) -> f64 {
        let end = until_s.unwrap_or(f64::INFINITY);
        let Pace::Speedup(f) = self.pace else {
            return end;
        };
        let target = (self.sim0_s + now.saturating_sub(self.wall0).as_secs_f64() * f).min(end);
        if target - sim_s > MAX_LAG_S {
            self.sim0_s = sim_s;
            self.wall0 = now.saturating_sub(Duration::from_secs_f64(MAX_LAG_S / f));
        }
        target
    }

    /// How long after wall time `now` simulation time `next_sim_s` falls due (zero when it
    /// is already due, or when running flat out).
    pub fn wait(&self, now: Duration, next_sim_s: f64) -> Duration {
        let Pace::Speedup(f) = self.pace else {
            return Duration::ZERO;
        };
        let ahead = (next_sim_s - self.sim0_s).max(0.0) / f;
        (self.wall0 + Duration::from_secs_f64(ahead)).saturating_sub(now)
    }
}

/// Something that looks at the vehicles between steps, told the wall time (the web view's
/// camera): it must return at once, for the simulation never waits for it.
pub trait Observer: Send {
    /// Looks at `nodes` at wall time `now`.
    fn look(&mut self, now: Instant, nodes: &mut dyn Iterator<Item = &Node>);
}

/// A vehicle wired to the transport links its own links are carried on, with what it has
/// framed since the last flush.
pub struct WiredNode {
    /// The vehicle.
    pub node: Node,
    /// For each of the node's links (by its link id), the transport link index.
    pub links: Vec<usize>,
    framed: Framed,
}

impl WiredNode {
    /// A vehicle whose link `i` travels on transport link `links[i]`.
    pub fn new(node: Node, links: Vec<usize>) -> WiredNode {
        WiredNode {
            node,
            links,
            framed: Framed::default(),
        }
    }

    /// Frames what the node has queued into its own buffers. Each vehicle frames alone, so a
    /// fleet's framing is shared among the cores with its step.
    fn frame(&mut self) {
        self.node.write_frames(&mut self.framed);
    }
}

/// The frames one vehicle wrote since the last flush: for each of its own links one buffer of
/// reliable frames and one of telemetry, and where each frame lies, in the order framed (for
/// the telemetry log, which records frame by frame).
#[derive(Default)]
struct Framed {
    reliable: Vec<Vec<u8>>,
    telemetry: Vec<Vec<u8>>,
    /// (link, reliable, start, end) of each frame.
    spans: Vec<(LinkId, bool, usize, usize)>,
    /// Frames written over the whole run.
    count: u64,
}

impl Framed {
    fn of(&mut self, link: LinkId, reliable: bool) -> &mut Vec<u8> {
        let bufs = if reliable {
            &mut self.reliable
        } else {
            &mut self.telemetry
        };
        // A link added after the start (the live view's) gets its buffers when it first sends.
        if bufs.len() <= link {
            bufs.resize_with(link + 1, Vec::new);
        }
        &mut bufs[link]
    }
}

impl FrameSink for Framed {
    fn buffer(&mut self, link: LinkId, reliable: bool) -> &mut Vec<u8> {
        self.of(link, reliable)
    }

    fn framed(&mut self, link: LinkId, reliable: bool, start: usize) {
        let end = self.of(link, reliable).len();
        self.spans.push((link, reliable, start, end));
        self.count += 1;
    }
}

/// The running simulation: vehicles, transport links, and the inbound queue.
pub struct Runner {
    vehicles: Vec<WiredNode>,
    transports: Vec<LinkSender>,
    /// For each transport link: (vehicle index, the vehicle's own link id) it serves.
    served: Vec<Vec<(usize, usize)>>,
    inbound: Receiver<Inbound>,
    pace: Pace,
    steps: u64,
    dt_s: f64,
    tlog: Option<Tlog>,
    unix_start_us: u64,
    stop: Arc<AtomicBool>,
    tel: Vec<Vec<u8>>,
    rel: Vec<Vec<u8>>,
    /// Steps between two telemetry sends (1 = every step).
    tel_every: u64,
    /// Simulation time at which to stop, s.
    until_s: Option<f64>,
    /// Where [`Runner::run`]'s wall clock starts.
    wall_origin: Instant,
    observer: Option<Box<dyn Observer>>,
}

/// What a run did, for the closing summary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunStats {
    /// Vehicles simulated.
    pub vehicles: usize,
    /// Simulation time reached, s.
    pub sim_s: f64,
    /// Wall time taken, s.
    pub wall_s: f64,
    /// Frames sent (over every link).
    pub frames_out: u64,
    /// Inbound frames the signing check ignored (unsigned, wrongly signed or replayed).
    pub signing_ignored: u64,
}

impl std::fmt::Display for RunStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "simulated {:.1} s for {} vehicle(s) in {:.2} s wall (speed-up {:.2}), {} frames sent ({:.0} per second of simulation)",
            self.sim_s,
            self.vehicles,
            self.wall_s,
            self.sim_s / self.wall_s.max(1e-9),
            self.frames_out,
            self.frames_out as f64 / self.sim_s.max(1e-9)
        )?;
        if self.signing_ignored > 0 {
            write!(
                f,
                ", {} frames ignored by the signing check",
                self.signing_ignored
            )?;
        }
        Ok(())
    }
}

impl Runner {
    /// A runner for `vehicles` (all with the same step) over `transports`.
    pub fn new(
        vehicles: Vec<WiredNode>,
        transports: Vec<LinkSender>,
        inbound: Receiver<Inbound>,
        pace: Pace,
    ) -> Runner {
        let dt_s = vehicles
            .first()
            .map_or(1e-3, |v| v.node.autopilot().flight().dt_s());
        let mut served = vec![Vec::new(); transports.len()];
        for (vi, v) in vehicles.iter().enumerate() {
            for (local, &t) in v.links.iter().enumerate() {
                if let Some(s) = served.get_mut(t) {
                    s.push((vi, local));
                }
            }
        }
        let n = transports.len();
        let tel_every = if vehicles.len() >= MANY_VEHICLES {
            ((MANY_VEHICLES_BATCH_S / dt_s).round() as u64).max(1)
        } else {
            1
        };
        Runner {
            vehicles,
            transports,
            served,
            inbound,
            pace,
            steps: 0,
            dt_s,
            tlog: None,
            unix_start_us: 0,
            stop: Arc::new(AtomicBool::new(false)),
            tel: vec![Vec::new(); n],
            rel: vec![Vec::new(); n],
            tel_every,
            until_s: None,
            wall_origin: Instant::now(),
            observer: None,
        }
    }

    /// Shows the vehicles to `observer` between steps.
    pub fn with_observer(mut self, observer: Box<dyn Observer>) -> Runner {
        self.observer = Some(observer);
        self
    }

    fn observe(&mut self) {
        if let Some(o) = self.observer.as_mut() {
            o.look(Instant::now(), &mut self.vehicles.iter().map(|v| &v.node));
        }
    }

    /// Stops once simulation time reaches `seconds`.
    pub fn until(mut self, seconds: f64) -> Runner {
        self.until_s = Some(seconds);
        self
    }

    /// Records every frame in and out to `tlog`, stamped `unix_start_us` + simulation time.
    pub fn with_tlog(mut self, tlog: Tlog, unix_start_us: u64) -> Runner {
        self.tlog = Some(tlog);
        self.unix_start_us = unix_start_us;
        self
    }

    /// A flag that makes [`Runner::run`] return (after flushing) when set.
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        self.stop.clone()
    }

    /// Simulation time, s.
    pub fn sim_time_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }

    fn stamp_us(&self) -> u64 {
        self.unix_start_us + (self.sim_time_s() * 1e6).round() as u64
    }

    /// Hands an inbound frame to the vehicles of its link that it is addressed to, each told
    /// the wall time first: a client's message is dated when it is taken in, never earlier,
    /// so the timers that wait for clients cannot run out early.
    fn handle(&mut self, ev: Inbound) {
        let stamp = self.stamp_us();
        let wall_s = self.wall_origin.elapsed().as_secs_f64();
        if let (Some(t), Some(raw)) = (self.tlog.as_mut(), ev.raw.as_deref()) {
            t.record(stamp, raw);
        }
        let Some(served) = self.served.get(ev.link) else {
            return;
        };
        let target = ev.frame.target_system();
        let mut last = None;
        let mut vouched = false;
        for &(vi, local) in served {
            let addressed = target == 0 || target == self.vehicles[vi].node.sysid();
            if addressed && let Some(prev) = last.replace((vi, local)) {
                let node = &mut self.vehicles[prev.0].node;
                node.set_wall_time(wall_s);
                vouched |= node.receive(prev.1, ev.frame.clone(), ev.signature.clone());
            }
        }
        // The last (usually the only) recipient takes the frame without a copy.
        if let Some((vi, local)) = last {
            let node = &mut self.vehicles[vi].node;
            node.set_wall_time(wall_s);
            vouched |= node.receive(local, ev.frame, ev.signature);
        }
        // A UDP source is sent to only once a vehicle vouched for it (see links).
        if vouched
            && let Some(peer) = ev.peer
            && let Some(t) = self.transports.get(ev.link)
        {
            t.admit(peer);
        }
    }

    /// Has every vehicle frame what it queued since its step (the replies to inbound frames),
    /// gathers each vehicle's frames into its transport links' buffers, in vehicle order, and
    /// sends them, one batch per transport link and kind.
    fn flush(&mut self) {
        let stamp = self.stamp_us();
        for v in &mut self.vehicles {
            v.frame();
            let framed = &mut v.framed;
            if let Some(log) = self.tlog.as_mut() {
                for &(link, reliable, start, end) in &framed.spans {
                    let buf = if reliable {
                        &framed.reliable[link]
                    } else {
                        &framed.telemetry[link]
                    };
                    log.record(stamp, &buf[start..end]);
                }
            }
            framed.spans.clear();
            for (link, &t) in v.links.iter().enumerate() {
                for (own, all) in [
                    (&mut framed.reliable, &mut self.rel),
                    (&mut framed.telemetry, &mut self.tel),
                ] {
                    if let Some(bytes) = own.get_mut(link) {
                        all[t].extend_from_slice(bytes);
                        bytes.clear();
                    }
                }
            }
        }
        let send_telemetry = self.steps.is_multiple_of(self.tel_every);
        // The buffers are copied out and kept, so that they stop growing after the first
        // few steps instead of being allocated again at every flush.
        for (t, link) in self.transports.iter().enumerate() {
            link.send(&self.rel[t], true);
            self.rel[t].clear();
            if send_telemetry {
                link.send(&self.tel[t], false);
                self.tel[t].clear();
            }
        }
    }

    fn step_all(&mut self) {
        step_all_of(&mut self.vehicles, |v| {
            v.node.step();
            v.frame();
        });
        self.steps += 1;
    }

    /// Runs until the stop flag is set or the duration is reached; flushes the log and says
    /// what was done.
    pub fn run(mut self) -> RunStats {
        self.wall_origin = Instant::now();
        let started = self.wall_origin;
        let mut pacer = Pacer::new(self.pace, Duration::ZERO, self.sim_time_s());
        let mut last_report = Instant::now();
        let mut report_sim = self.sim_time_s();
        while !self.stop.load(Ordering::Relaxed) {
            let wall_s = started.elapsed().as_secs_f64();
            for v in &mut self.vehicles {
                v.node.set_wall_time(wall_s);
            }
            // Inbound first, so replies go out before the next steps.
            while let Ok(ev) = self.inbound.try_recv() {
                self.handle(ev);
            }
            self.flush();

            if let Some(end) = self.until_s
                && self.sim_time_s() + 0.5 * self.dt_s >= end
            {
                break;
            }
            let target = pacer.target(started.elapsed(), self.sim_time_s(), self.until_s);
            let mut batch = 0;
            while self.sim_time_s() + 0.5 * self.dt_s < target && batch < MAX_BATCH {
                self.step_all();
                batch += 1;
                if batch % 10 == 0 {
                    self.flush();
                    self.observe();
                }
            }
            self.flush();
            self.observe();
            if let Some(t) = self.tlog.as_mut() {
                t.flush();
            }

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
            let wait = pacer.wait(started.elapsed(), self.sim_time_s() + self.dt_s);
            // A closed queue (a run with no links at all) only means nothing will arrive:
            // the run goes on to its duration or its stop.
            let wait = wait.min(Duration::from_millis(50));
            let got = if wait.is_zero() {
                self.inbound.try_recv().ok()
            } else {
                match self.inbound.recv_timeout(wait) {
                    Ok(ev) => Some(ev),
                    Err(RecvTimeoutError::Timeout) => None,
                    Err(RecvTimeoutError::Disconnected) => {
                        std::thread::sleep(wait);
                        None
                    }
                }
            };
            if let Some(ev) = got {
                self.handle(ev);
            }
        }
        self.finish();
        RunStats {
            vehicles: self.vehicles.len(),
            sim_s: self.sim_time_s(),
            wall_s: started.elapsed().as_secs_f64(),
            frames_out: self.vehicles.iter().map(|v| v.framed.count).sum(),
            signing_ignored: self
                .vehicles
                .iter()
                .map(|v| {
                    let c = v.node.signing_counters();
                    c.unsigned + c.bad_signature + c.stale
                })
                .sum(),
        }
    }

    /// Sends everything still queued and closes the log.
    fn finish(&mut self) {
        let every = self.tel_every;
        self.tel_every = 1;
        self.flush();
        self.tel_every = every;
        // Dropping the log flushes and closes it.
        self.tlog = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn secs(s: f64) -> Duration {
        Duration::from_secs_f64(s)
    }

    #[test]
    fn a_fleet_shared_among_the_cores_steps_as_it_does_on_one() {
        use crate::mavlink::ground;
        let fleet = || -> Vec<Node> {
            (0..SHARDED_FROM + 8)
                .map(|i| {
                    let mut n = crate::mavlink::test_node(Default::default(), 1);
                    // Every other vehicle takes off, so that they differ.
                    if i % 2 == 0 {
                        for m in [ground::heartbeat(), ground::arm(true), ground::takeoff()] {
                            n.handle(0, ground::frame(m));
                        }
                    }
                    n
                })
                .collect()
        };
        let (mut one, mut shared) = (fleet(), fleet());
        for _ in 0..2000 {
            one.iter_mut().for_each(Node::step);
            step_all_of(&mut shared, Node::step);
        }
        for (a, b) in one.iter().zip(&shared) {
            assert_eq!(a.autopilot().state(), b.autopilot().state());
        }
        assert!(shared[0].autopilot().alt_above_home_m() > 1.0);
    }

    #[test]
    fn a_fleet_framed_among_the_cores_writes_the_bytes_it_writes_on_one() {
        use crate::mavlink::ground;
        let fleet = || -> Vec<WiredNode> {
            (0..SHARDED_FROM + 8)
                .map(|i| {
                    let mut n = crate::mavlink::test_node(Default::default(), 2);
                    if i % 3 == 0 {
                        for m in [ground::heartbeat(), ground::arm(true), ground::takeoff()] {
                            n.handle(0, ground::frame(m));
                        }
                    }
                    WiredNode::new(n, vec![0, 1])
                })
                .collect()
        };
        let (mut one, mut shared) = (fleet(), fleet());
        let step = |v: &mut WiredNode| {
            v.node.step();
            v.frame();
        };
        for _ in 0..500 {
            one.iter_mut().for_each(step);
            step_all_of(&mut shared, step);
        }
        for (a, b) in one.iter().zip(&shared) {
            assert_eq!(a.framed.telemetry, b.framed.telemetry);
            assert_eq!(a.framed.reliable, b.framed.reliable);
            assert_eq!(a.framed.spans, b.framed.spans);
        }
        // Both links stream, and the spans tile the buffers frame after frame.
        let v = &shared[0].framed;
        assert!(v.telemetry.len() == 2 && v.telemetry.iter().all(|b| b.len() > 1000));
        let telemetry_bytes: usize = v
            .spans
            .iter()
            .filter(|s| !s.1)
            .map(|&(_, _, start, end)| end - start)
            .sum();
        assert_eq!(
            telemetry_bytes,
            v.telemetry.iter().map(Vec::len).sum::<usize>()
        );
        assert_eq!(v.count as usize, v.spans.len());
    }

    #[test]
    fn simulation_time_is_due_at_real_time_times_the_speedup() {
        let mut p = Pacer::new(Pace::Speedup(2.0), secs(1.0), 10.0);
        assert!((p.target(secs(1.25), 10.0, None) - 10.5).abs() < 1e-12);
        // Ahead of time, it waits for the step's wall time: 10.6 s is due 0.3 s after 1.0 s.
        assert!((p.wait(secs(1.25), 10.6).as_secs_f64() - 0.05).abs() < 1e-9);
        assert_eq!(p.wait(secs(1.4), 10.6), Duration::ZERO);
    }

    #[test]
    fn a_simulation_far_behind_gives_up_catching_up_and_runs_on_from_where_it_is() {
        let mut p = Pacer::new(Pace::Speedup(1.0), Duration::ZERO, 0.0);
        // 3 s of wall time passed and the simulation is still at 1 s: 2 s behind.
        assert!((p.target(secs(3.0), 1.0, None) - 3.0).abs() < 1e-12);
        // From now on it is due only MAX_LAG_S ahead of where it was.
        assert!((p.target(secs(3.0), 1.0, None) - (1.0 + MAX_LAG_S)).abs() < 1e-9);
        assert!((p.target(secs(4.0), 1.0 + MAX_LAG_S, None) - (2.0 + MAX_LAG_S)).abs() < 1e-9);
        // Within the lag it catches up, the origin left where it is.
        let before = p;
        p.target(secs(4.1), 2.0 + MAX_LAG_S, None);
        assert_eq!(p, before);
    }

    #[test]
    fn flat_out_everything_is_due_at_once() {
        let mut p = Pacer::new(Pace::Max, secs(5.0), 0.0);
        assert_eq!(p.target(secs(5.0), 1e6, None), f64::INFINITY);
        assert_eq!(p.target(secs(5.0), 1e6, Some(7.0)), 7.0);
        assert_eq!(p.wait(secs(5.0), 1e6), Duration::ZERO);
    }

    #[test]
    fn a_slow_speedup_spreads_the_steps_over_wall_time() {
        let mut p = Pacer::new(Pace::Speedup(0.1), Duration::ZERO, 0.0);
        // One 1 ms step at 0.1× takes 10 ms of wall time.
        assert!((p.wait(Duration::ZERO, 0.001).as_secs_f64() - 0.01).abs() < 1e-9);
        assert!((p.target(secs(0.02), 0.0, None) - 0.002).abs() < 1e-12);
    }
}
