//! The view's MAVLink link: frames the pages' orders as a ground station would (its own
//! system id, numbered, signed when it has a key) and reads the vehicles' answers on the link,
//! COMMAND_ACK for the page that asked and STATUSTEXT for every page.
//!
//! Depends on the local link of [`crate::server::links`], the codec and signing.

use super::control::Order;
use crate::mavlink::codec::{Decoder, Frame, encode};
use crate::mavlink::dialect::mavlink_core::MavHeader;
use crate::mavlink::dialect::*;
use crate::mavlink::signing::{SecretKey, Signing};
use crate::server::links::{LocalInbound, LocalOutbound};
use serde_json::json;
use std::collections::{HashMap, VecDeque};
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

struct Pending {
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
    pending: Mutex<HashMap<(u8, u32), VecDeque<Pending>>>,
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
        pending: Mutex::new(HashMap::new()),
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
    /// a message without an acknowledgement).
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
                lock(&self.pending)
                    .entry((sysid, command))
                    .or_default()
                    .push_back(Pending {
                        id,
                        op: op.to_string(),
                        to,
                    });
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
        let Some(p) = lock(&self.pending)
            .get_mut(&(from, ack.command as u32))
            .and_then(VecDeque::pop_front)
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
    while let Some(bytes) = outbound.recv().await {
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
