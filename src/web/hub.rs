//! The view's MAVLink link: frames the pages' orders as a ground station would (its own
//! system id, numbered, signed when it has a key) and reads the vehicles' answers on the link,
//! COMMAND_ACK for the page that asked and STATUSTEXT for every page.
//!
//! As the MAVLink command protocol has it, one command of a kind is in flight to a vehicle at
//! a time: an answer is matched by the vehicle and the command id, and a request the vehicle
//! does not answer within [`ANSWER_WITHIN`] (a frame lost on the way) is told so and
//! forgotten, so that a later answer never goes to the wrong request.
//!
//! Depends on the local link of [`crate::server::links`], the codec and signing.

use super::control::Order;
use crate::mavlink::codec::{Decoder, Frame, encode};
use crate::mavlink::dialect::mavlink_core::MavHeader;
use crate::mavlink::dialect::*;
use crate::mavlink::signing::{SecretKey, Signing};
use crate::server::links::{LocalInbound, LocalOutbound};
use serde_json::json;
use std::collections::HashMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU8, Ordering};
use std::time::{Duration, Instant};
use tokio::sync::{broadcast, mpsc};

/// The view's system id on its link: a ground station's, as QGroundControl's.
pub const VIEW_SYSID: u8 = 255;
/// The view's component id (MAV_COMP_ID_MISSIONPLANNER, a ground station's).
pub const VIEW_COMPID: u8 = 190;

/// A STATUSTEXT this recent, from the vehicle that refused a command, is the reason given.
const REASON_WITHIN: Duration = Duration::from_millis(500);
/// A command not answered this long after it was sent (or last said IN_PROGRESS) is taken
/// as lost: QGroundControl waits as long before it retries.
pub const ANSWER_WITHIN: Duration = Duration::from_secs(3);
/// How often the hub looks for commands that went unanswered.
const EXPIRY_EVERY: Duration = Duration::from_millis(250);

/// A request waiting for its COMMAND_ACK.
struct Pending {
    id: u64,
    op: String,
    to: mpsc::UnboundedSender<serde_json::Value>,
    /// When it was sent, or last answered IN_PROGRESS.
    since: Instant,
}

/// The requests in flight, at most one per (vehicle, command id).
#[derive(Default)]
struct PendingTable(HashMap<(u8, u32), Pending>);

impl PendingTable {
    /// Takes `p` for `key`, unless a request of that command to that vehicle is still in
    /// flight at `now`: then `p` comes back with the id of the request it waits for.
    fn insert(&mut self, key: (u8, u32), p: Pending, now: Instant) -> Result<(), (Pending, u64)> {
        match self.0.get(&key) {
            Some(old) if now.duration_since(old.since) < ANSWER_WITHIN => Err((p, old.id)),
            _ => {
                self.0.insert(key, p);
                Ok(())
            }
        }
    }

    /// The request an answer for `key` at `now` answers; it stays in flight while the vehicle
    /// says IN_PROGRESS. A request older than [`ANSWER_WITHIN`] is not answered by it.
    fn answer(&mut self, key: (u8, u32), in_progress: bool, now: Instant) -> Option<Answered> {
        let p = self.0.get_mut(&key)?;
        if now.duration_since(p.since) >= ANSWER_WITHIN {
            return None;
        }
        if in_progress {
            p.since = now;
            return Some(Answered {
                id: p.id,
                op: p.op.clone(),
                to: p.to.clone(),
            });
        }
        self.0.remove(&key).map(|p| Answered {
            id: p.id,
            op: p.op,
            to: p.to,
        })
    }

    /// Removes and returns the requests unanswered for [`ANSWER_WITHIN`] at `now`.
    fn expire(&mut self, now: Instant) -> Vec<(u8, Pending)> {
        let old: Vec<(u8, u32)> = self
            .0
            .iter()
            .filter(|(_, p)| now.duration_since(p.since) >= ANSWER_WITHIN)
            .map(|(k, _)| *k)
            .collect();
        old.into_iter()
            .filter_map(|k| self.0.remove(&k).map(|p| (k.0, p)))
            .collect()
    }
}

/// Who an answer goes to.
struct Answered {
    id: u64,
    op: String,
    to: mpsc::UnboundedSender<serde_json::Value>,
}

/// The link's state shared by the pages' connections.
pub struct Hub {
    inbound: LocalInbound,
    signer: Mutex<Option<Signing>>,
    seq: AtomicU8,
    started: Instant,
    /// Orders waiting for their COMMAND_ACK, by (vehicle, command id).
    pending: Mutex<PendingTable>,
    /// The last STATUSTEXT of each vehicle, and when it came.
    last_text: Mutex<HashMap<u8, (Instant, String)>>,
    /// A long STATUSTEXT's chunks so far, by vehicle: its id and the text.
    chunks: Mutex<HashMap<u8, (u16, String)>>,
    texts: broadcast::Sender<serde_json::Value>,
}

