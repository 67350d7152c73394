//! One thread that writes every flight log of the process: a fleet of a thousand logged
//! vehicles needs one writer, not a thousand.
//!
//! Depends on nothing but std. Each file is opened, appended to and closed by messages to the
//! thread; closing waits until the file is complete, so a file once closed can be listed and
//! sent whole.

use std::collections::HashMap;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;

enum Job {
    Open(u64, std::fs::File),
    Write(u64, Vec<u8>),
    Close(u64, mpsc::Sender<std::io::Result<()>>),
}

/// A handle on the writer thread; clones share the thread, which ends with the last handle.
#[derive(Clone)]
pub struct LogWriter {
    tx: mpsc::Sender<Job>,
    next: Arc<AtomicU64>,
}

/// One file being written through a [`LogWriter`].
pub struct LogFile {
    id: u64,
    writer: LogWriter,
}

impl LogWriter {
    /// Starts the writer thread.
    pub fn start() -> std::io::Result<LogWriter> {
        let (tx, rx) = mpsc::channel::<Job>();
        std::thread::Builder::new()
            .name("ulog".into())
            .spawn(move || {
                let mut files: HashMap<u64, (BufWriter<std::fs::File>, std::io::Result<()>)> =
                    HashMap::new();
                for job in rx {
                    match job {
                        Job::Open(id, f) => {
                            files.insert(id, (BufWriter::with_capacity(1 << 16, f), Ok(())));
                        }
                        Job::Write(id, bytes) => {
                            if let Some((w, status)) = files.get_mut(&id)
                                && status.is_ok()
                            {
                                *status = w.write_all(&bytes);
                            }
                        }
                        Job::Close(id, done) => {
                            let result = match files.remove(&id) {
                                Some((mut w, status)) => status.and_then(|()| w.flush()),
                                None => Err(std::io::Error::other("no such log")),
                            };
                            let _ = done.send(result);
                        }
                    }
                }
            })?;
        Ok(LogWriter {
            tx,
            next: Arc::new(AtomicU64::new(0)),
        })
    }

    /// Creates (or truncates) `path` for writing.
    pub fn create(&self, path: &Path) -> std::io::Result<LogFile> {
        let file = std::fs::File::create(path)?;
        // Held until the file is closed: the log service (of this svquad or another sharing
        // the folder) lists and erases no file that is locked, a flight still being written.
        if let Err(e) = file.try_lock() {
            tracing::warn!("flight log {} not locked: {e}", path.display());
        }
        let id = self.next.fetch_add(1, Ordering::Relaxed);
        self.send(Job::Open(id, file))?;
        Ok(LogFile {
            id,
            writer: self.clone(),
        })
    }

    fn send(&self, job: Job) -> std::io::Result<()> {
        self.tx
            .send(job)
            .map_err(|_| std::io::Error::other("the log writer has stopped"))
    }
}

impl LogFile {
    /// Appends `bytes` (written later, in order).
    pub fn write(&self, bytes: Vec<u8>) -> std::io::Result<()> {
        self.writer.send(Job::Write(self.id, bytes))
    }

    /// Waits until everything written is in the file, and closes it; says whether every
    /// write succeeded.
    pub fn close(self) -> std::io::Result<()> {
        let (done, wait) = mpsc::channel();
        self.writer.send(Job::Close(self.id, done))?;
        wait.recv()
            .unwrap_or_else(|_| Err(std::io::Error::other("the log writer has stopped")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_written_through_one_thread_are_complete_once_closed() {
        let dir = tempfile::tempdir().unwrap();
        let w = LogWriter::start().unwrap();
        let a = w.create(&dir.path().join("a")).unwrap();
        let b = w.create(&dir.path().join("b")).unwrap();
        a.write(b"one ".to_vec()).unwrap();
        b.write(b"two".to_vec()).unwrap();
        a.write(b"three".to_vec()).unwrap();
        a.close().unwrap();
        assert_eq!(std::fs::read(dir.path().join("a")).unwrap(), b"one three");
        b.close().unwrap();
        assert_eq!(std::fs::read(dir.path().join("b")).unwrap(), b"two");
    }
}
