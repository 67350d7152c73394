//! MAVLink 2 message signing (<https://mavlink.io/en/guide/message_signing.html>).
//!
//! With a secret key installed, every frame the vehicle sends is signed, and inbound frames
//! must carry a valid signature with a timestamp newer than the last one of their stream
//! (link id, system, component); anything else is ignored and counted. Without a key nothing
//! is checked. The key comes from a file (`--signing-key`) or from SETUP_SIGNING, which is
//! honoured when no key is installed yet (first use, on the loopback-only default links) or
//! when it is itself signed with the current key; an all-zero key turns signing off.
//!
//! Timestamps are 48-bit and bounded: neither SETUP_SIGNING nor a signed frame moves the
//! newest timestamp more than [`NEW_STREAM_WINDOW`] past the vehicle's clock, so that no value (`initial_timestamp = u64::MAX`) locks new streams out or
//! overflows; a correctly signed SETUP_SIGNING then always gets through. Installing the key
//! already installed keeps every stream's last timestamp, so that a re-key opens no window for
//! replays; a new key forgets them (frames signed with the old one no longer check out).
//!
//! Sans-IO and deterministic: the local timestamp is the boot's Unix time (given from
//! outside) plus simulation time. The hashing is mavlink-core's.

use super::dialect::mavlink_core::{MAVLinkV2MessageRaw, calculate_crc};
use super::dialect::{MavMessage, mavlink_core::Message};
use std::collections::HashMap;
use std::path::Path;

/// Offset of signing timestamps: 2015-01-01T00:00:00Z as Unix time, µs.
const EPOCH_2015_US: u64 = 1_420_070_400_000_000;
/// A new stream whose timestamp is further than this behind the newest seen is refused
/// (10 µs units: one minute).
const NEW_STREAM_WINDOW: u64 = 6_000_000;
/// The largest timestamp a signature block holds (48 bits).
const MAX_TIMESTAMP: u64 = (1 << 48) - 1;
/// Streams remembered; only validly signed frames create one.
const MAX_STREAMS: usize = 256;
/// Bytes of a signature block: link id, 48-bit timestamp, 48-bit signature.
const SIGNATURE_LEN: usize = 13;
/// Header length of a MAVLink 2 frame, marker included.
const HEADER_LEN: usize = 10;

/// A 32-byte signing key.
#[derive(Clone, PartialEq, Eq)]
pub struct SecretKey([u8; 32]);

impl std::fmt::Debug for SecretKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("SecretKey(..)")
    }
}

/// Why a key file was refused.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// The file could not be read.
    #[error("cannot read signing key {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The text is not 64 hexadecimal digits.
    #[error("signing key {path}: expected 64 hexadecimal digits (32 bytes), {what}")]
    Format {
        /// The file.
        path: String,
        /// What was found instead.
        what: String,
    },
    /// The key is all zeros, which MAVLink reserves for "signing off".
    #[error("signing key {path}: an all-zero key means no signing; give a real key")]
    Zero {
        /// The file.
        path: String,
    },
}

impl SecretKey {
    /// A key from its 32 bytes.
    pub fn new(bytes: [u8; 32]) -> SecretKey {
        SecretKey(bytes)
    }

    /// The key's bytes.
    pub fn bytes(&self) -> &[u8; 32] {
        &self.0
    }

    /// Reads a key file: 64 hexadecimal digits, surrounding white space ignored.
    pub fn load(path: &Path) -> Result<SecretKey, KeyError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| KeyError::Read {
            path: name.clone(),
            source,
        })?;
        let hex = text.trim();
        let bad = |what: String| KeyError::Format {
            path: name.clone(),
            what,
        };
        if hex.len() != 64 {
            return Err(bad(format!("found {} characters", hex.len())));
        }
        let mut key = [0u8; 32];
        for (i, byte) in key.iter_mut().enumerate() {
            let pair = hex
                .get(2 * i..2 * i + 2)
                .ok_or_else(|| bad("non-ASCII text".into()))?;
            *byte = u8::from_str_radix(pair, 16)
                .map_err(|_| bad(format!("{pair:?} at offset {}", 2 * i)))?;
        }
        if key == [0; 32] {
            return Err(KeyError::Zero { path: name });
        }
        Ok(SecretKey(key))
    }
}