/// Starts the hub on `link`: `key` signs its frames (for `--web-control` with signing).
pub fn start_hub(
    inbound: LocalInbound,
    outbound: LocalOutbound,
    key: Option<SecretKey>,
    unix_now_us: u64,
) -> std::sync::Arc<Hub> {
    let hub = std::sync::Arc::new(Hub {
        inbound,
        signer: Mutex::new(key.map(|k| Signing::new(Some(k), unix_now_us))),
        seq: AtomicU8::new(0),
        started: Instant::now(),
        pending: Mutex::new(PendingTable::default()),
        last_text: Mutex::new(HashMap::new()),
        chunks: Mutex::new(HashMap::new()),
        texts: broadcast::channel(256).0,
    });
    tokio::spawn(read_answers(hub.clone(), outbound));
    hub
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Hub {
    /// True when the hub can sign its frames.
    pub fn can_sign(&self) -> bool {
        lock(&self.signer).is_some()
    }

    /// Every vehicle's STATUSTEXTs from now on, as the page's `text` messages.
    pub fn texts(&self) -> broadcast::Receiver<serde_json::Value> {
        self.texts.subscribe()
    }

    /// Sends `order` to vehicle `sysid`; the answer to request `id` goes to `to` (at once for
    /// a message without an acknowledgement). A command of a kind still in flight to that
    /// vehicle is refused, not sent: its answer could not be told from the other's.
    pub fn send(
        &self,
        order: Order,
        id: u64,
        op: &str,
        sysid: u8,
        to: mpsc::UnboundedSender<serde_json::Value>,
    ) {
        let msg = match order {
            Order::Command(m) => {
                let command = match &m {
                    MavMessage::COMMAND_LONG(c) => c.command as u32,
                    MavMessage::COMMAND_INT(c) => c.command as u32,
                    _ => 0,
                };
                let now = Instant::now();
                self.expire(now);
                let p = Pending {
                    id,
                    op: op.to_string(),
                    to,
                    since: now,
                };
                if let Err((p, waiting)) = lock(&self.pending).insert((sysid, command), p, now) {
                    let _ = p.to.send(json!({
                        "type": "error",
                        "id": id,
                        "error": format!(
                            "busy: the vehicle has not yet answered request {waiting} ({op}); \
                             nothing was sent"
                        ),
                    }));
                    return;
                }
                m
            }
            Order::Message(m) => {
                let _ = to.send(json!({"type": "ack", "id": id, "op": op, "result": "SENT"}));
                m
            }
        };
        let header = MavHeader {
            system_id: u32::from(VIEW_SYSID),
            component_id: VIEW_COMPID,
            sequence: self.seq.fetch_add(1, Ordering::Relaxed),
        };
        let mut buf = Vec::with_capacity(64);
        encode(&mut buf, header, &msg);
        if let Some(s) = lock(&self.signer).as_mut() {
            s.sign(&mut buf, 0, 0, self.started.elapsed().as_micros() as u64);
        }
        self.inbound.deliver(&buf);
    }

    fn answer(&self, from: u8, ack: &COMMAND_ACK_DATA) {
        if ack.target_system != VIEW_SYSID {
            return;
        }
        let in_progress = ack.result == MavResult::MAV_RESULT_IN_PROGRESS;
        let Some(p) =
            lock(&self.pending).answer((from, ack.command as u32), in_progress, Instant::now())
        else {
            return;
        };
        let result = format!("{:?}", ack.result);
        let result = result.trim_start_matches("MAV_RESULT_");
        let mut v = json!({"type": "ack", "id": p.id, "op": p.op, "result": result, "sysid": from});
        if ack.result != MavResult::MAV_RESULT_ACCEPTED
            && ack.result != MavResult::MAV_RESULT_IN_PROGRESS
            && let Some((at, text)) = lock(&self.last_text).get(&from)
            && at.elapsed() < REASON_WITHIN
        {
            v["reason"] = json!(text);
        }
        let _ = p.to.send(v);
    }

    /// Tells each request unanswered for [`ANSWER_WITHIN`] at `now` so, and forgets it.
    fn expire(&self, now: Instant) {
        let expired = lock(&self.pending).expire(now);
        for (sysid, p) in expired {
            let _ = p.to.send(json!({
                "type": "error",
                "id": p.id,
                "op": p.op,
                "error": format!(
                    "no answer from vehicle {sysid} within {} s: the command (or its answer) \
                     was lost, and may or may not have been carried out",
                    ANSWER_WITHIN.as_secs()
                ),
            }));
        }
    }

    fn text(&self, from: u8, t: &STATUSTEXT_DATA) {
        let bytes: Vec<u8> = t.text.iter().copied().take_while(|&b| b != 0).collect();
        let part = String::from_utf8_lossy(&bytes).into_owned();
        // A text longer than one message comes in chunks of one id; the last is not full.
        let last_chunk = bytes.len() < t.text.len();
        let text = if t.id == 0 {
            part
        } else {
            let mut chunks = lock(&self.chunks);
            let entry = chunks.entry(from).or_insert((t.id, String::new()));
            if entry.0 != t.id || t.chunk_seq == 0 {
                *entry = (t.id, String::new());
            }
            entry.1.push_str(&part);
            if !last_chunk {
                return;
            }
            std::mem::take(&mut entry.1)
        };
        let severity = format!("{:?}", t.severity);
        let severity = severity.trim_start_matches("MAV_SEVERITY_").to_lowercase();
        lock(&self.last_text).insert(from, (Instant::now(), text.clone()));
        let _ = self.texts.send(json!({
            "type": "text",
            "sysid": from,
            "severity": severity,
            "text": text,
        }));
    }
}

async fn read_answers(hub: std::sync::Arc<Hub>, mut outbound: LocalOutbound) {
    let mut expiry = tokio::time::interval(EXPIRY_EVERY);
    expiry.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        let bytes = tokio::select! {
            b = outbound.recv() => match b {
                Some(b) => b,
                None => return,
            },
            _ = expiry.tick() => {
                hub.expire(Instant::now());
                continue;
            }
        };
        let mut d = Decoder::new();
        d.push_datagram(&bytes);
        let mut acks = Vec::new();
        while let Some(frame) = d.next_frame() {
            let Frame::Message { header, msg, .. } = frame else {
                continue;
            };
            let from = header.system_id as u8;
            match msg {
                MavMessage::COMMAND_ACK(a) => acks.push((from, a)),
                MavMessage::STATUSTEXT(t) => hub.text(from, &t),
                _ => {}
            }
        }
        // The vehicle says why it refused a command just after it answers it: the texts of
        // the batch are read first, so that the answer carries its reason.
        for (from, a) in acks {
            hub.answer(from, &a);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pending(id: u64, since: Instant) -> (Pending, mpsc::UnboundedReceiver<serde_json::Value>) {
        let (to, rx) = mpsc::unbounded_channel();
        let p = Pending {
            id,
            op: "arm".into(),
            to,
            since,
        };
        (p, rx)
    }

    #[test]
    fn a_lost_command_expires_and_the_next_answer_goes_to_the_next_request() {
        let t0 = Instant::now();
        let key = (1, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM as u32);
        let mut table = PendingTable::default();
        let (lost, _rx1) = pending(1, t0);
        assert!(table.insert(key, lost, t0).is_ok());
        // While it may still be answered, another of the same command waits.
        let (early, _rx2) = pending(2, t0);
        let refused = table.insert(key, early, t0 + Duration::from_secs(1));
        assert_eq!(refused.err().map(|(_, waiting)| waiting), Some(1));
        // No answer came: it expires, and an answer after that is not its.
        let late = t0 + ANSWER_WITHIN;
        assert!(table.answer(key, false, late).is_none());
        let expired = table.expire(late);
        assert_eq!(expired.iter().map(|(_, p)| p.id).collect::<Vec<_>>(), [1]);
        let (next, _rx3) = pending(3, late);
        assert!(table.insert(key, next, late).is_ok());
        let got = table.answer(key, false, late + Duration::from_millis(5));
        assert_eq!(got.map(|a| a.id), Some(3));
        assert!(table.0.is_empty());
    }

    #[test]
    fn in_progress_keeps_a_request_in_flight_until_its_result() {
        let t0 = Instant::now();
        let key = (1, MavCmd::MAV_CMD_NAV_TAKEOFF as u32);
        let mut table = PendingTable::default();
        let (p, _rx) = pending(7, t0);
        assert!(table.insert(key, p, t0).is_ok());
        let step = ANSWER_WITHIN / 2;
        assert_eq!(table.answer(key, true, t0 + step).map(|a| a.id), Some(7));
        assert!(
            table.expire(t0 + ANSWER_WITHIN).is_empty(),
            "IN_PROGRESS renewed it"
        );
        let result_at = t0 + ANSWER_WITHIN + step / 2;
        assert_eq!(table.answer(key, false, result_at).map(|a| a.id), Some(7));
        assert!(
            table.answer(key, false, result_at).is_none(),
            "answered once"
        );
    }
}
