//! Telemetry logs: every frame in and out, each after an 8-byte big-endian timestamp in
//! microseconds since the Unix epoch (the `.tlog` format of QGroundControl, MAVProxy and
//! pymavlink's `mavlogdump.py`).
//!
//! The timestamp is the boot time plus simulation time, so a log of a sped-up run reads as the
//! simulated flight. Frames are written by a thread of their own, off the simulation thread.

use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::mpsc;

/// Frames batched per write request.
const BATCH: usize = 256;

/// A running telemetry log.
pub struct Tlog {
    tx: Option<mpsc::Sender<Vec<u8>>>,
    pending: Vec<u8>,
    frames: usize,
    writer: Option<std::thread::JoinHandle<std::io::Result<()>>>,
}

impl Tlog {
    /// Creates (or truncates) `path` and starts the writer.
    pub fn create(path: &Path) -> std::io::Result<Tlog> {
        let file = std::fs::File::create(path)?;
        let (tx, rx) = mpsc::channel::<Vec<u8>>();
        let writer = std::thread::Builder::new()
            .name("tlog".into())
            .spawn(move || {
                let mut w = BufWriter::with_capacity(1 << 16, file);
                for chunk in rx {
                    w.write_all(&chunk)?;
                }
                w.flush()
            })?;
        Ok(Tlog {
            tx: Some(tx),
            pending: Vec::new(),
            frames: 0,
            writer: Some(writer),
        })
    }

    /// Records one frame at `unix_us`.
    pub fn record(&mut self, unix_us: u64, frame: &[u8]) {
        self.pending.extend_from_slice(&unix_us.to_be_bytes());
        self.pending.extend_from_slice(frame);
        self.frames += 1;
        if self.frames >= BATCH {
            self.flush();
        }
    }

    /// Hands what is pending to the writer.
    pub fn flush(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        if let Some(tx) = &self.tx {
            let _ = tx.send(std::mem::take(&mut self.pending));
        }
        self.frames = 0;
    }
}

impl Drop for Tlog {
    fn drop(&mut self) {
        self.flush();
        self.tx = None;
        if let Some(w) = self.writer.take() {
            let _ = w.join();
        }
    }
}
