//! Sockets and peers: UDP links (to a fixed peer, or serving whoever speaks) and a TCP server.
//!
//! Link tasks run on tokio. They frame inbound bytes into MAVLink frames and hand them to the
//! simulation thread through a bounded queue (full = dropped and counted, like a saturated
//! radio); outbound bytes arrive per link on two queues: telemetry (bounded, dropped when the
//! link is congested) and replies (never dropped). Every link sends to every peer that spoke
//! to it recently, plus its configured peer.
//!
//! A UDP source address proves nothing (anyone can write it), so a UDP link sends to a peer
//! only once the simulation has vouched for it ([`LinkSender::admit`]): one of its frames
//! passed the signing check, which with signing on means it was validly signed. A spoofed
//! source then gets no telemetry, and cannot take the place of a real ground station.

use crate::mavlink::codec::{Decoder, Frame};
use crate::mavlink::signing::Signature;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, UdpSocket};
use tokio::sync::mpsc;

/// A peer that has been silent this long is no longer sent to.
const PEER_TIMEOUT: Duration = Duration::from_secs(10);
/// Most peers one UDP link tracks.
const MAX_PEERS: usize = 32;
/// A TCP peer whose writes stall this long is dropped.
const TCP_WRITE_TIMEOUT: Duration = Duration::from_secs(2);
/// Telemetry batches queued per link before new ones are dropped.
const TELEMETRY_QUEUE: usize = 64;
/// Batches queued per TCP connection.
const TCP_CONN_QUEUE: usize = 1024;
/// Room in a TCP connection's queue that telemetry leaves for replies: a client that falls
/// behind (MAVProxy at `--speedup max`) misses telemetry, and is dropped only when it stops
/// reading its replies too.
const TCP_REPLY_ROOM: usize = 256;
/// Receive buffer asked for each UDP socket, bytes. The system's default (about 208 KB on
/// Linux) overflows under a client's burst, a few hundred datagrams sent at once, and the
/// kernel then drops whatever comes next, replies' requests included; the system caps the
/// request at its maximum (`net.core.rmem_max`).
const UDP_RECV_BUFFER: usize = 4 << 20;

/// A frame that arrived on a link.
#[derive(Debug)]
pub struct Inbound {
    /// The link (its index in the order the links were opened).
    pub link: usize,
    /// The frame.
    pub frame: Frame,
    /// Its bytes on the wire, kept only when a telemetry log is being written.
    pub raw: Option<Vec<u8>>,
    /// Its MAVLink 2 signature block, if it was signed.
    pub signature: Option<Signature>,
    /// The address it came from, on a UDP link (to admit it as a peer once vouched for).
    pub peer: Option<SocketAddr>,
}

/// Counts shared between the link tasks and the simulation.
#[derive(Debug, Default)]
pub struct Stats {
    /// Inbound frames dropped because the simulation's queue was full.
    pub inbound_dropped: AtomicU64,
    /// Telemetry batches dropped because a link was congested.
    pub telemetry_dropped: AtomicU64,
    /// Bytes received.
    pub bytes_in: AtomicU64,
    /// Bytes sent.
    pub bytes_out: AtomicU64,
}

/// The simulation's handle on one link: where to put outbound bytes.
#[derive(Clone, Debug)]
pub struct LinkSender {
    telemetry: mpsc::Sender<Arc<[u8]>>,
    replies: mpsc::UnboundedSender<Arc<[u8]>>,
    admissions: mpsc::UnboundedSender<SocketAddr>,
    stats: Arc<Stats>,
}

