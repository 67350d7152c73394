//! The MAVLink log protocol over the flight logs (QGroundControl's Log Download, MAVSDK's
//! LogFiles): LOG_REQUEST_LIST → LOG_ENTRY, LOG_REQUEST_DATA → LOG_DATA (90-byte chunks),
//! LOG_ERASE, LOG_REQUEST_END.
//!
//! Owns the flight recorder ([`crate::ulog::FlightRecorder`]) whose files it serves. Logs are
//! numbered from 0 in the order of their names (their date and time), as PX4 numbers them.
//! A log is only what svquad wrote there: a regular file (no symlink, in a day folder that is
//! no symlink either) that begins as svquad's ULog files do, and that no process is writing
//! (the writer holds a lock on the file it writes). LOG_ERASE deletes exactly the logs listed,
//! never a file of someone else's, one reached through a link, or another svquad's flight in
//! progress.
//! Reads the files when asked; a download goes out a few chunks per step so that a large log
//! does not crowd the link.

use super::dialect::{
    LOG_DATA_DATA, LOG_ENTRY_DATA, LOG_REQUEST_DATA_DATA, LOG_REQUEST_LIST_DATA, MavMessage,
};
use super::outbox::{Dest, Outbox};
use crate::ulog::FlightRecorder;
use std::io::Read as _;
use std::path::{Path, PathBuf};

/// The start of every ULog file.
const ULOG_MAGIC: &[u8] = b"ULog\x01\x12\x35";
/// The information message svquad's flight recorder writes in each log's header
/// (`sys_os_name` = `svquad`, crate::ulog), as its bytes: key then value.
const SVQUAD_MARK: &[u8] = b"char[6] sys_os_namesvquad";
/// The head of a file looked at for the mark: the header's formats come before it.
const HEAD_BYTES: u64 = 64 * 1024;

/// LOG_DATA's payload, bytes.
const CHUNK: usize = 90;
/// LOG_DATA messages sent per step while a download runs.
const CHUNKS_PER_STEP: usize = 8;

/// A download in progress: which log, from where, how much is left.
#[derive(Debug)]
struct Transfer {
    link: usize,
    id: u16,
    bytes: Vec<u8>,
    ofs: usize,
    end: usize,
}

/// The log service of one vehicle.
pub struct Service {
    /// The recorder writing the logs.
    pub recorder: FlightRecorder,
    transfer: Option<Transfer>,
}

impl Service {
    /// The service over `recorder`'s directory.
    pub fn new(recorder: FlightRecorder) -> Service {
        Service {
            recorder,
            transfer: None,
        }
    }

    /// The complete logs, in order: every `.ulg` svquad wrote in a day folder of the
    /// directory ([`is_complete_svquad_log`]) but the one being written.
    fn logs(&self) -> Vec<PathBuf> {
        let mut found = Vec::new();
        let Ok(days) = std::fs::read_dir(self.recorder.dir()) else {
            return found;
        };
        for day in days.flatten() {
            // A link to a folder elsewhere is not followed (DirEntry's type is the link's).
            if !day.file_type().is_ok_and(|t| t.is_dir()) {
                continue;
            }
            let Ok(files) = std::fs::read_dir(day.path()) else {
                continue;
            };
            for f in files.flatten() {
                let path = f.path();
                if path.extension().is_some_and(|e| e == "ulg")
                    && Some(path.as_path()) != self.recorder.current()
                    && f.file_type().is_ok_and(|t| t.is_file())
                    && is_complete_svquad_log(&path)
                {
                    found.push(path);
                }
            }
        }
        found.sort();
        found
    }

    /// LOG_REQUEST_LIST: one LOG_ENTRY per log from `start` to `end` (0xFFFF: the last); with
    /// no log, one entry saying there are none.
    pub fn list(&mut self, r: &LOG_REQUEST_LIST_DATA, link: usize, out: &mut Outbox) {
        let logs = self.logs();
        let n = logs.len().min(usize::from(u16::MAX)) as u16;
        if n == 0 {
            out.reply(Dest::Link(link), entry(0, 0, 0, 0));
            return;
        }
        let last = n - 1;
        let end = r.end.min(last);
        for id in r.start..=end {
            let meta = std::fs::metadata(&logs[usize::from(id)]);
            let size = meta
                .as_ref()
                .map_or(0, |m| m.len().min(u64::from(u32::MAX)) as u32);
            let time_utc = meta
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_secs() as u32);
            out.reply(Dest::Link(link), entry(id, n, size, time_utc));
        }
    }

    /// LOG_REQUEST_DATA: starts sending `count` bytes of log `id` from `ofs` (the file is
    /// read now); a request past the end answers one empty chunk at the end, as PX4 does.
    pub fn request_data(&mut self, r: &LOG_REQUEST_DATA_DATA, link: usize, out: &mut Outbox) {
        let logs = self.logs();
        let Some(bytes) = logs
            .get(usize::from(r.id))
            .and_then(|p| std::fs::read(p).ok())
        else {
            self.transfer = None;
            return;
        };
        let ofs = (r.ofs as usize).min(bytes.len());
        let end = ofs.saturating_add(r.count as usize).min(bytes.len());
        self.transfer = Some(Transfer {
            link,
            id: r.id,
            bytes,
            ofs,
            end,
        });
        self.poll(out);
    }

    /// LOG_REQUEST_END: the download stops.
    pub fn end(&mut self) {
        self.transfer = None;
    }

    /// LOG_ERASE: every log listed is deleted (and nothing else).
    pub fn erase(&mut self) {
        self.transfer = None;
        for path in self.logs() {
            if let Err(e) = std::fs::remove_file(&path) {
                tracing::warn!("log {} not erased: {e}", path.display());
            }
        }
    }

    /// Sends the next chunks of a running download.
    pub fn poll(&mut self, out: &mut Outbox) {
        let Some(t) = self.transfer.as_mut() else {
            return;
        };
        for _ in 0..CHUNKS_PER_STEP {
            let n = (t.end - t.ofs).min(CHUNK);
            let mut data = [0u8; CHUNK];
            data[..n].copy_from_slice(&t.bytes[t.ofs..t.ofs + n]);
            out.reply(
                Dest::Link(t.link),
                MavMessage::LOG_DATA(LOG_DATA_DATA {
                    ofs: t.ofs as u32,
                    id: t.id,
                    count: n as u8,
                    data,
                }),
            );
            t.ofs += n;
            if t.ofs >= t.end {
                self.transfer = None;
                return;
            }
        }
    }
}

/// True when `path` is a regular file (not a link) that begins as svquad's logs do and that
/// no process holds locked for writing.
fn is_complete_svquad_log(path: &Path) -> bool {
    let Ok(meta) = std::fs::symlink_metadata(path) else {
        return false;
    };
    if !meta.file_type().is_file() {
        return false;
    }
    let Ok(file) = std::fs::File::open(path) else {
        return false;
    };
    // The writer's lock is exclusive: a shared one is refused while a flight is written.
    if file.try_lock_shared().is_err() {
        return false;
    }
    let mut head = Vec::new();
    let read = (&file).take(HEAD_BYTES).read_to_end(&mut head);
    let _ = file.unlock();
    read.is_ok()
        && head.starts_with(ULOG_MAGIC)
        && head.windows(SVQUAD_MARK.len()).any(|w| w == SVQUAD_MARK)
}

fn entry(id: u16, num_logs: u16, size: u32, time_utc: u32) -> MavMessage {
    MavMessage::LOG_ENTRY(LOG_ENTRY_DATA {
        time_utc,
        size,
        id,
        num_logs,
        last_log_num: num_logs.saturating_sub(1),
    })
}
