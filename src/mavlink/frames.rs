//! The MAVLink coordinate frames svquad reads positions in, listed once: the global frames,
//! whose x and y are latitude and longitude, each with what its altitude is measured from.

use super::dialect::MavFrame;

/// What an altitude in a global frame is measured from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GlobalAlt {
    /// Above mean sea level (GLOBAL, GLOBAL_INT; COMMAND_LONG too).
    MeanSeaLevel,
    /// Above home (GLOBAL_RELATIVE_ALT, GLOBAL_RELATIVE_ALT_INT).
    Home,
    /// Above the ground under the vehicle (GLOBAL_TERRAIN_ALT, GLOBAL_TERRAIN_ALT_INT).
    Ground,
}

/// Every global frame, with what its altitude is measured from.
pub const GLOBAL_FRAMES: [(MavFrame, GlobalAlt); 6] = [
    (MavFrame::MAV_FRAME_GLOBAL, GlobalAlt::MeanSeaLevel),
    (MavFrame::MAV_FRAME_GLOBAL_INT, GlobalAlt::MeanSeaLevel),
    (MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT, GlobalAlt::Home),
    (MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, GlobalAlt::Home),
    (MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT, GlobalAlt::Ground),
    (
        MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
        GlobalAlt::Ground,
    ),
];

/// What an altitude in `frame` is measured from, if `frame` is a global frame.
pub fn global_alt(frame: MavFrame) -> Option<GlobalAlt> {
    GLOBAL_FRAMES
        .iter()
        .find(|(f, _)| *f == frame)
        .map(|&(_, alt)| alt)
}

/// The same for a frame given by its number (as a mission item carries it).
pub fn global_alt_of_number(frame: u8) -> Option<GlobalAlt> {
    GLOBAL_FRAMES
        .iter()
        .find(|(f, _)| *f as u8 == frame)
        .map(|&(_, alt)| alt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mavlink::dialect::num_traits::FromPrimitive;

    #[test]
    fn the_global_frames_are_the_dialects_and_each_number_names_its_frame() {
        // common.xml: GLOBAL 0, GLOBAL_RELATIVE_ALT 3, GLOBAL_INT 5, GLOBAL_RELATIVE_ALT_INT 6,
        // GLOBAL_TERRAIN_ALT 10, GLOBAL_TERRAIN_ALT_INT 11; every other frame is not global.
        for n in 0..=255u8 {
            let by_enum = MavFrame::from_u8(n).and_then(global_alt);
            assert_eq!(global_alt_of_number(n), by_enum, "frame {n}");
        }
        let names: Vec<_> = GLOBAL_FRAMES
            .iter()
            .map(|(f, _)| format!("{f:?}"))
            .collect();
        assert!(names.iter().all(|n| n.starts_with("MAV_FRAME_GLOBAL")));
        assert_eq!(
            global_alt(MavFrame::MAV_FRAME_LOCAL_NED),
            None,
            "a local frame is not global"
        );
    }
}
