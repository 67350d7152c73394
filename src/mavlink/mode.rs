//! PX4 custom modes: `custom_mode = (sub_mode << 24) | (main_mode << 16)`.

use crate::vehicle::{AutoMode, FlightMode};

/// PX4 main and sub mode numbers of `mode`.
pub fn px4_main_sub(mode: FlightMode) -> (u8, u8) {
    match mode {
        FlightMode::Manual => (1, 0),
        FlightMode::AltCtl => (2, 0),
        FlightMode::PosCtl => (3, 0),
        FlightMode::Orbit => (3, 1),
        FlightMode::Acro => (5, 0),
        FlightMode::Offboard => (6, 0),
        FlightMode::Stabilized => (7, 0),
        FlightMode::Auto(a) => (
            4,
            match a {
                AutoMode::Ready => 1,
                AutoMode::Takeoff => 2,
                AutoMode::Loiter => 3,
                AutoMode::Mission => 4,
                AutoMode::Rtl => 5,
                AutoMode::Land => 6,
            },
        ),
    }
}

/// The HEARTBEAT `custom_mode` word of `mode`.
pub fn px4_custom_mode(mode: FlightMode) -> u32 {
    let (main, sub) = px4_main_sub(mode);
    (u32::from(sub) << 24) | (u32::from(main) << 16)
}

/// The mode with PX4 numbers `main`/`sub`, if this vehicle has it.
pub fn from_px4(main: u8, sub: u8) -> Option<FlightMode> {
    Some(match main {
        1 => FlightMode::Manual,
        2 => FlightMode::AltCtl,
        3 => match sub {
            0 => FlightMode::PosCtl,
            1 => FlightMode::Orbit,
            _ => return None,
        },
        5 => FlightMode::Acro,
        6 => FlightMode::Offboard,
        7 => FlightMode::Stabilized,
        4 => FlightMode::Auto(match sub {
            1 => AutoMode::Ready,
            2 => AutoMode::Takeoff,
            3 => AutoMode::Loiter,
            4 => AutoMode::Mission,
            5 => AutoMode::Rtl,
            6 => AutoMode::Land,
            _ => return None,
        }),
        _ => return None,
    })
}

/// The mode encoded in a `custom_mode` word.
pub fn from_custom_mode(custom_mode: u32) -> Option<FlightMode> {
    from_px4((custom_mode >> 16) as u8, (custom_mode >> 24) as u8)
}

/// Every mode a user can select, in the order AVAILABLE_MODES lists them.
pub const SELECTABLE: [FlightMode; 12] = [
    FlightMode::Manual,
    FlightMode::Stabilized,
    FlightMode::Acro,
    FlightMode::AltCtl,
    FlightMode::PosCtl,
    FlightMode::Orbit,
    FlightMode::Offboard,
    FlightMode::Auto(AutoMode::Takeoff),
    FlightMode::Auto(AutoMode::Loiter),
    FlightMode::Auto(AutoMode::Mission),
    FlightMode::Auto(AutoMode::Rtl),
    FlightMode::Auto(AutoMode::Land),
];

#[cfg(test)]
mod tests {
    use super::*;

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
