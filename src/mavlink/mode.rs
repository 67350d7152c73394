//! PX4 custom modes on the wire: `custom_mode = (sub_mode << 24) | (main_mode << 16)`, the
//! numbers read from [`crate::vehicle::px4_mode`]'s table.

use crate::vehicle::FlightMode;
use crate::vehicle::px4_mode::{from_main_sub, px4_mode};

pub use crate::vehicle::px4_mode::SELECTABLE;

/// PX4 main and sub mode numbers of `mode`.
pub fn px4_main_sub(mode: FlightMode) -> (u8, u8) {
    let m = px4_mode(mode);
    (m.main_mode, m.sub_mode)
}

/// The HEARTBEAT `custom_mode` word of `mode`.
pub fn px4_custom_mode(mode: FlightMode) -> u32 {
    let (main, sub) = px4_main_sub(mode);
    (u32::from(sub) << 24) | (u32::from(main) << 16)
}

/// The mode with PX4 numbers `main`/`sub`, if this vehicle has it.
pub fn from_px4(main: u8, sub: u8) -> Option<FlightMode> {
    from_main_sub(main, sub)
}

/// The mode encoded in a `custom_mode` word.
pub fn from_custom_mode(custom_mode: u32) -> Option<FlightMode> {
    from_px4((custom_mode >> 16) as u8, (custom_mode >> 24) as u8)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::AutoMode;

    #[test]
    fn custom_modes_match_px4_and_round_trip() {
        assert_eq!(px4_custom_mode(FlightMode::PosCtl), 196_608);
        assert_eq!(
            px4_custom_mode(FlightMode::Auto(AutoMode::Loiter)),
            50_593_792
        );
        assert_eq!(px4_custom_mode(FlightMode::Offboard), 393_216);
        for m in SELECTABLE {
            assert_eq!(from_custom_mode(px4_custom_mode(m)), Some(m));
        }
        assert_eq!(from_px4(9, 0), None);
        assert_eq!(from_px4(4, 9), None);
        assert_eq!(px4_custom_mode(FlightMode::Orbit), (1 << 24) | (3 << 16));
    }
}
