//! Where the parameters a user sets persist between runs: the state directory.
//!
//! The directory holds `saved.params` — the project's `NAME VALUE` format, with only the values
//! a user set (over MAVLink), which are loaded at start on top of the defaults and `--params` —
//! and a `lock` file held while a vehicle uses the directory. Every change is written
//! atomically: a temporary file in the same directory, flushed to disk, renamed over the old
//! file, then the directory flushed; a crash at any moment leaves the old file or the new one,
//! never a torn one. A file that cannot be read or parsed is reported and left as it is:
//! nothing here overwrites a file it could not read. Knows nothing of MAVLink.

use super::{DEFS, ParamFileError, ParamSet, ParamValue, parse_entries};
use std::fmt::Write as _;
use std::fs::{self, File, OpenOptions, TryLockError};
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// The saved parameters' file name inside the state directory.
pub const STATE_FILE: &str = "saved.params";
/// The temporary file a write goes through.
const TEMP_FILE: &str = "saved.params.tmp";
/// The file locked while a vehicle uses the directory.
const LOCK_FILE: &str = "lock";

/// Where parameter values persist between runs.
pub trait ParamStore: Send {
    /// Durably records that a user set parameter `index` (in [`DEFS`]) to `value`; on error
    /// nothing is recorded.
    fn set(&mut self, index: usize, value: ParamValue) -> Result<(), StoreError>;
    /// Durably records every value of `params` that differs from `base` (a PREFLIGHT_STORAGE
    /// write), keeping what was saved before.
    fn save_all(&mut self, params: &ParamSet, base: &ParamSet) -> Result<(), StoreError>;
    /// Reads the saved values again and returns them applied on top of `base`.
    fn load(&mut self, base: &ParamSet) -> Result<ParamSet, StoreError>;
    /// Durably forgets every saved value.
    fn reset(&mut self) -> Result<(), StoreError>;
}

/// Why the state directory cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// Reading, writing or creating failed.
    #[error("state directory: {path}: {error}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// Why.
        error: io::Error,
    },
    /// The saved file does not parse; it is left untouched.
    #[error(
        "saved parameters {path} are unreadable: {error}; the file was left as it is: fix or \
         remove it, or start with --wipe to discard it"
    )]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// The line and what is wrong.
        error: ParamFileError,
    },
    /// Another process uses the directory.
    #[error(
        "state directory {path} is in use by another svquad; give each vehicle its own \
         --state-dir (or --instance)"
    )]
    Locked {
        /// The directory.
        path: PathBuf,
    },
    /// No default directory could be worked out.
    #[error("no default state directory: neither XDG_STATE_HOME nor HOME is set; pass --state-dir")]
    NoDefault,
    /// A simulated failure (tests).
    #[error("storage failure: {0}")]
    Failed(String),
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> StoreError + '_ {
    move |error| StoreError::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// The default state directory of instance `instance`: `$XDG_STATE_HOME/svquad/instance-N`,
/// else `$HOME/.local/state/svquad/instance-N`.
pub fn default_state_dir(instance: usize) -> Result<PathBuf, StoreError> {
    let nonempty = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty());
    let base = match (nonempty("XDG_STATE_HOME"), nonempty("HOME")) {
        (Some(x), _) => PathBuf::from(x),
        (None, Some(h)) => PathBuf::from(h).join(".local").join("state"),
        (None, None) => return Err(StoreError::NoDefault),
    };
    Ok(base.join("svquad").join(format!("instance-{instance}")))
}

/// The saved values, one slot per parameter in [`DEFS`] order.
type Saved = Vec<Option<ParamValue>>;

fn overlay(saved: &Saved, base: &ParamSet) -> ParamSet {
    let mut p = base.clone();
    for (i, v) in saved.iter().enumerate() {
        if let Some(v) = v {
            // Saved values were checked against the declaration when read or set.
            let _ = p.set(i, *v);
        }
    }
    p
}

fn with_changes(saved: &Saved, params: &ParamSet, base: &ParamSet) -> Saved {
    let mut next = saved.clone();
    for (i, slot) in next.iter_mut().enumerate() {
        if let (Some(v), Some(b)) = (params.get(i), base.get(i))
            && v != b
        {
            *slot = Some(v);
        }
    }
    next
}