/// The signature block of a received frame, kept with the frame's bytes to check it.
#[derive(Clone, Debug)]
pub struct Signature {
    raw: Box<MAVLinkV2MessageRaw>,
}

impl Signature {
    /// The signature block of `raw`, if it is a signed MAVLink 2 frame.
    pub fn of(raw: &MAVLinkV2MessageRaw) -> Option<Signature> {
        let signed = raw.incompatibility_flags() & 0x01 != 0;
        signed.then(|| Signature {
            raw: Box::new(*raw),
        })
    }

    fn stream(&self) -> (u8, u32, u8) {
        (
            self.raw.signature_link_id(),
            self.raw.system_id(),
            self.raw.component_id(),
        )
    }

    fn valid_with(&self, key: &SecretKey) -> bool {
        let mut value = [0u8; 6];
        self.raw.calculate_signature(&key.0, &mut value);
        value == self.raw.signature_value()
    }
}

/// What the signing check made of an inbound frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Accepted: signing is off, the signature is valid, or the message may come unsigned.
    Accept,
    /// Ignored: unsigned (or MAVLink 1) while signing is required.
    Unsigned,
    /// Ignored: signed with another key.
    BadSignature,
    /// Ignored: a timestamp not newer than its stream's last (a replay), or too old.
    Stale,
}

/// Counts of frames the signing check ignored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SigningCounters {
    /// Unsigned frames ignored.
    pub unsigned: u64,
    /// Frames with a wrong signature ignored.
    pub bad_signature: u64,
    /// Replayed or stale frames ignored.
    pub stale: u64,
}

/// The signing state of one vehicle.
#[derive(Debug)]
pub struct Signing {
    key: Option<SecretKey>,
    /// Last accepted timestamp per (link id, system, component).
    streams: HashMap<(u8, u32, u8), u64>,
    /// Newest timestamp accepted or given by SETUP_SIGNING.
    newest: u64,
    /// Next timestamp for an outgoing frame.
    next_out: u64,
    /// Timestamp at boot (10 µs units since 2015).
    boot: u64,
    /// The vehicle's clock as last told (boot plus simulation time, by [`Signing::sign`]).
    clock: u64,
    counters: SigningCounters,
}

/// A signing timestamp (10 µs units since 2015) for a Unix time in µs.
pub fn timestamp_of_unix_us(unix_us: u64) -> u64 {
    unix_us.saturating_sub(EPOCH_2015_US) / 10
}

impl Signing {
    /// Signing state for a vehicle booted at `unix_start_us`, with `key` installed (or none).
    pub fn new(key: Option<SecretKey>, unix_start_us: u64) -> Signing {
        let boot = timestamp_of_unix_us(unix_start_us);
        Signing {
            key,
            streams: HashMap::new(),
            newest: boot,
            next_out: boot,
            boot,
            clock: boot,
            counters: SigningCounters::default(),
        }
    }

    /// True when inbound frames must be signed (a key is installed).
    pub fn required(&self) -> bool {
        self.key.is_some()
    }

    /// What was ignored so far.
    pub fn counters(&self) -> SigningCounters {
        self.counters
    }

    /// Checks an inbound frame with its signature block (if any), and counts what it
    /// ignores. `may_be_unsigned` exempts the frame from signing (PX4 lets RADIO_STATUS
    /// through unsigned).
    pub fn check(&mut self, may_be_unsigned: bool, signature: Option<&Signature>) -> Verdict {
        let verdict = self.verdict(may_be_unsigned, signature);
        match verdict {
            Verdict::Accept => {}
            Verdict::Unsigned => self.counters.unsigned += 1,
            Verdict::BadSignature => self.counters.bad_signature += 1,
            Verdict::Stale => self.counters.stale += 1,
        }
        verdict
    }

