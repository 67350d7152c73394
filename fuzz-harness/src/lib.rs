//! The fuzz harness of svquad's inbound path: bytes → [`Decoder`] → [`Node::handle`] →
//! [`Node::step`], into a live vehicle, and the invariants every input must keep.
//!
//! An input is two control bytes followed by the bytes a link receives:
//!
//! | byte | bits | meaning |
//! |---|---|---|
//! | 0 | 0–1 | the vehicle before the stream, a [`Start`] |
//! | 0 | 2 | fix the checksums of the frames in the stream first ([`fix_checksums`]) |
//! | 0 | 3–5 | steps after each frame: 0, 1, 2, 4, 8, 16, 32 or 64 |
//! | 0 | 6–7 | steps after the stream: 0, 10, 100 or 1000 |
//! | 1 | 0–6 | bytes per piece of the stream (0: the whole stream as one piece) |
//! | 1 | 7 | the pieces are UDP datagrams ([`Decoder::push_datagram`]) rather than pieces of a TCP stream ([`Decoder::push`]) |
//!
//! A frame goes to link 0 or 1 by the low bit of its sequence number. Beyond "no panic", every
//! input must keep the vehicle's state finite ([`check_state`]), every parameter of the type
//! and within the range it is declared with ([`check_params`]), and everything the vehicle
//! sends a frame that decodes again ([`check_outbox`]). Parameters that ask more of the
//! integrator than its step allows may halt the physics (the plant then freezes at its last
//! sane state and the vehicle says so); they must never make it NaN.
//!
//! Two places run it: the cargo-fuzz target in `fuzz/` (see `scripts/fuzz`), and
//! `tests/replay.rs` here, which replays the seed corpus and every past crash kept in
//! `regressions/` as part of the ordinary test run.

pub mod seeds;
pub mod web;

use svquad::mavlink::codec::Decoder;
use svquad::mavlink::{FrameSink, LinkId, Node, NodeConfig};
use svquad::params::DEFS;
use svquad::vehicle::LandedState;

/// Steps after each frame, by bits 3–5 of the first control byte.
const STEPS_PER_FRAME: [usize; 8] = [0, 1, 2, 4, 8, 16, 32, 64];
/// Steps after the whole stream, by bits 6–7 of the first control byte.
const STEPS_AFTER: [usize; 4] = [0, 10, 100, 1000];
/// Longest a start state may take to leave the ground, steps (5 s at the default 1 kHz).
const MAX_STEPS_TO_AIRBORNE: usize = 5_000;

/// The vehicle an input starts from, by bits 0–1 of the first control byte.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// Disarmed on the ground at home, in POSCTL (as svquad boots).
    Ground,
    /// Armed on the ground, in POSCTL.
    Armed,
    /// Armed and taken off with MAV_CMD_NAV_TAKEOFF: just off the ground, climbing in
    /// AUTO.TAKEOFF.
    Flying,
    /// Flying the mission of [`seeds::mission_plan`], started with MAV_CMD_MISSION_START:
    /// just off the ground, climbing to its first item.
    Mission,
}

impl Start {
    /// The start state that bits 0–1 of `ctl` choose.
    pub fn from_control(ctl: u8) -> Start {
        match ctl & 3 {
            0 => Start::Ground,
            1 => Start::Armed,
            2 => Start::Flying,
            _ => Start::Mission,
        }
    }

    /// Its bits in the first control byte.
    pub fn bits(self) -> u8 {
        self as u8
    }

    /// A node in this state with two links, reached by feeding it real frames (from the
    /// ground station on link 0) and stepping it until it leaves the ground (steps are the
    /// costly part of an input, so no further), its outbox drained. Panics if the vehicle
    /// does not get there: every input would otherwise fuzz another state than it says.
    pub fn node(self) -> Node {
        let mut node = Node::new(NodeConfig::default());
        node.add_link();
        node.add_link();
        let msgs = match self {
            Start::Ground => Vec::new(),
            Start::Armed => vec![seeds::gcs_heartbeat(), seeds::arm(true)],
            Start::Flying => vec![seeds::gcs_heartbeat(), seeds::arm(true), seeds::takeoff()],
            Start::Mission => {
                let mut m = vec![seeds::gcs_heartbeat()];
                m.extend(seeds::upload(&seeds::mission_plan(), seeds::MISSION));
                m.push(seeds::mission_start());
                m
            }
        };
        let mut decoder = Decoder::new();
        decoder.push(&seeds::stream(seeds::GCS, &msgs));
        while let Some(frame) = decoder.next_frame() {
            node.handle(0, frame);
        }
        if matches!(self, Start::Flying | Start::Mission) {
            let airborne = |n: &Node| n.autopilot().landed_state() != LandedState::OnGround;
            for _ in 0..MAX_STEPS_TO_AIRBORNE {
                if airborne(&node) {
                    break;
                }
                node.step();
            }
            assert!(airborne(&node), "start state {self:?} did not take off");
        }
        assert_eq!(
            node.autopilot().armed(),
            self != Start::Ground,
            "start state {self:?}"
        );
        node.drain().for_each(drop);
        node
    }
}

