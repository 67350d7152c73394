//! The MAVLink face of one vehicle: microservices that translate between MAVLink and the
//! autopilot's domain types.
//!
//! A [`Node`] is sans-IO: frames come in through [`Node::handle`] with the link they arrived
//! on, everything the services send collects in one outbox, and [`Node::write_frames`] hands
//! it out as finished (numbered, signed) frames, so the transport carries bytes only. Time
//! is the simulation's. One file (or folder) per microservice; wire units and the dialect's
//! enums are converted in [`units`] and nowhere else. May depend on [`crate::vehicle`] and below; never on sockets or clocks.
//!
//! Depends on: textfile, params, control, sensors, estimator, flight, vehicle, ulog.

// Clients still send the legacy messages (SET_MODE, REQUEST_DATA_STREAM, PING, …) that
// MAVLink marks deprecated; answering them is the point.
#![allow(deprecated)]

pub mod codec;
mod command;
pub mod dialect;
mod frames;
mod ftp;
pub mod ground;
pub mod log_protocol;
pub mod mission_files;
mod mission_protocol;
pub mod mode;
mod offboard;
pub mod outbox;
mod param;
mod plates;
pub mod signing;
pub mod telemetry;
pub mod units;

use crate::params::{ParamSet, ParamStore};
use crate::vehicle::{Autopilot, LandedState, geo::GeoPoint};
use codec::Frame;
use dialect::mavlink_core::{MavHeader, Message};
use dialect::{
    MavMessage, MavModeFlag, MavResult, MavType, PING_DATA, SET_MODE_DATA, SETUP_SIGNING_DATA,
    TIMESYNC_DATA,
};
use mission_files::PlanSet;
use signing::{SecretKey, Signature, Signing, SigningCounters, Verdict};
use telemetry::{PlanStatus, Schedule, Sources};

pub use mission_protocol::{ItemError, PlanError};
pub use outbox::{Dest, Outbox, Outgoing, Queued};

/// Index of a link of this node (one per socket or server).
pub type LinkId = usize;

/// How a vehicle node is set up.
#[derive(Clone, Debug)]
pub struct NodeConfig {
    /// MAVLink system id.
    pub sysid: u8,
    /// Parameters at start.
    pub params: ParamSet,
    /// Home (and the local frame's origin).
    pub home: GeoPoint,
    /// Heading at start, rad.
    pub home_yaw_rad: f64,
    /// Unix time at boot, µs, for SYSTEM_TIME (given from outside, like all wall-clock values).
    pub unix_start_us: u64,
}

impl Default for NodeConfig {
    /// System 1 with the default parameters at the default home, heading north, booted at
    /// the Unix epoch.
    fn default() -> NodeConfig {
        NodeConfig {
            sysid: 1,
            params: ParamSet::default(),
            home: crate::vehicle::geo::DEFAULT_HOME,
            home_yaw_rad: 0.0,
            unix_start_us: 0,
        }
    }
}

/// Per-link state.
#[derive(Clone, Debug, Default)]
struct Link {
    schedule: Schedule,
    params: param::ListStream,
    /// The sequence number of the next frame sent on the link.
    seq: u8,
    /// Streams nothing by default (the live view's link).
    quiet: bool,
}

impl Link {
    /// The link's streams as at start: the defaults, or none for a quiet link.
    fn default_schedule(&self) -> Schedule {
        if self.quiet {
            Schedule::silent()
        } else {
            Schedule::default()
        }
    }
}

/// Where [`Node::write_frames`] puts finished frames: one byte buffer per link and kind (a
/// reliable reply or event, or droppable telemetry), told of each frame appended.
pub trait FrameSink {
    /// The buffer that frames for `link` of this kind are appended to.
    fn buffer(&mut self, link: LinkId, reliable: bool) -> &mut Vec<u8>;
    /// A frame was appended to that buffer, starting at `start`.
    fn framed(&mut self, link: LinkId, reliable: bool, start: usize);
}

/// Counters of what was refused, for diagnostics.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Frames addressed to another system or component.
    pub not_for_us: u64,
    /// Frames that did not decode.
    pub malformed: u64,
    /// Commands answered.
    pub commands: u64,
    /// Setpoints dropped as invalid.
    pub setpoints_ignored: u64,
}