    fn verdict(&mut self, may_be_unsigned: bool, signature: Option<&Signature>) -> Verdict {
        let Some(key) = &self.key else {
            return Verdict::Accept;
        };
        let Some(sig) = signature else {
            return if may_be_unsigned {
                Verdict::Accept
            } else {
                Verdict::Unsigned
            };
        };
        if !sig.valid_with(key) {
            return Verdict::BadSignature;
        }
        let stamp = sig.raw.signature_timestamp();
        let stream = sig.stream();
        match self.streams.get(&stream) {
            Some(&last) if stamp <= last => return Verdict::Stale,
            None if stamp.saturating_add(NEW_STREAM_WINDOW) < self.newest => {
                return Verdict::Stale;
            }
            None if self.streams.len() >= MAX_STREAMS => return Verdict::Stale,
            _ => {}
        }
        self.streams.insert(stream, stamp);
        self.newest = self.newest.max(stamp.min(self.furthest()));
        Verdict::Accept
    }

    /// The furthest the newest timestamp may be moved now: a new stream's window past the
    /// vehicle's clock, within 48 bits. Past its own clock, not past the newest timestamp:
    /// repeated far timestamps would otherwise move it a window further each time.
    fn furthest(&self) -> u64 {
        self.clock
            .saturating_add(NEW_STREAM_WINDOW)
            .min(MAX_TIMESTAMP)
    }

    /// Installs `key` (all zeros: signing off) and moves the timestamps up to
    /// `initial_timestamp`, as SETUP_SIGNING asks, but never past [`Signing::furthest`]. The
    /// caller decides whether the message may change the key (it passed [`Signing::check`]:
    /// signed with the current key, or no key was installed). The same key again keeps the
    /// streams' last timestamps: a frame seen before stays a replay.
    pub fn setup(&mut self, key: [u8; 32], initial_timestamp: u64) {
        let key = (key != [0; 32]).then_some(SecretKey(key));
        if key != self.key {
            self.streams.clear();
        }
        self.key = key;
        let initial = initial_timestamp.min(self.furthest());
        self.newest = self.newest.max(initial);
        self.next_out = self.next_out.max(initial);
    }