/// How the stream reaches the decoder, by the second control byte: in pieces of a given size,
/// as a TCP link receives them or as UDP datagrams.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pieces {
    /// Bytes per piece; 0 for the whole stream as one piece.
    pub size: u8,
    /// Each piece is a datagram.
    pub datagrams: bool,
}

impl Pieces {
    /// The pieces that control byte `chunk` chooses.
    pub fn from_control(chunk: u8) -> Pieces {
        Pieces {
            size: chunk & 0x7f,
            datagrams: chunk & 0x80 != 0,
        }
    }

    /// Its control byte.
    pub fn bits(self) -> u8 {
        (self.size & 0x7f) | (u8::from(self.datagrams) << 7)
    }

    /// `stream` cut into its pieces.
    pub fn split(self, stream: &[u8]) -> std::slice::Chunks<'_, u8> {
        let size = match self.size {
            0 => stream.len().max(1),
            n => usize::from(n),
        };
        stream.chunks(size)
    }

    /// Hands one piece to `decoder` as its link would.
    pub fn push(self, decoder: &mut Decoder, piece: &[u8]) {
        if self.datagrams {
            decoder.push_datagram(piece);
        } else {
            decoder.push(piece);
        }
    }
}

/// Runs one fuzz input (see the module documentation for its layout).
pub fn run(data: &[u8]) {
    let [ctl, chunk, stream @ ..] = data else {
        return;
    };
    let per_frame = STEPS_PER_FRAME[usize::from((ctl >> 3) & 7)];
    let after = STEPS_AFTER[usize::from(ctl >> 6)];
    let mut bytes = stream.to_vec();
    if ctl & 4 != 0 {
        fix_checksums(&mut bytes);
    }
    let pieces = Pieces::from_control(*chunk);
    let mut node = Start::from_control(*ctl).node();
    let mut decoder = Decoder::new();
    let mut scratch = Vec::new();
    for piece in pieces.split(&bytes) {
        pieces.push(&mut decoder, piece);
        while let Some(frame) = decoder.next_frame() {
            node.handle(link_of(decoder.last_raw()), frame);
            check_params(&node);
            check_state(&node);
            for _ in 0..per_frame {
                node.step();
                check_state(&node);
            }
            check_outbox(&mut node, &mut scratch);
        }
    }
    for _ in 0..after {
        node.step();
        check_state(&node);
    }
    check_params(&node);
    check_outbox(&mut node, &mut scratch);
}

/// The link a raw frame arrives on: the low bit of its sequence number.
fn link_of(raw: &[u8]) -> usize {
    let seq = match raw.first() {
        Some(&svquad::mavlink::dialect::mavlink_core::MAV_STX_V2) => raw.get(4),
        _ => raw.get(2),
    };
    usize::from(seq.copied().unwrap_or(0) & 1)
}

/// Panics unless the vehicle's true state (position, velocity, attitude, rates, plates,
/// thrust, time, geodetic position) is finite.
pub fn check_state(node: &Node) {
    let ap = node.autopilot();
    let s = ap.state();
    let geo = ap.position_geo();
    let groups: [(&str, &[f64]); 9] = [
        ("time", &[s.time_s]),
        ("position", s.pos_ned.as_slice()),
        ("velocity", s.vel_ned.as_slice()),
        ("attitude", s.attitude.quaternion().coords.as_slice()),
        ("body rates", s.omega_frd.as_slice()),
        ("plate positions", s.plate_pos_m.as_slice()),
        ("plate velocities", s.plate_vel_mps.as_slice()),
        ("thrust", &s.thrust_n),
        (
            "geodetic position",
            &[geo.lat_deg, geo.lon_deg, geo.alt_amsl_m],
        ),
    ];
    for (what, values) in groups {
        assert!(
            values.iter().all(|v| v.is_finite()),
            "{what} is not finite at t = {} s: {values:?}",
            s.time_s
        );
    }
}

/// Panics unless every parameter has the type it is declared with and a finite value within
/// its declared range.
pub fn check_params(node: &Node) {
    let params = node.autopilot().params();
    for (i, def) in DEFS.iter().enumerate() {
        let value = params.get(i).expect("every declared parameter has a value");
        assert_eq!(value.kind(), def.kind, "{} changed type", def.name);
        let v = value.as_f64();
        assert!(
            v.is_finite() && def.min <= v && v <= def.max,
            "{} = {v} is outside {} … {}",
            def.name,
            def.min,
            def.max
        );
    }
}

