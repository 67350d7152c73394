//! Mission files: QGroundControl's `.plan` (JSON) and the `QGC WPL 110` text format, read into
//! plans of plain mission items — what a ground station would upload, item by item.
//!
//! An item here is the mission protocol's item in plain numbers (command, frame, four
//! parameters, x/y/z, flags), so that loading a file at start and uploading it over MAVLink
//! take the same path into the vehicle. PX4's convention applies: the first item is index 0
//! and there is no home item (a WPL file's home line and a `.plan`'s planned home are not
//! items). The files hold MAVLink's mission items, so they live with the mission service and
//! convert to its wire units (degE7) here; they know nothing of MAVLink messages or of the
//! simulation.

mod plan;
mod wpl;

use std::path::{Path, PathBuf};

/// MAV_CMD_DO_JUMP, whose param1 names another item and is renumbered on load.
pub const CMD_DO_JUMP: u16 = 177;
/// MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION.
pub const CMD_FENCE_POLYGON_INCLUSION: u16 = 5001;
/// MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION.
pub const CMD_FENCE_POLYGON_EXCLUSION: u16 = 5002;
/// MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION.
pub const CMD_FENCE_CIRCLE_INCLUSION: u16 = 5003;
/// MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION.
pub const CMD_FENCE_CIRCLE_EXCLUSION: u16 = 5004;
/// MAV_CMD_NAV_RALLY_POINT.
pub const CMD_RALLY_POINT: u16 = 5100;
/// MAV_FRAME_GLOBAL (absolute altitude).
pub const FRAME_GLOBAL: u8 = 0;
/// MAV_FRAME_GLOBAL_RELATIVE_ALT.
pub const FRAME_GLOBAL_RELATIVE_ALT: u8 = 3;

/// One mission item as the mission protocol carries it (MISSION_ITEM_INT's fields).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanItem {
    /// MAV_CMD number.
    pub command: u16,
    /// MAV_FRAME number.
    pub frame: u8,
    /// param1 … param4 (NaN = unset).
    pub params: [f32; 4],
    /// x: latitude in degE7 for global frames, metres × 1e4 for local frames, else as is.
    pub x: i32,
    /// y: longitude in degE7, metres × 1e4, or as is (like x).
    pub y: i32,
    /// z: altitude in m, or param7.
    pub z: f32,
    /// The `current` flag as given.
    pub current: u8,
    /// The `autocontinue` flag as given.
    pub autocontinue: u8,
}

impl PlanItem {
    /// True when `self` and `other` carry the same bits (NaN equals NaN).
    pub fn same_as(&self, other: &PlanItem) -> bool {
        let bits = |p: &[f32; 4]| p.map(f32::to_bits);
        self.command == other.command
            && self.frame == other.frame
            && bits(&self.params) == bits(&other.params)
            && self.x == other.x
            && self.y == other.y
            && self.z.to_bits() == other.z.to_bits()
            && self.current == other.current
            && self.autocontinue == other.autocontinue
    }
}

/// The three plans a vehicle stores.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanSet {
    /// Mission items.
    pub mission: Vec<PlanItem>,
    /// Geofence items.
    pub fence: Vec<PlanItem>,
    /// Rally points.
    pub rally: Vec<PlanItem>,
    /// Where each mission item was written, when it was read from a `QGC WPL` file (`line 6`),
    /// for errors that only the checks after parsing find; empty otherwise.
    pub mission_sources: Vec<String>,
}

/// Why a mission file's text is not a plan.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ParseError {
    /// Neither a `.plan` JSON document nor `QGC WPL 110` text.
    #[error("not a mission file: expected a QGC .plan (JSON) or a 'QGC WPL 110' header")]
    UnknownFormat,
    /// A bad line of a WPL file.
    #[error("line {line}: {reason}")]
    Line {
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// JSON that does not parse.
    #[error("line {line}, column {column}: {reason}")]
    Json {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        reason: String,
    },
    /// A bad field of a `.plan` document.
    #[error("{field}: {reason}")]
    Field {
        /// Where, as a path (`mission.items[2].params`).
        field: String,
        /// What is wrong.
        reason: String,
    },
}