    /// Signs the unsigned MAVLink 2 frame at `buf[start..]` in place (it gains the signed
    /// flag, a new CRC and its signature block), from link `link_id` at simulation time
    /// `sim_us` since boot. Nothing happens without a key.
    pub fn sign(&mut self, buf: &mut Vec<u8>, start: usize, link_id: u8, sim_us: u64) {
        let now = self.boot.saturating_add(sim_us / 10).min(MAX_TIMESTAMP);
        self.clock = self.clock.max(now);
        let Some(key) = &self.key else {
            return;
        };
        let frame = &mut buf[start..];
        if frame.len() < HEADER_LEN + 2 || frame[0] != super::dialect::mavlink_core::MAV_STX_V2 {
            return;
        }
        let len = usize::from(frame[1]);
        let msg_id = u32::from_le_bytes([frame[7], frame[8], frame[9], 0]);
        let crc_at = HEADER_LEN + len;
        frame[2] |= 0x01;
        let crc = calculate_crc(&frame[1..crc_at], MavMessage::extra_crc(msg_id));
        frame[crc_at..crc_at + 2].copy_from_slice(&crc.to_le_bytes());
        let stamp = self.next_out.max(now).min(MAX_TIMESTAMP);
        self.next_out = stamp.saturating_add(1);
        buf.push(link_id);
        buf.extend_from_slice(&stamp.to_le_bytes()[..6]);
        let mut raw = MAVLinkV2MessageRaw::new();
        let whole = &buf[start..];
        raw.as_mut_slice()[..whole.len()].copy_from_slice(whole);
        let mut value = [0u8; 6];
        raw.calculate_signature(&key.0, &mut value);
        buf.extend_from_slice(&value);
        debug_assert_eq!(buf.len() - start, crc_at + 2 + SIGNATURE_LEN);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::codec::{Decoder, encode};
    use crate::mavlink::dialect::HEARTBEAT_DATA;
    use crate::mavlink::dialect::mavlink_core::MavHeader;

    const BOOT_US: u64 = 1_800_000_000_000_000;

    fn key(b: u8) -> SecretKey {
        SecretKey::new([b; 32])
    }

    /// A heartbeat from (sys 255, comp 190) signed by `by` on link `link` at `sim_us`.
    fn signed_heartbeat(by: &mut Signing, link: u8, sim_us: u64) -> Vec<u8> {
        let mut b = Vec::new();
        encode(
            &mut b,
            MavHeader {
                system_id: 255,
                component_id: 190,
                sequence: 0,
            },
            &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        );
        by.sign(&mut b, 0, link, sim_us);
        b
    }

    fn signature_of(bytes: &[u8]) -> Option<Signature> {
        let mut d = Decoder::new();
        d.push(bytes);
        d.next_frame().expect("a frame");
        d.last_signature()
    }

    #[test]
    fn without_a_key_everything_is_accepted_and_nothing_is_signed() {
        let mut s = Signing::new(None, BOOT_US);
        assert_eq!(s.check(false, None), Verdict::Accept);
        let mut b = vec![1, 2, 3];
        s.sign(&mut b, 0, 0, 0);
        assert_eq!(b, [1, 2, 3]);
    }

    #[test]
    fn a_frame_signed_with_the_key_is_accepted_once_and_its_replay_is_not() {
        let mut sender = Signing::new(Some(key(7)), BOOT_US);
        let mut vehicle = Signing::new(Some(key(7)), BOOT_US);
        let bytes = signed_heartbeat(&mut sender, 3, 1_000);
        assert_eq!(bytes[2] & 1, 1, "the signed flag is set");
        let sig = signature_of(&bytes).expect("the decoder keeps the signature");
        assert_eq!(vehicle.check(false, Some(&sig)), Verdict::Accept);
        assert_eq!(vehicle.check(false, Some(&sig)), Verdict::Stale);
        let later = signature_of(&signed_heartbeat(&mut sender, 3, 2_000)).unwrap();
        assert_eq!(vehicle.check(false, Some(&later)), Verdict::Accept);
        assert_eq!(vehicle.counters().stale, 1);
    }

    #[test]
    fn unsigned_and_wrongly_signed_frames_are_refused_and_counted() {
        let mut vehicle = Signing::new(Some(key(7)), BOOT_US);
        let mut other = Signing::new(Some(key(8)), BOOT_US);
        let wrong = signature_of(&signed_heartbeat(&mut other, 0, 0)).unwrap();
        assert_eq!(vehicle.check(false, None), Verdict::Unsigned);
        assert_eq!(vehicle.check(false, Some(&wrong)), Verdict::BadSignature);
        assert_eq!(vehicle.check(true, None), Verdict::Accept, "RADIO_STATUS");
        let c = vehicle.counters();
        assert_eq!((c.unsigned, c.bad_signature, c.stale), (1, 1, 0));
    }

    #[test]
    fn a_new_stream_more_than_a_minute_old_is_refused() {
        let mut vehicle = Signing::new(Some(key(7)), BOOT_US);
        let mut old = Signing::new(Some(key(7)), BOOT_US - 61_000_000);
        let sig = signature_of(&signed_heartbeat(&mut old, 0, 0)).unwrap();
        assert_eq!(vehicle.check(false, Some(&sig)), Verdict::Stale);
    }

    #[test]
    fn setup_installs_and_clears_the_key_and_moves_the_timestamps_up() {
        let mut s = Signing::new(None, BOOT_US);
        s.setup([5; 32], timestamp_of_unix_us(BOOT_US) + 1_000);
        assert_eq!(s.key, Some(key(5)));
        assert_eq!(s.next_out, timestamp_of_unix_us(BOOT_US) + 1_000);
        s.setup([0; 32], 0);
        assert!(!s.required());
    }

    #[test]
    fn setup_with_the_largest_timestamp_neither_overflows_nor_locks_new_streams_out() {
        let mut vehicle = Signing::new(Some(key(7)), BOOT_US);
        let mut gcs = Signing::new(Some(key(7)), BOOT_US);
        vehicle.setup([7; 32], u64::MAX);
        // Signing goes on, within 48 bits, without a panic (debug builds check overflow).
        for _ in 0..3 {
            let mut b = Vec::new();
            b.extend(signed_heartbeat(&mut vehicle, 0, 1_000));
            assert_eq!(b.len(), 12 + 13 + b[1] as usize);
        }
        assert!(vehicle.next_out <= MAX_TIMESTAMP + 1);
        // A ground station with a true clock opens a new stream: accepted.
        let sig = signature_of(&signed_heartbeat(&mut gcs, 4, 2_000)).unwrap();
        assert_eq!(vehicle.check(false, Some(&sig)), Verdict::Accept);
        // Setting it again moves it no further; a SETUP_SIGNING signed with the key, from a
        // true clock on a new stream, still gets through and installs its key.
        vehicle.setup([7; 32], u64::MAX);
        let mut recovering = Signing::new(Some(key(7)), BOOT_US);
        let sig = signature_of(&signed_heartbeat(&mut recovering, 6, 3_000)).unwrap();
        assert_eq!(vehicle.check(false, Some(&sig)), Verdict::Accept);
        vehicle.setup([9; 32], timestamp_of_unix_us(BOOT_US));
        let mut fresh = Signing::new(Some(key(9)), BOOT_US);
        let sig = signature_of(&signed_heartbeat(&mut fresh, 6, 4_000)).unwrap();
        assert_eq!(vehicle.check(false, Some(&sig)), Verdict::Accept);
    }

    #[test]
    fn installing_the_same_key_again_keeps_replays_out() {
        let mut vehicle = Signing::new(Some(key(7)), BOOT_US);
        let mut gcs = Signing::new(Some(key(7)), BOOT_US);
        let seen = signature_of(&signed_heartbeat(&mut gcs, 2, 1_000)).unwrap();
        assert_eq!(vehicle.check(false, Some(&seen)), Verdict::Accept);
        vehicle.setup([7; 32], 0);
        assert_eq!(vehicle.check(false, Some(&seen)), Verdict::Stale);
        // A new key forgets the streams; the old key's frames no longer check out anyway.
        vehicle.setup([8; 32], 0);
        assert_eq!(vehicle.check(false, Some(&seen)), Verdict::BadSignature);
    }

    #[test]
    fn outgoing_timestamps_follow_simulation_time_and_never_repeat() {
        let mut s = Signing::new(Some(key(1)), BOOT_US);
        let stamp = |b: &[u8]| {
            let n = b.len();
            let mut t = [0u8; 8];
            t[..6].copy_from_slice(&b[n - 12..n - 6]);
            u64::from_le_bytes(t)
        };
        let a = stamp(&signed_heartbeat(&mut s, 0, 5_000_000));
        let b = stamp(&signed_heartbeat(&mut s, 0, 5_000_000));
        assert_eq!(a, timestamp_of_unix_us(BOOT_US + 5_000_000));
        assert_eq!(b, a + 1);
    }

    #[test]
    fn key_files_are_64_hex_digits() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("k");
        std::fs::write(&p, format!("{}\n", "ab".repeat(32))).unwrap();
        assert_eq!(SecretKey::load(&p).unwrap(), SecretKey::new([0xab; 32]));
        std::fs::write(&p, "abc").unwrap();
        assert!(matches!(SecretKey::load(&p), Err(KeyError::Format { .. })));
        std::fs::write(&p, "zz".repeat(32)).unwrap();
        let e = SecretKey::load(&p).unwrap_err().to_string();
        assert!(e.contains("\"zz\" at offset 0"), "{e}");
        std::fs::write(&p, "00".repeat(32)).unwrap();
        assert!(matches!(SecretKey::load(&p), Err(KeyError::Zero { .. })));
    }
}