/// One vehicle as a MAVLink autopilot.
pub struct Node {
    sysid: u8,
    ap: Autopilot,
    links: Vec<Link>,
    out: Outbox,
    params: param::Service,
    mission: mission_protocol::Service,
    last_landed: LandedState,
    unix_start_us: u64,
    counters: Counters,
    signing: Signing,
    /// Simulation time of the last "unsigned message ignored" notice, s.
    signing_notice_s: Option<f64>,
    /// The last "Setpoint ignored" text sent, and when (simulation time, s).
    setpoint_notice: Option<(String, f64)>,
    /// The flight logs (ULog) and the log service that lists and sends them.
    logs: Option<log_protocol::Service>,
}

/// Least simulation time between two notices that unsigned messages are being ignored, s.
const SIGNING_NOTICE_EVERY_S: f64 = 10.0;

/// Least simulation time between two identical "Setpoint ignored" notices, s: a client that
/// streams a bad setpoint at 50 Hz is told once a second, not 50 times, and the other peers
/// on the link are not flooded with its mistakes.
const SETPOINT_NOTICE_EVERY_S: f64 = 1.0;

/// The autopilot's component id.
pub const COMPID: u8 = 1;

impl Node {
    /// A node for a vehicle set up by `cfg`, with no links yet.
    pub fn new(cfg: NodeConfig) -> Node {
        let params = param::Service::new(cfg.params.clone());
        let ap = Autopilot::new(cfg.params, cfg.home, cfg.home_yaw_rad);
        Node {
            sysid: cfg.sysid,
            last_landed: ap.landed_state(),
            params,
            ap,
            links: Vec::new(),
            out: Outbox::default(),
            mission: mission_protocol::Service::default(),
            unix_start_us: cfg.unix_start_us,
            counters: Counters::default(),
            signing: Signing::new(None, cfg.unix_start_us),
            signing_notice_s: None,
            setpoint_notice: None,
            logs: None,
        }
    }

    /// Adds a link and returns its id.
    pub fn add_link(&mut self) -> LinkId {
        self.links.push(Link::default());
        self.links.len() - 1
    }

    /// Adds a link that streams no telemetry (it hears replies and events only, until a
    /// client asks for streams on it) and returns its id.
    pub fn add_quiet_link(&mut self) -> LinkId {
        self.links.push(Link {
            schedule: Schedule::silent(),
            quiet: true,
            ..Link::default()
        });
        self.links.len() - 1
    }

    /// The system id.
    pub fn sysid(&self) -> u8 {
        self.sysid
    }

    /// The autopilot.
    pub fn autopilot(&self) -> &Autopilot {
        &self.ap
    }

    /// What was refused so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The header of the next outgoing frame from this vehicle (the sequence is per link and
    /// filled in by the transport).
    pub fn header(&self) -> MavHeader {
        MavHeader {
            system_id: u32::from(self.sysid),
            component_id: COMPID,
            sequence: 0,
        }
    }