fn render(saved: &Saved) -> String {
    let mut s = String::from(
        "# svquad saved parameters: the values set over MAVLink, loaded at start on top of the\n\
         # defaults and --params. Written by svquad (atomically); start with --wipe to forget them.\n",
    );
    for (d, v) in DEFS.iter().zip(saved) {
        if let Some(v) = v {
            let _ = writeln!(s, "{} {}", d.name, v);
        }
    }
    s
}

/// A vehicle's state directory, locked for as long as this value lives.
#[derive(Debug)]
pub struct StateDir {
    dir: PathBuf,
    saved: Saved,
    // Held for the lock; released by the OS when the process ends, however it ends.
    _lock: File,
}

impl StateDir {
    /// Opens (creating it if needed) and locks `dir`, then reads the saved values. With `wipe`
    /// the saved values are deleted first. A saved file that does not parse is an error and
    /// is left untouched.
    pub fn open(dir: &Path, wipe: bool) -> Result<StateDir, StoreError> {
        fs::create_dir_all(dir).map_err(io_err(dir))?;
        let lock_path = dir.join(LOCK_FILE);
        let lock = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(io_err(&lock_path))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(StoreError::Locked {
                    path: dir.to_path_buf(),
                });
            }
            Err(TryLockError::Error(e)) => return Err(io_err(&lock_path)(e)),
        }
        let file = dir.join(STATE_FILE);
        if wipe {
            match fs::remove_file(&file) {
                Ok(()) => sync_dir(dir),
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => return Err(io_err(&file)(e)),
            }
        }
        // A write cut short leaves only its temporary file behind, never the saved one.
        let temp = dir.join(TEMP_FILE);
        match fs::remove_file(&temp) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => return Err(io_err(&temp)(e)),
        }
        let saved = read(&file)?;
        Ok(StateDir {
            dir: dir.to_path_buf(),
            saved,
            _lock: lock,
        })
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The saved parameters' file.
    pub fn file(&self) -> PathBuf {
        self.dir.join(STATE_FILE)
    }

    /// The saved values applied on top of `base`.
    pub fn overlay(&self, base: &ParamSet) -> ParamSet {
        overlay(&self.saved, base)
    }

    /// Names and values of what is saved, in declaration order.
    pub fn saved(&self) -> Vec<(&'static str, ParamValue)> {
        DEFS.iter()
            .zip(&self.saved)
            .filter_map(|(d, v)| v.map(|v| (d.name, v)))
            .collect()
    }

    /// Writes `saved` atomically, then makes it the saved state.
    fn commit(&mut self, saved: Saved) -> Result<(), StoreError> {
        let temp = self.dir.join(TEMP_FILE);
        let file = self.file();
        let write = || -> io::Result<()> {
            let mut f = File::create(&temp)?;
            f.write_all(render(&saved).as_bytes())?;
            f.sync_all()
        };
        write().map_err(io_err(&temp))?;
        fs::rename(&temp, &file).map_err(io_err(&file))?;
        sync_dir(&self.dir);
        self.saved = saved;
        Ok(())
    }
}

/// Flushes a directory entry change (a rename) to disk. Some filesystems cannot; the rename
/// itself is still atomic there, so failure is not an error.
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// The saved values in `file` (none if it does not exist).
fn read(file: &Path) -> Result<Saved, StoreError> {
    let text = match fs::read(file) {
        Ok(bytes) => String::from_utf8(bytes).map_err(|_| StoreError::Corrupt {
            path: file.to_path_buf(),
            error: ParamFileError {
                line: 0,
                reason: "not UTF-8 text".into(),
            },
        })?,
        Err(e) if e.kind() == io::ErrorKind::NotFound => String::new(),
        Err(e) => return Err(io_err(file)(e)),
    };
    let entries = parse_entries(&text).map_err(|error| StoreError::Corrupt {
        path: file.to_path_buf(),
        error,
    })?;
    let mut saved = vec![None; DEFS.len()];
    for (i, v) in entries {
        saved[i] = Some(v);
    }
    Ok(saved)
}

impl ParamStore for StateDir {
    fn set(&mut self, index: usize, value: ParamValue) -> Result<(), StoreError> {
        let mut next = self.saved.clone();
        if let Some(slot) = next.get_mut(index) {
            *slot = Some(value);
        }
        self.commit(next)
    }

    fn save_all(&mut self, params: &ParamSet, base: &ParamSet) -> Result<(), StoreError> {
        let next = with_changes(&self.saved, params, base);
        self.commit(next)
    }