/// Frames everything the node queued, as it goes on the wire (numbered and, with a key,
/// signed: [`Node::write_frames`]), and panics unless each frame decodes again. `scratch` is
/// reused between calls.
pub fn check_outbox(node: &mut Node, scratch: &mut Vec<u8>) {
    /// Every link's frames, of both kinds, into one buffer.
    struct OneBuffer<'a>(&'a mut Vec<u8>);
    impl FrameSink for OneBuffer<'_> {
        fn buffer(&mut self, _link: LinkId, _reliable: bool) -> &mut Vec<u8> {
            self.0
        }
        fn framed(&mut self, _link: LinkId, _reliable: bool, _start: usize) {}
    }
    scratch.clear();
    let sent = node.write_frames(&mut OneBuffer(scratch));
    let mut decoder = Decoder::new();
    decoder.push(scratch);
    let mut decoded = 0;
    while decoder.next_frame().is_some() {
        decoded += 1;
    }
    assert_eq!(decoded, sent, "not every frame the vehicle sent decodes");
}

/// Rewrites the checksum of every MAVLink 1 or 2 frame found in `bytes` (scanning for start
/// markers, skipping over each frame found and over a MAVLink 2 signature), so that mutated
/// frames reach the message decoders instead of stopping at the framer's CRC check.
pub fn fix_checksums(bytes: &mut [u8]) {
    use svquad::mavlink::dialect::MavMessage;
    use svquad::mavlink::dialect::mavlink_core::consts::v2;
    use svquad::mavlink::dialect::mavlink_core::{MAV_STX, MAV_STX_V2, Message, calculate_crc};
    let mut i = 0;
    while i + 3 <= bytes.len() {
        // Header length after the marker, offset of the message id, signature length.
        let (header, id_at, signature) = match bytes[i] {
            MAV_STX_V2 => {
                let flags = bytes[i + v2::INCOMPAT_FLAGS_OFFSET];
                let wide = flags & v2::IFLAG_SYSID32 != 0;
                let signed = flags & v2::IFLAG_SIGNED != 0;
                (
                    if wide {
                        v2::MAX_HEADER_SIZE
                    } else {
                        v2::MIN_HEADER_SIZE
                    },
                    if wide { 10 } else { 7 },
                    if signed { v2::SIGNATURE_SIZE } else { 0 },
                )
            }
            MAV_STX => (5, 5, 0),
            _ => {
                i += 1;
                continue;
            }
        };
        let end = i + 1 + header + usize::from(bytes[i + 1]);
        if end + 2 > bytes.len() {
            return;
        }
        let id = &bytes[i + id_at..];
        let id = if bytes[i] == MAV_STX {
            u32::from(id[0])
        } else {
            u32::from_le_bytes([id[0], id[1], id[2], 0])
        };
        let crc = calculate_crc(&bytes[i + 1..end], MavMessage::extra_crc(id));
        bytes[end..end + 2].copy_from_slice(&crc.to_le_bytes());
        i = end + 2 + signature;
    }
}

/// Handles `--gen-corpus DIR [--dict FILE]` on the command line: writes the seed corpus
/// ([`seeds::corpus`], checked to decode as built) into DIR and the dictionary into FILE.
/// Returns the exit code when the flag is given, None otherwise (fuzz as usual). libFuzzer
/// calls the target's initialisation before it reads its own flags, so this runs first.
pub fn gen_corpus_from_args() -> Option<i32> {
    let args: Vec<String> = std::env::args().collect();
    let at = args.iter().position(|a| a == "--gen-corpus")?;
    let Some(dir) = args.get(at + 1) else {
        eprintln!("usage: inbound --gen-corpus DIR [--dict FILE]");
        return Some(2);
    };
    let dict = args
        .iter()
        .position(|a| a == "--dict")
        .and_then(|i| args.get(i + 1));
    match write_corpus(std::path::Path::new(dir), dict.map(std::path::Path::new)) {
        Ok(n) => {
            eprintln!("inbound: wrote {n} seeds to {dir}");
            Some(0)
        }
        Err(e) => {
            eprintln!("inbound: {e}");
            Some(1)
        }
    }
}

fn write_corpus(dir: &std::path::Path, dict: Option<&std::path::Path>) -> Result<usize, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let seeds = seeds::corpus();
    for s in &seeds {
        // A seed that does not decode as built would fuzz something else than it says.
        if !s.frames_decode() {
            return Err(format!(
                "seed {} does not decode to its {} frames",
                s.name, s.frames
            ));
        }
        let path = dir.join(&s.name);
        std::fs::write(&path, &s.bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if let Some(path) = dict {
        std::fs::write(path, seeds::dictionary())
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(seeds.len())
}