impl LinkSender {
    /// Sends a batch of frames; telemetry is dropped when the link is congested.
    pub fn send(&self, bytes: &[u8], reliable: bool) {
        if bytes.is_empty() {
            return;
        }
        let b: Arc<[u8]> = bytes.into();
        if reliable {
            let _ = self.replies.send(b);
        } else if self.telemetry.try_send(b).is_err() {
            self.stats.telemetry_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Vouches for `peer`: a frame of its passed the signing check, so a UDP link sends to it
    /// from now on (until it falls silent). Sent before the replies to that frame, and taken
    /// before them, so that they reach it. Other links have no use for it.
    pub fn admit(&self, peer: SocketAddr) {
        let _ = self.admissions.send(peer);
    }
}

struct Outbound {
    telemetry: mpsc::Receiver<Arc<[u8]>>,
    replies: mpsc::UnboundedReceiver<Arc<[u8]>>,
    admissions: mpsc::UnboundedReceiver<SocketAddr>,
}

fn channels(stats: &Arc<Stats>) -> (LinkSender, Outbound) {
    let (tt, tr) = mpsc::channel(TELEMETRY_QUEUE);
    let (rt, rr) = mpsc::unbounded_channel();
    let (at, ar) = mpsc::unbounded_channel();
    (
        LinkSender {
            telemetry: tt,
            replies: rt,
            admissions: at,
            stats: stats.clone(),
        },
        Outbound {
            telemetry: tr,
            replies: rr,
            admissions: ar,
        },
    )
}

/// Hands decoded frames to the simulation.
#[derive(Clone)]
pub struct InboundSink {
    tx: SyncSender<Inbound>,
    stats: Arc<Stats>,
    keep_raw: bool,
}

impl InboundSink {
    /// A sink feeding `tx`; `keep_raw` passes each frame's bytes along (for `--tlog`).
    pub fn new(tx: SyncSender<Inbound>, stats: Arc<Stats>, keep_raw: bool) -> InboundSink {
        InboundSink {
            tx,
            stats,
            keep_raw,
        }
    }

    /// Frames `bytes` on `decoder` and queues what they hold. A datagram (`whole`, from UDP
    /// source `peer`) is framed on its own, to its end; stream bytes may end inside a frame
    /// that the next ones finish.
    fn deliver(
        &self,
        link: usize,
        decoder: &mut Decoder,
        bytes: &[u8],
        whole: bool,
        peer: Option<SocketAddr>,
    ) {
        self.stats
            .bytes_in
            .fetch_add(bytes.len() as u64, Ordering::Relaxed);
        if whole {
            decoder.push_datagram(bytes);
        } else {
            decoder.push(bytes);
        }
        while let Some(frame) = decoder.next_frame() {
            let raw = self.keep_raw.then(|| decoder.last_raw().to_vec());
            let signature = decoder.last_signature();
            let ev = Inbound {
                link,
                frame,
                raw,
                signature,
                peer,
            };
            if let Err(TrySendError::Full(_)) = self.tx.try_send(ev) {
                self.stats.inbound_dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

/// The process's own side of a link inside it (the web view's): it makes the frames the
/// vehicles hear on the link ([`LocalInbound`]) and reads what they send ([`LocalOutbound`]).
pub fn local_link(link: usize, sink: InboundSink) -> (LinkSender, LocalInbound, LocalOutbound) {
    let (sender, out) = channels(&sink.stats);
    (sender, LocalInbound { link, sink }, LocalOutbound { out })
}

/// Where a local link's frames go in.
#[derive(Clone)]
pub struct LocalInbound {
    link: usize,
    sink: InboundSink,
}

impl LocalInbound {
    /// Queues the whole frames in `bytes` for the simulation, as one datagram.
    pub fn deliver(&self, bytes: &[u8]) {
        self.sink
            .deliver(self.link, &mut Decoder::new(), bytes, true, None);
    }
}

/// What the vehicles send on a local link.
pub struct LocalOutbound {
    out: Outbound,
}

impl LocalOutbound {
    /// The next batch of frames (None: the simulation has ended).
    pub async fn recv(&mut self) -> Option<Arc<[u8]>> {
        tokio::select! {
            biased;
            b = self.out.replies.recv() => b,
            b = self.out.telemetry.recv() => b,
        }
    }
}

/// What a UDP link does with peers.
#[derive(Clone, Copy, Debug)]
pub enum UdpRole {
    /// Sends to a fixed address (and to whoever else speaks to it).
    Client(SocketAddr),
    /// Waits to be spoken to, then answers the speakers.
    Server,
}

/// Binds a UDP link at `bind` and starts its task; returns the bound address and the sender.
pub async fn spawn_udp(
    bind: SocketAddr,
    role: UdpRole,
    link: usize,
    sink: InboundSink,
) -> std::io::Result<(SocketAddr, LinkSender)> {
    let sock = bind_udp(bind).await?;
    let local = sock.local_addr()?;
    let (sender, out) = channels(&sink.stats);
    tokio::spawn(udp_task(sock, role, link, sink, out));
    Ok((local, sender))
}

/// A UDP socket bound at `bind`, with room for a burst ([`UDP_RECV_BUFFER`]).
async fn bind_udp(bind: SocketAddr) -> std::io::Result<UdpSocket> {
    let sock = UdpSocket::bind(bind).await?;
    if let Err(e) = socket2::SockRef::from(&sock).set_recv_buffer_size(UDP_RECV_BUFFER) {
        tracing::warn!("udp {bind}: receive buffer left at the system's default: {e}");
    }
    Ok(sock)
}

async fn udp_task(
    sock: UdpSocket,
    role: UdpRole,
    link: usize,
    sink: InboundSink,
    mut out: Outbound,
) {
    let mut buf = vec![0u8; 65_536];
    let mut peers: HashMap<SocketAddr, Instant> = HashMap::new();
    let fixed = match role {
        UdpRole::Client(a) => Some(a),
        UdpRole::Server => None,
    };
    let send_all = |bytes: &[u8], peers: &HashMap<SocketAddr, Instant>, sock: &UdpSocket| {
        let now = Instant::now();
        let mut sent_fixed = false;
        for (addr, heard) in peers {
            if now.duration_since(*heard) < PEER_TIMEOUT {
                for chunk in datagrams(bytes) {
                    let _ = sock.try_send_to(chunk, *addr);
                }
                sent_fixed |= Some(*addr) == fixed;
            }
        }
        if let (Some(addr), false) = (fixed, sent_fixed) {
            for chunk in datagrams(bytes) {
                let _ = sock.try_send_to(chunk, addr);
            }
        }
        sink.stats
            .bytes_out
            .fetch_add(bytes.len() as u64, Ordering::Relaxed);
    };
    loop {
        tokio::select! {
            biased;
            // Before the replies: a reply follows the admission of the peer it answers.
            a = out.admissions.recv() => match a {
                Some(peer) => admit(&mut peers, peer, Instant::now()),
                None => return,
            },
            b = out.replies.recv() => match b {
                Some(b) => send_all(&b, &peers, &sock),
                None => return,
            },
            r = sock.recv_from(&mut buf) => {
                let Ok((n, from)) = r else { continue };
                // A datagram holds whole frames: a fresh decoder per datagram keeps a bad
                // datagram from holding back the next one. Its source becomes a peer only
                // when the simulation vouches for it.
                sink.deliver(link, &mut Decoder::new(), &buf[..n], true, Some(from));
            }
            b = out.telemetry.recv() => match b {
                Some(b) => send_all(&b, &peers, &sock),
                None => return,
            },
        }
    }
}

/// Takes `peer` as heard from at `now`; a new one past [`MAX_PEERS`] takes the place of the
/// peer heard from longest ago.
fn admit(peers: &mut HashMap<SocketAddr, Instant>, peer: SocketAddr, now: Instant) {
    if !peers.contains_key(&peer)
        && peers.len() >= MAX_PEERS
        && let Some(old) = peers.iter().min_by_key(|(_, t)| **t).map(|(a, _)| *a)
    {
        peers.remove(&old);
    }
    peers.insert(peer, now);
}

/// Splits a batch of whole frames into datagrams of at most about 1400 bytes, never
/// cutting a frame.
fn datagrams(bytes: &[u8]) -> impl Iterator<Item = &[u8]> {
    const MTU: usize = 1400;
    let mut rest = bytes;
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let mut end = 0;
        while end < rest.len() {
            let len = frame_len(&rest[end..]);
            if end > 0 && end + len > MTU {
                break;
            }
            end += len;
        }
        let (a, b) = rest.split_at(end.min(rest.len()));
        rest = b;
        Some(a)
    })
}

/// Length of the MAVLink 2 frame at the start of `b` (our own output: always well formed).
fn frame_len(b: &[u8]) -> usize {
    if b.len() < 3 {
        return b.len();
    }
    let signed = b[2] & 1 != 0;
    (12 + usize::from(b[1]) + if signed { 13 } else { 0 }).min(b.len())
}

/// Binds a TCP server at `bind` and starts it; returns the bound address and the sender.
pub async fn spawn_tcp(
    bind: SocketAddr,
    link: usize,
    sink: InboundSink,
) -> std::io::Result<(SocketAddr, LinkSender)> {
    let listener = TcpListener::bind(bind).await?;
    let local = listener.local_addr()?;
    let (sender, out) = channels(&sink.stats);
    tokio::spawn(tcp_task(listener, link, sink, out));
    Ok((local, sender))
}

async fn tcp_task(listener: TcpListener, link: usize, sink: InboundSink, mut out: Outbound) {
    let mut conns: Vec<mpsc::Sender<Arc<[u8]>>> = Vec::new();
    let fan_out = |b: Arc<[u8]>, conns: &mut Vec<mpsc::Sender<Arc<[u8]>>>, reliable: bool| {
        conns.retain(|c| {
            // Telemetry skips a peer that is behind, leaving room for its replies.
            if !reliable && c.capacity() <= TCP_REPLY_ROOM {
                sink.stats.telemetry_dropped.fetch_add(1, Ordering::Relaxed);
                return !c.is_closed();
            }
            match c.try_send(b.clone()) {
                Ok(()) => true,
                // A peer that cannot keep up with its replies is dropped.
                Err(mpsc::error::TrySendError::Full(_)) => !reliable,
                Err(mpsc::error::TrySendError::Closed(_)) => false,
            }
        });
        sink.stats
            .bytes_out
            .fetch_add(b.len() as u64, Ordering::Relaxed);
    };
    loop {
        tokio::select! {
            biased;
            b = out.replies.recv() => match b {
                Some(b) => fan_out(b, &mut conns, true),
                None => return,
            },
            a = listener.accept() => {
                let Ok((stream, _)) = a else { continue };
                let _ = stream.set_nodelay(true);
                let (tx, rx) = mpsc::channel(TCP_CONN_QUEUE);
                conns.push(tx);
                tokio::spawn(tcp_conn(stream, link, sink.clone(), rx));
            }
            b = out.telemetry.recv() => match b {
                Some(b) => fan_out(b, &mut conns, false),
                None => return,
            },
        }
    }
}

async fn tcp_conn(
    stream: tokio::net::TcpStream,
    link: usize,
    sink: InboundSink,
    mut rx: mpsc::Receiver<Arc<[u8]>>,
) {
    let (mut rd, mut wr) = stream.into_split();
    let reader = tokio::spawn(async move {
        let mut decoder = Decoder::new();
        let mut buf = vec![0u8; 16_384];
        loop {
            match rd.read(&mut buf).await {
                Ok(0) | Err(_) => return,
                Ok(n) => sink.deliver(link, &mut decoder, &buf[..n], false, None),
            }
        }
    });
    while let Some(b) = rx.recv().await {
        match tokio::time::timeout(TCP_WRITE_TIMEOUT, wr.write_all(&b)).await {
            Ok(Ok(())) => {}
            _ => break,
        }
        if reader.is_finished() {
            break;
        }
    }
    reader.abort();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn udp_sockets_get_a_receive_buffer_for_bursts() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap_or_else(|e| panic!("{e}"));
        let sock = rt
            .block_on(bind_udp(
                "127.0.0.1:0".parse().unwrap_or_else(|e| panic!("{e}")),
            ))
            .unwrap_or_else(|e| panic!("{e}"));
        let got = socket2::SockRef::from(&sock)
            .recv_buffer_size()
            .unwrap_or_else(|e| panic!("{e}"));
        // The system grants up to its maximum (Linux reports twice what it grants).
        let max = std::fs::read_to_string("/proc/sys/net/core/rmem_max")
            .ok()
            .and_then(|s| s.trim().parse::<usize>().ok())
            .unwrap_or(UDP_RECV_BUFFER);
        let granted = UDP_RECV_BUFFER.min(max);
        assert!(
            got >= granted,
            "{got} bytes, {granted} asked for and allowed"
        );
    }

    #[test]
    fn a_tcp_client_that_falls_behind_misses_telemetry_but_keeps_its_replies() {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .unwrap_or_else(|e| panic!("{e}"));
        rt.block_on(async {
            let (tx, _inbound) = std::sync::mpsc::sync_channel(16);
            let sink = InboundSink::new(tx, Arc::new(Stats::default()), false);
            let any = "127.0.0.1:0".parse().unwrap_or_else(|e| panic!("{e}"));
            let (at, link) = spawn_tcp(any, 0, sink)
                .await
                .unwrap_or_else(|e| panic!("{e}"));
            let mut client = tokio::net::TcpStream::connect(at)
                .await
                .unwrap_or_else(|e| panic!("{e}"));
            // Accepted once a reply reaches it (until then the server has no one to send to).
            let mut hello = [0u8; 5];
            loop {
                link.send(b"HELLO", true);
                let read = client.read_exact(&mut hello);
                if let Ok(Ok(_)) = tokio::time::timeout(Duration::from_millis(50), read).await {
                    break;
                }
            }
            assert_eq!(&hello, b"HELLO");
            // Far more telemetry than the socket and the connection's queue hold, unread.
            let batch = vec![0u8; 16_384];
            // Paced so that the link's own queue (TELEMETRY_QUEUE) never drops any: all of it
            // reaches the connection's queue.
            for k in 0..4 * TCP_CONN_QUEUE {
                link.send(&batch, false);
                if k % (TELEMETRY_QUEUE / 2) == 0 {
                    tokio::time::sleep(Duration::from_millis(1)).await;
                }
            }
            link.send(b"REPLY", true);
            // Read it all: the reply comes, after whatever telemetry got through.
            let mut seen: Vec<u8> = Vec::new();
            let mut buf = vec![0u8; 1 << 16];
            let read_all = async {
                while !seen.windows(5).any(|w| w == b"REPLY") {
                    match client.read(&mut buf).await {
                        Ok(0) | Err(_) => return false,
                        Ok(n) => seen.extend(buf[..n].iter().filter(|&&b| b != 0)),
                    }
                }
                true
            };
            let got = tokio::time::timeout(Duration::from_secs(20), read_all).await;
            assert_eq!(got, Ok(true), "the connection closed, or no reply");
        });
    }

    #[test]
    fn a_datagram_comes_with_its_source_and_an_admitted_source_is_sent_to() {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap_or_else(|e| panic!("{e}"));
        rt.block_on(async {
            let (tx, inbound) = std::sync::mpsc::sync_channel(64);
            let sink = InboundSink::new(tx, Arc::new(Stats::default()), false);
            let any = "127.0.0.1:0".parse().unwrap_or_else(|e| panic!("{e}"));
            let (at, link) = spawn_udp(any, UdpRole::Server, 0, sink)
                .await
                .unwrap_or_else(|e| panic!("{e}"));
            let client = UdpSocket::bind(any).await.unwrap_or_else(|e| panic!("{e}"));
            let mut frame = Vec::new();
            crate::mavlink::codec::encode(
                &mut frame,
                crate::mavlink::dialect::mavlink_core::MavHeader {
                    system_id: 255,
                    component_id: 190,
                    sequence: 0,
                },
                &crate::mavlink::dialect::MavMessage::HEARTBEAT(Default::default()),
            );
            client
                .send_to(&frame, at)
                .await
                .unwrap_or_else(|e| panic!("{e}"));
            // Its frame is delivered, with where it came from; the link sends to it once the
            // simulation vouches for it (test_hostile_peers.py: and not before).
            let ev = tokio::task::spawn_blocking(move || inbound.recv())
                .await
                .unwrap_or_else(|e| panic!("{e}"))
                .unwrap_or_else(|e| panic!("{e}"));
            let from = client.local_addr().unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(ev.peer, Some(from));
            link.admit(from);
            link.send(b"REPLY", true);
            let mut buf = [0u8; 64];
            let n = tokio::time::timeout(Duration::from_secs(10), client.recv(&mut buf))
                .await
                .unwrap_or_else(|e| panic!("{e}"))
                .unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(&buf[..n], b"REPLY");
        });
        // A full table of peers makes room for a new one by the peer heard from longest ago.
        let t0 = Instant::now();
        let mut peers = HashMap::new();
        let addr = |p: u16| SocketAddr::from(([127, 0, 0, 1], p));
        for p in 0..MAX_PEERS as u16 {
            admit(
                &mut peers,
                addr(1000 + p),
                t0 + Duration::from_millis(u64::from(p)),
            );
        }
        admit(&mut peers, addr(1000), t0 + Duration::from_secs(1));
        admit(&mut peers, addr(9999), t0 + Duration::from_secs(2));
        assert_eq!(peers.len(), MAX_PEERS);
        assert!(peers.contains_key(&addr(1000)) && !peers.contains_key(&addr(1001)));
    }

    #[test]
    fn datagrams_never_cut_a_frame() {
        // Frames of 12 + 100 payload bytes: 12 fit in 1400 bytes.
        let mut bytes = Vec::new();
        for i in 0..30u8 {
            bytes.extend_from_slice(&[0xfd, 100, 0]);
            bytes.extend(std::iter::repeat_n(i, 109));
        }
        let parts: Vec<&[u8]> = datagrams(&bytes).collect();
        assert_eq!(parts.iter().map(|p| p.len()).sum::<usize>(), bytes.len());
        assert!(parts.iter().all(|p| p.len() % 112 == 0 && p.len() <= 1400));
        assert_eq!(parts.len(), 3);
    }
}