/// Why a mission file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file could not be read.
    #[error("{path}: {error}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// The file's contents are not a plan.
    #[error("{path}: {error}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// Where and why.
        error: ParseError,
    },
}

/// Reads a mission file, telling the format by its contents.
pub fn load(path: &Path) -> Result<PlanSet, LoadError> {
    let text = crate::textfile::read(path).map_err(|error| LoadError::Read {
        path: path.to_path_buf(),
        error,
    })?;
    parse(&text).map_err(|error| LoadError::Parse {
        path: path.to_path_buf(),
        error,
    })
}

/// Parses a mission file's text: `QGC WPL 110` or a `.plan` JSON document.
pub fn parse(text: &str) -> Result<PlanSet, ParseError> {
    let start = text.trim_start_matches('\u{feff}').trim_start();
    if start.starts_with("QGC WPL") {
        wpl::parse(text)
    } else if start.starts_with('{') {
        plan::parse(text)
    } else {
        Err(ParseError::UnknownFormat)
    }
}

/// True for the frames whose x/y are latitude/longitude.
fn is_global(frame: u8) -> bool {
    matches!(frame, 0 | 3 | 5 | 6 | 10 | 11)
}

/// True for the frames whose x/y are local metres.
fn is_local(frame: u8) -> bool {
    matches!(frame, 1 | 4 | 7 | 8 | 9 | 12 | 20 | 21)
}

/// x or y of an item as MISSION_ITEM_INT carries it: degE7, metres × 1e4, or as is.
fn encode_xy(frame: u8, v: f64) -> Option<i32> {
    let scaled = if is_global(frame) {
        v * crate::mavlink::units::DEG_E7_PER_DEG
    } else if is_local(frame) {
        v * 1e4
    } else {
        v
    };
    let r = scaled.round();
    (r.is_finite() && r >= f64::from(i32::MIN) && r <= f64::from(i32::MAX)).then_some(r as i32)
}

/// x and y of an item, checked: latitude within ±90° and longitude within ±180° for the
/// global frames, and both representable. The error names the field.
fn encode_position(frame: u8, x: f64, y: f64) -> Result<(i32, i32), String> {
    if is_global(frame) {
        if x.is_nan() || x.abs() > 90.0 {
            return Err(format!("latitude {x} is outside ±90°"));
        }
        if y.is_nan() || y.abs() > 180.0 {
            return Err(format!("longitude {y} is outside ±180°"));
        }
    }
    let ex = encode_xy(frame, x).ok_or_else(|| format!("x {x} is out of range"))?;
    let ey = encode_xy(frame, y).ok_or_else(|| format!("y {y} is out of range"))?;
    Ok((ex, ey))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo_file(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("missions")
            .join(name)
    }

    #[test]
    fn every_file_in_missions_loads_with_a_takeoff_first() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("missions");
        let mut seen = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let plans = load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(!plans.mission.is_empty(), "{}", path.display());
            assert_eq!(plans.mission[0].command, 22, "{}", path.display());
            seen += 1;
        }
        assert!(seen >= 4, "only {seen} mission files");
    }

    #[test]
    fn the_same_mission_as_wpl_and_as_plan_gives_the_same_items() {
        let a = load(&repo_file("square.waypoints")).unwrap();
        let b = load(&repo_file("square.plan")).unwrap();
        assert_eq!(a.mission.len(), b.mission.len());
        for (x, y) in a.mission.iter().zip(&b.mission) {
            assert!(
                x.command == y.command && x.x == y.x && x.y == y.y && x.z == y.z,
                "{x:?} vs {y:?}"
            );
        }
    }

    #[test]
    fn text_that_is_neither_format_is_refused() {
        assert_eq!(parse("hello\n"), Err(ParseError::UnknownFormat));
    }

    #[test]
    fn xy_encoding_follows_the_frame() {
        assert_eq!(encode_xy(3, 47.3977419), Some(473_977_419));
        assert_eq!(encode_xy(1, -2.5), Some(-25_000));
        assert_eq!(encode_xy(2, 4.0), Some(4));
        assert_eq!(encode_xy(0, 500.0), None);
        assert_eq!(encode_xy(0, f64::NAN), None);
    }
}
