//! Replays: a recorded run's `trace.csv`, read into the message the page plays back with its
//! timeline (play, pause, speed, scrub).
//!
//! Depends on the trace's column names ([`crate::scenario::COLUMNS`]) and the default
//! parameters (the airframe the page draws).

use crate::scenario::COLUMNS;
use serde_json::json;
use std::path::{Path, PathBuf};

/// Why a replay cannot be shown.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Neither a trace nor a folder holding one.
    #[error("{0}: not a trace.csv, nor a folder holding one (a scenario's output folder)")]
    NotATrace(PathBuf),
    /// The file cannot be read.
    #[error("{path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a trace.
    #[error("{path}: line {line}: {why}")]
    Bad {
        /// The file.
        path: PathBuf,
        /// The line, from 1.
        line: usize,
        /// What is wrong.
        why: String,
    },
}

/// The trace a path names: the file itself, or `trace.csv` in the folder.
pub fn trace_path(path: &Path) -> Result<PathBuf, ReplayError> {
    let file = if path.is_dir() {
        path.join(crate::scenario::TRACE_FILE)
    } else {
        path.to_path_buf()
    };
    if file.is_file() {
        Ok(file)
    } else {
        Err(ReplayError::NotATrace(path.to_path_buf()))
    }
}

/// The replay message of the trace at `path` (a trace.csv or a folder holding one): its
/// columns by name, each an array over time.
pub fn load(path: &Path) -> Result<String, ReplayError> {
    let file = trace_path(path)?;
    let text = crate::textfile::read(&file).map_err(|source| ReplayError::Read {
        path: file.clone(),
        source,
    })?;
    let bad = |line: usize, why: String| ReplayError::Bad {
        path: file.clone(),
        line,
        why,
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| bad(1, "empty file".into()))?
        .split(',')
        .collect();
    for needed in [
        "t_s",
        "n_m",
        "e_m",
        "d_m",
        "roll_rad",
        "pitch_rad",
        "yaw_rad",
    ] {
        if !header.contains(&needed) {
            return Err(bad(
                1,
                format!(
                    "no column '{needed}': a trace's header starts {}",
                    COLUMNS[..4].join(",")
                ),
            ));
        }
    }
    let mut columns: Vec<Vec<Option<f64>>> = vec![Vec::new(); header.len()];
    for (k, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != header.len() {
            return Err(bad(
                k + 2,
                format!("{} fields, not the header's {}", fields.len(), header.len()),
            ));
        }
        for (c, f) in fields.iter().enumerate() {
            let v = match f.trim() {
                "" | "nan" | "NaN" => None,
                s => Some(s.parse::<f64>().map_err(|_| {
                    bad(
                        k + 2,
                        format!("'{s}' in column {} is not a number", header[c]),
                    )
                })?),
            };
            columns[c].push(v.filter(|x| x.is_finite()));
        }
    }
    if columns[0].is_empty() {
        return Err(bad(2, "no rows".into()));
    }
    let p = crate::params::ParamSet::default();
    let data: serde_json::Map<String, serde_json::Value> = header
        .iter()
        .zip(columns)
        .map(|(name, col)| (name.to_string(), json!(col)))
        .collect();
    let title = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(json!({
        "type": "replay",
        "title": title,
        "arm_length_m": p.arm_length,
        "plate_travel_m": p.plate_travel,
        "data": data,
    })
    .to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trace_is_read_by_column_and_a_bad_one_is_refused_with_its_line() {
        let dir = tempfile::tempdir().unwrap();
        let header = COLUMNS.join(",");
        let row = |t: f64| {
            let mut v = vec![format!("{t}")];
            v.extend((1..COLUMNS.len() - 1).map(|i| format!("{}", i as f64 * 0.5)));
            v.push("0".into());
            v.join(",")
        };
        std::fs::write(
            dir.path().join("trace.csv"),
            format!("{header}\n{}\n{}\n", row(0.0), row(0.01)),
        )
        .unwrap();
        let v: serde_json::Value = serde_json::from_str(&load(dir.path()).unwrap()).unwrap();
        assert_eq!(v["data"]["t_s"], json!([0.0, 0.01]));
        assert_eq!(v["data"]["roll_rad"], json!([3.5, 3.5]));
        std::fs::write(
            dir.path().join("trace.csv"),
            format!("{header}\n{}\n1,2\n", row(0.0)),
        )
        .unwrap();
        let e = load(dir.path()).unwrap_err().to_string();
        assert!(e.ends_with("line 3: 2 fields, not the header's 41"), "{e}");
        let e = load(&dir.path().join("nothing")).unwrap_err().to_string();
        assert!(e.contains("not a trace.csv"), "{e}");
    }
}