    /// Takes everything queued for sending.
    pub fn drain(&mut self) -> std::vec::Drain<'_, Queued> {
        self.out.drain()
    }

    /// Queues a reply or event (never dropped).
    fn send(&mut self, dest: Dest, msg: MavMessage) {
        self.out.reply(dest, msg);
    }

    /// The stored plans and the mission's progress, as MISSION_CURRENT reports them.
    fn plan_status(&self) -> PlanStatus {
        self.mission.plan_status(&self.ap)
    }

    /// True when a message addressed to (`sys`, `comp`) is for this vehicle's autopilot.
    fn for_us(&self, sys: u8, comp: u8) -> bool {
        (sys == 0 || sys == self.sysid) && (comp == 0 || comp == COMPID)
    }

    /// Installs a signing key: from now on every frame sent is signed and only validly signed
    /// frames are accepted (see [`signing`]).
    pub fn set_signing_key(&mut self, key: SecretKey) {
        self.signing.setup(*key.bytes(), 0);
    }

    /// True when inbound frames must be signed.
    pub fn signing_required(&self) -> bool {
        self.signing.required()
    }

    /// Frames the signing check ignored.
    pub fn signing_counters(&self) -> SigningCounters {
        self.signing.counters()
    }

    /// Frames everything queued: each message is encoded once per link it goes to, numbered
    /// with that link's sequence and signed when a key is installed, into `sink`. Returns the
    /// number of frames written. The transport then only carries bytes.
    pub fn write_frames(&mut self, sink: &mut impl FrameSink) -> u64 {
        let header = self.header();
        let n = self.links.len();
        let mut frames = 0;
        let queued = self.out.take();
        for q in &queued {
            let links = match q.dest {
                Dest::All => 0..n,
                Dest::Link(l) if l < n => l..l + 1,
                Dest::Link(_) => continue,
            };
            for l in links {
                let mut h = header;
                h.sequence = self.links[l].seq;
                self.links[l].seq = self.links[l].seq.wrapping_add(1);
                let buf = sink.buffer(l, q.reliable);
                let start = buf.len();
                match &q.item {
                    Outgoing::Msg(m) => codec::encode(buf, h, m),
                    Outgoing::RawAck {
                        command,
                        result,
                        target_system,
                        target_component,
                    } => codec::encode_raw_command_ack(
                        buf,
                        h,
                        *command,
                        *result,
                        *target_system,
                        *target_component,
                    ),
                }
                let sim_us = (self.ap.time_s() * 1e6) as u64;
                self.signing.sign(buf, start, l as u8, sim_us);
                sink.framed(l, q.reliable, start);
                frames += 1;
            }
        }
        // The queue's allocation is kept for the next step.
        self.out.restore(queued);
        frames
    }

    /// Signs the frame just encoded at `buf[start..]` for link `link`, if a key is installed.
    pub fn sign(&mut self, buf: &mut Vec<u8>, start: usize, link: LinkId) {
        let sim_us = (self.ap.time_s() * 1e6) as u64;
        self.signing.sign(buf, start, link as u8, sim_us);
    }

    /// Handles one inbound unsigned frame from link `link`.
    pub fn handle(&mut self, link: LinkId, frame: Frame) {
        self.receive(link, frame, None);
    }

    /// Handles one inbound frame from link `link` with its signature block, if it had one.
    /// Whatever the services and the autopilot had to say about it is in the outbox after.
    /// Returns true when the frame vouches for its sender: it passed the signing check, signed
    /// with the key when one is installed (an exempt unsigned RADIO_STATUS vouches for no
    /// one), so that a link may send to the address it came from.
    pub fn receive(&mut self, link: LinkId, frame: Frame, signature: Option<Signature>) -> bool {
        let vouched = self.dispatch(link, frame, signature);
        self.say_events();
        vouched
    }

    fn dispatch(&mut self, link: LinkId, frame: Frame, signature: Option<Signature>) -> bool {
        if link >= self.links.len() {
            return false;
        }
        if let Frame::Malformed { .. } = frame {
            self.counters.malformed += 1;
            return false;
        }
        let may_be_unsigned = matches!(
            frame,
            Frame::Message {
                msg: MavMessage::RADIO_STATUS(_),
                ..
            }
        );
        // Read before the frame is handled: a SETUP_SIGNING may change it.
        let required = self.signing.required();
        match self.signing.check(may_be_unsigned, signature.as_ref()) {
            Verdict::Accept => {}
            Verdict::Unsigned => {
                self.unsigned_notice();
                return false;
            }
            Verdict::BadSignature | Verdict::Stale => return false,
        }
        self.route(link, frame);
        !required || signature.is_some()
    }

    /// Hands a frame that passed the signing check to whom it is for.
    fn route(&mut self, link: LinkId, frame: Frame) {
        if let Some((sys, comp)) = frame.raw_target()
            && !self.for_us(sys, comp)
        {
            self.counters.not_for_us += 1;
            return;
        }
        match frame {
            Frame::Message { header, msg, .. } => self.handle_message(link, header, msg),
            Frame::UndecodableCommand {
                header,
                command,
                known_command,
                ..
            } => {
                self.counters.commands += 1;
                let to = (header.system_id as u8, header.component_id);
                let result = if known_command {
                    MavResult::MAV_RESULT_DENIED
                } else {
                    MavResult::MAV_RESULT_UNSUPPORTED
                };
                self.out.raw_ack(link, command, result, to);
            }
            Frame::UndecodableMissionItem {
                header,
                seq,
                command,
                frame,
                mission_type,
                known_command,
                ..
            } => {
                let from = (header.system_id as u8, header.component_id);
                self.mission.undecodable_item(
                    &mut self.ap,
                    seq,
                    command,
                    frame,
                    mission_type,
                    known_command,
                    from,
                    link,
                    &mut self.out,
                );
            }
            Frame::UndecodableParamSet {
                header, param_id, ..
            } => {
                let from = (header.system_id as u8, header.component_id);
                self.params
                    .wrong_type(&self.ap, &param_id, from, link, &mut self.out);
            }
            Frame::UndecodableMissionRequest { header, .. } => {
                let to = (header.system_id as u8, header.component_id);
                self.send(Dest::Link(link), mission_protocol::unsupported_type_ack(to));
            }
            Frame::Malformed { .. } => unreachable!("counted above"),
        }
    }

    /// Says now and then that unsigned messages are being ignored, so that a user whose
    /// client does not sign learns why it is not obeyed.
    fn unsigned_notice(&mut self) {
        let now = self.ap.time_s();
        if self
            .signing_notice_s
            .is_some_and(|t| now - t < SIGNING_NOTICE_EVERY_S)
        {
            return;
        }
        self.signing_notice_s = Some(now);
        let n = self.signing.counters().unsigned;
        self.say(
            crate::vehicle::Severity::Warning,
            &format!("Signing required: unsigned message ignored ({n} so far)"),
        );
    }

    /// SETUP_SIGNING, which reaches here only when signing is off or the message was signed
    /// with the current key.
    fn setup_signing(&mut self, s: &SETUP_SIGNING_DATA) {
        self.signing.setup(s.secret_key, s.initial_timestamp);
        let text = if self.signing.required() {
            "Signing key installed: unsigned messages are now ignored"
        } else {
            "Signing off"
        };
        self.say(crate::vehicle::Severity::Notice, text);
    }

    fn handle_message(&mut self, link: LinkId, header: MavHeader, msg: MavMessage) {
        let from = (header.system_id as u8, header.component_id);
        // Messages addressed to someone else are not ours to act on.
        if let (Some(ts), tc) = (msg.target_system_id(), msg.target_component_id())
            && !self.for_us(ts, tc.unwrap_or(0))
        {
            self.counters.not_for_us += 1;
            return;
        }
        match msg {
            MavMessage::HEARTBEAT(hb) => {
                if hb.mavtype == MavType::MAV_TYPE_GCS {
                    self.ap.gcs_heartbeat();
                }
            }
            MavMessage::COMMAND_LONG(c) => {
                self.counters.commands += 1;
                let cmd = command::Request::from_long(&c);
                self.run_command(link, from, cmd);
            }
            MavMessage::COMMAND_INT(c) => {
                self.counters.commands += 1;
                let cmd = command::Request::from_int(&c);
                self.run_command(link, from, cmd);
            }
            MavMessage::SET_MODE(m) => self.set_mode_message(&m),
            MavMessage::SETUP_SIGNING(s) => self.setup_signing(&s),
            MavMessage::MANUAL_CONTROL(m) => offboard::manual_control(&mut self.ap, &m),
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(m) => {
                let r = offboard::local_ned(&mut self.ap, &m);
                self.report(r);
            }
            MavMessage::SET_POSITION_TARGET_GLOBAL_INT(m) => {
                let r = offboard::global_int(&mut self.ap, &m);
                self.report(r);
            }
            MavMessage::SET_ATTITUDE_TARGET(m) => {
                let r = offboard::attitude(&mut self.ap, &m);
                self.report(r);
            }
            MavMessage::PLATE_SETPOINT(m) => {
                let r = plates::setpoint(&mut self.ap, &m);
                self.report(r);
            }
            MavMessage::REQUEST_DATA_STREAM(r) => {
                let now = self.ap.time_s();
                command::request_data_stream(&mut self.links[link].schedule, &r, now);
            }
            MavMessage::PING(p) if p.target_system == 0 => {
                self.send(
                    Dest::Link(link),
                    MavMessage::PING(PING_DATA {
                        time_usec: p.time_usec,
                        seq: p.seq,
                        target_system: from.0,
                        target_component: from.1,
                    }),
                );
            }
            MavMessage::TIMESYNC(t) if t.tc1 == 0 => {
                let now_ns = (self.ap.time_s() * 1e9) as i64;
                self.send(
                    Dest::Link(link),
                    MavMessage::TIMESYNC(TIMESYNC_DATA {
                        tc1: now_ns,
                        ts1: t.ts1,
                        target_system: from.0,
                        target_component: from.1,
                    }),
                );
            }
            MavMessage::FILE_TRANSFER_PROTOCOL(f) => {
                if let Some(reply) = ftp::reply(&f, from) {
                    self.send(Dest::Link(link), reply);
                }
            }
            MavMessage::LOG_REQUEST_LIST(r) => {
                if let Some(logs) = self.logs.as_mut() {
                    logs.list(&r, link, &mut self.out);
                }
            }
            MavMessage::LOG_REQUEST_DATA(r) => {
                if let Some(logs) = self.logs.as_mut() {
                    logs.request_data(&r, link, &mut self.out);
                }
            }
            MavMessage::LOG_ERASE(_) => {
                if let Some(logs) = self.logs.as_mut() {
                    logs.erase();
                }
            }
            MavMessage::LOG_REQUEST_END(_) => {
                if let Some(logs) = self.logs.as_mut() {
                    logs.end();
                }
            }
            MavMessage::PARAM_REQUEST_LIST(_) => {
                self.links[link].params.start();
            }
            MavMessage::PARAM_REQUEST_READ(r) => {
                self.params.read(&self.ap, &r, from, link, &mut self.out);
            }
            MavMessage::PARAM_SET(p) => {
                self.params.set(&mut self.ap, &p, from, link, &mut self.out);
            }
            other => {
                self.mission
                    .handle(&mut self.ap, &other, from, link, &mut self.out);
            }
        }
    }

    /// Queues a STATUSTEXT (chunked when long) for every link.
    fn say(&mut self, severity: crate::vehicle::Severity, text: &str) {
        self.out.say(severity, text);
    }

    /// Tells the peers that a setpoint was dropped, and why; the same reason again within
    /// [`SETPOINT_NOTICE_EVERY_S`] is only counted.
    fn report(&mut self, r: Result<(), impl std::fmt::Display>) {
        let Err(e) = r else {
            return;
        };
        self.counters.setpoints_ignored += 1;
        let text = format!("Setpoint ignored: {e}");
        let now = self.ap.time_s();
        if let Some((last, at)) = &self.setpoint_notice
            && *last == text
            && now - at < SETPOINT_NOTICE_EVERY_S
        {
            return;
        }
        self.say(crate::vehicle::Severity::Warning, &text);
        self.setpoint_notice = Some((text, now));
    }

    fn set_mode_message(&mut self, m: &SET_MODE_DATA) {
        if !m
            .base_mode
            .contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
        {
            return;
        }
        match mode::from_custom_mode(m.custom_mode) {
            Some(mode) => {
                self.ap.command(crate::vehicle::Command::SetMode(mode));
            }
            None => self.say(
                crate::vehicle::Severity::Critical,
                &format!("Unknown mode 0x{:08x}", m.custom_mode),
            ),
        }
    }

    fn run_command(&mut self, link: LinkId, from: (u8, u8), req: command::Request) {
        let plans = self.plan_status();
        let mut ctx = command::Context {
            ap: &mut self.ap,
            schedule: &mut self.links[link].schedule,
            params: &mut self.params,
            plans: &plans,
            unix_start_us: self.unix_start_us,
        };
        let reboots = ctx.ap.reboots();
        let answer = command::answer(&mut ctx, &req, from);
        if self.ap.reboots() != reboots {
            // A real autopilot's reboot starts its MAVLink streams again at their defaults,
            // on every link, whatever rates clients had set.
            for l in &mut self.links {
                l.schedule = l.default_schedule();
            }
        }
        for m in answer {
            self.send(Dest::Link(link), m);
        }
    }

    /// Moves the autopilot's status events into the outbox as STATUSTEXT, after what the
    /// services queued for the same message or step.
    fn say_events(&mut self) {
        let events = self.ap.take_events();
        if let Some(logs) = self.logs.as_mut() {
            logs.recorder.events(self.ap.time_s(), &events);
        }
        for e in events {
            self.say(e.severity, &e.text);
        }
    }

    /// Logs every flight as a ULog file under `dir` (PX4's `log/`), written by `writer`, and
    /// serves the files over the MAVLink log protocol.
    pub fn attach_flight_logs(
        &mut self,
        dir: std::path::PathBuf,
        writer: crate::ulog::writer::LogWriter,
    ) {
        let recorder = crate::ulog::FlightRecorder::new(dir, writer, self.unix_start_us);
        self.logs = Some(log_protocol::Service::new(recorder));
    }

    /// Applies a parameter set (e.g. loaded from storage) as if set one by one.
    pub fn set_params(&mut self, params: ParamSet) {
        self.ap.set_params(params);
    }

    /// Makes parameter sets persist in `store`; `base` (defaults and `--params`) is what a
    /// PREFLIGHT_STORAGE reset returns to and what saved values are loaded on top of.
    pub fn attach_param_store(&mut self, store: Box<dyn ParamStore>, base: ParamSet) {
        self.params = param::Service::with_store(store, base);
    }

    /// Stores mission, fence and rally plans (e.g. from `--mission`), checked as an upload.
    pub fn load_plans(&mut self, plans: &PlanSet) -> Result<(), mission_protocol::PlanError> {
        let r = self.mission.load_plans(&mut self.ap, plans);
        self.say_events();
        r
    }

    /// Tells the node the wall time, s since any fixed origin, for the timers that wait for a
    /// client (the mission upload's retries and the autopilot's; see
    /// [`crate::vehicle::inputs`] for the two clocks).
    pub fn set_wall_time(&mut self, wall_s: f64) {
        self.ap.set_wall_time(wall_s);
    }

    /// Lets the vehicle's estimator converge before any link opens ([`Autopilot::settle`]).
    pub fn settle(&mut self, max_s: f64) {
        self.ap.settle(max_s);
    }

    /// One fixed step: the autopilot and plant move, then the services queue what is due.
    pub fn step(&mut self) {
        self.ap.step();
        self.mission.step(&mut self.ap, &mut self.out);
        self.say_events();
        for index in self.ap.take_param_changes() {
            if let Some(m) = self.params.adopt(&mut self.ap, index) {
                self.out.reply(Dest::All, m);
            }
        }
        if let Some(logs) = self.logs.as_mut() {
            logs.recorder.after_step(&self.ap);
            logs.poll(&mut self.out);
        }
        let now = self.ap.time_s();
        // Landed-state changes go out at once (EXTENDED_SYS_STATE "on change").
        if self.ap.landed_state() != self.last_landed {
            self.last_landed = self.ap.landed_state();
            self.out
                .reply(Dest::All, telemetry::extended_sys_state(&self.ap));
        }
        let plans = self.plan_status();
        let src = Sources {
            ap: &self.ap,
            plans: &plans,
            unix_start_us: self.unix_start_us,
        };
        let out = &mut self.out;
        for (i, link) in self.links.iter_mut().enumerate() {
            link.schedule.due(now, |stream| {
                if let Some(m) = stream.message(&src) {
                    out.stream(Dest::Link(i), m);
                }
            });
            for m in link.params.poll(&self.ap) {
                out.reply(Dest::Link(i), m);
            }
        }
    }
}

/// A vehicle at the default home with `links` links and `params`, its start-up output
/// drained (for the tests of the microservices).
#[cfg(test)]
pub(crate) fn test_node(params: ParamSet, links: usize) -> Node {
    let mut n = Node::new(NodeConfig {
        params,
        ..NodeConfig::default()
    });
    // As `svquad run` meets its clients: the estimator settled (arming waits for it).
    n.settle(60.0);
    for _ in 0..links {
        n.add_link();
    }
    n.drain().for_each(drop);
    n
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod proptests;