    fn load(&mut self, base: &ParamSet) -> Result<ParamSet, StoreError> {
        self.saved = read(&self.file())?;
        Ok(overlay(&self.saved, base))
    }

    fn reset(&mut self) -> Result<(), StoreError> {
        self.commit(vec![None; DEFS.len()])
    }
}

#[derive(Debug, Default)]
struct MemoryInner {
    saved: Option<Saved>,
    failing: bool,
    writes: usize,
}

/// A store in memory (for tests and runs without persistence). Clones share their contents,
/// so a test can look at what a node saved.
#[derive(Clone, Debug, Default)]
pub struct MemoryStore {
    inner: Arc<Mutex<MemoryInner>>,
}

impl MemoryStore {
    fn with<T>(&self, f: impl FnOnce(&mut MemoryInner) -> T) -> T {
        let mut guard = match self.inner.lock() {
            Ok(g) => g,
            Err(poisoned) => poisoned.into_inner(),
        };
        let inner = &mut *guard;
        if inner.saved.is_none() {
            inner.saved = Some(vec![None; DEFS.len()]);
        }
        f(inner)
    }

    /// Makes every later write fail (or succeed again).
    pub fn set_failing(&self, failing: bool) {
        self.with(|i| i.failing = failing);
    }

    /// Names and values of what is saved.
    pub fn saved(&self) -> Vec<(&'static str, ParamValue)> {
        self.with(|i| {
            DEFS.iter()
                .zip(i.saved.iter().flatten())
                .filter_map(|(d, v)| v.map(|v| (d.name, v)))
                .collect()
        })
    }

    /// How many writes succeeded.
    pub fn writes(&self) -> usize {
        self.with(|i| i.writes)
    }

    fn commit(&self, f: impl FnOnce(&mut Saved)) -> Result<(), StoreError> {
        self.with(|i| {
            if i.failing {
                return Err(StoreError::Failed("the disk is full".into()));
            }
            if let Some(saved) = i.saved.as_mut() {
                f(saved);
            }
            i.writes += 1;
            Ok(())
        })
    }
}

impl ParamStore for MemoryStore {
    fn set(&mut self, index: usize, value: ParamValue) -> Result<(), StoreError> {
        self.commit(|s| {
            if let Some(slot) = s.get_mut(index) {
                *slot = Some(value);
            }
        })
    }

    fn save_all(&mut self, params: &ParamSet, base: &ParamSet) -> Result<(), StoreError> {
        self.commit(|s| *s = with_changes(s, params, base))
    }

    fn load(&mut self, base: &ParamSet) -> Result<ParamSet, StoreError> {
        self.with(|i| match i.saved.as_ref() {
            Some(s) => Ok(overlay(s, base)),
            None => Ok(base.clone()),
        })
    }

    fn reset(&mut self) -> Result<(), StoreError> {
        self.commit(|s| s.iter_mut().for_each(|v| *v = None))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::index_of;

    fn idx(name: &str) -> usize {
        index_of(name).unwrap()
    }

    #[test]
    fn a_set_value_survives_reopening_the_directory() {
        let tmp = tempfile::tempdir().unwrap();
        let base = ParamSet::default();
        {
            let mut s = StateDir::open(tmp.path(), false).unwrap();
            s.set(idx("SV_ALT_P"), ParamValue::Real(8.25)).unwrap();
            s.set(idx("NAV_DLL_ACT"), ParamValue::Int(2)).unwrap();
        }
        let s = StateDir::open(tmp.path(), false).unwrap();
        let p = s.overlay(&base);
        assert_eq!(p.alt_p, 8.25);
        assert_eq!(p.dll_act, 2);
        assert_eq!(
            s.saved(),
            vec![
                ("SV_ALT_P", ParamValue::Real(8.25)),
                ("NAV_DLL_ACT", ParamValue::Int(2))
            ]
        );
    }

    #[test]
    fn saved_values_go_on_top_of_the_base_and_only_user_sets_are_saved() {
        let tmp = tempfile::tempdir().unwrap();
        let base = ParamSet {
            alt_p: 12.0, // from --params
            ..ParamSet::default()
        };
        let mut s = StateDir::open(tmp.path(), false).unwrap();
        s.set(idx("SV_ROLL_P"), ParamValue::Real(6.0)).unwrap();
        let text = fs::read_to_string(s.file()).unwrap();
        assert!(text.contains("SV_ROLL_P 6\n"), "{text}");
        assert!(!text.contains("SV_ALT_P"), "{text}");
        let p = s.load(&base).unwrap();
        assert_eq!((p.alt_p, p.roll_p), (12.0, 6.0));
    }

    #[test]
    fn a_second_user_of_the_directory_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let _first = StateDir::open(tmp.path(), false).unwrap();
        assert!(matches!(
            StateDir::open(tmp.path(), false),
            Err(StoreError::Locked { .. })
        ));
    }

    #[test]
    fn a_corrupt_file_is_reported_with_its_line_and_left_untouched() {
        let tmp = tempfile::tempdir().unwrap();
        let file = tmp.path().join(STATE_FILE);
        let garbage = "SV_ALT_P 8\nNOT_A_PARAM 1\n";
        fs::write(&file, garbage).unwrap();
        let e = StateDir::open(tmp.path(), false).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("line 2") && text.contains("NOT_A_PARAM"),
            "{text}"
        );
        assert!(text.contains("--wipe"), "{text}");
        assert_eq!(fs::read_to_string(&file).unwrap(), garbage);
        fs::write(&file, [0xff, 0xfe, 0x00]).unwrap();
        assert!(matches!(
            StateDir::open(tmp.path(), false),
            Err(StoreError::Corrupt { .. })
        ));
    }

    #[test]
    fn wipe_discards_the_saved_values() {
        let tmp = tempfile::tempdir().unwrap();
        fs::write(tmp.path().join(STATE_FILE), "garbage\n").unwrap();
        let s = StateDir::open(tmp.path(), true).unwrap();
        assert!(s.saved().is_empty());
        assert!(!s.file().exists());
    }

    #[test]
    fn reset_and_save_all_write_what_they_say() {
        let tmp = tempfile::tempdir().unwrap();
        let base = ParamSet::default();
        let mut s = StateDir::open(tmp.path(), false).unwrap();
        s.set(idx("SV_ALT_P"), ParamValue::Real(9.0)).unwrap();
        s.reset().unwrap();
        assert!(s.load(&base).unwrap() == base);
        let p = ParamSet {
            yaw_p: 3.0,
            ..base.clone()
        };
        s.save_all(&p, &base).unwrap();
        let again = StateDir::open(tmp.path(), false);
        // Still locked by `s`: the saved file is what matters.
        assert!(again.is_err());
        drop(s);
        let s = StateDir::open(tmp.path(), false).unwrap();
        assert_eq!(s.saved(), vec![("SV_YAW_P", ParamValue::Real(3.0))]);
    }

    #[test]
    fn an_f32_wire_value_round_trips_exactly_through_the_file() {
        let tmp = tempfile::tempdir().unwrap();
        let v = f64::from(0.1f32);
        {
            let mut s = StateDir::open(tmp.path(), false).unwrap();
            s.set(idx("SV_ALT_I"), ParamValue::Real(v)).unwrap();
        }
        let s = StateDir::open(tmp.path(), false).unwrap();
        assert_eq!(s.overlay(&ParamSet::default()).alt_i, v);
    }

    #[test]
    fn a_leftover_temporary_file_is_ignored_and_removed() {
        let tmp = tempfile::tempdir().unwrap();
        fs::write(tmp.path().join(STATE_FILE), "SV_ALT_P 7\n").unwrap();
        fs::write(tmp.path().join(TEMP_FILE), "SV_ALT_P 7\nSV_RO").unwrap();
        let s = StateDir::open(tmp.path(), false).unwrap();
        assert_eq!(s.overlay(&ParamSet::default()).alt_p, 7.0);
        assert!(!tmp.path().join(TEMP_FILE).exists());
    }

    #[test]
    fn the_default_directory_follows_xdg_and_the_instance() {
        // Only checks the shape; the environment is the process's own.
        if let Ok(d) = default_state_dir(3) {
            assert!(d.ends_with("svquad/instance-3"), "{}", d.display());
        }
    }

    #[test]
    fn a_failing_memory_store_records_nothing() {
        let mut m = MemoryStore::default();
        m.set_failing(true);
        assert!(m.set(idx("SV_ALT_P"), ParamValue::Real(1.0)).is_err());
        assert!(m.saved().is_empty());
        m.set_failing(false);
        m.set(idx("SV_ALT_P"), ParamValue::Real(1.0)).unwrap();
        assert_eq!(m.saved(), vec![("SV_ALT_P", ParamValue::Real(1.0))]);
        assert_eq!(m.writes(), 1);
    }
}
