//! PX4's identity of each flight mode: its main and sub mode numbers (the HEARTBEAT's
//! `custom_mode`), its `vehicle_status.nav_state`, its name and what kind of mode PX4 says it
//! is. One table, read by the MAVLink layer, the log writer and the commander.
//!
//! Domain data about PX4, not MAVLink wire types: may depend on [`super::types`] only.

use super::types::{AutoMode, FlightMode};

/// What kind of mode PX4 reports a mode as (`get_mavlink_navigation_mode` for a multicopter):
/// the HEARTBEAT's base-mode flags, as domain facts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ModeKind {
    /// Stick input is flown.
    pub manual_input: bool,
    /// The attitude is stabilised.
    pub stabilized: bool,
    /// Positions are held or flown to.
    pub guided: bool,
    /// The autopilot flies on its own.
    pub auto: bool,
}

/// The automatic modes and OFFBOARD: auto, guided and stabilised.
const AUTO: ModeKind = ModeKind {
    manual_input: false,
    stabilized: true,
    guided: true,
    auto: true,
};
/// POSCTL and its sub-modes: manual input, stabilised and guided.
const POSITION: ModeKind = ModeKind {
    manual_input: true,
    stabilized: true,
    guided: true,
    auto: false,
};
/// MANUAL (a multicopter's is levelled), STABILIZED and ALTCTL: manual input, stabilised.
const STABILIZED: ModeKind = ModeKind {
    manual_input: true,
    stabilized: true,
    guided: false,
    auto: false,
};
/// ACRO: manual input alone.
const RATES: ModeKind = ModeKind {
    manual_input: true,
    stabilized: false,
    guided: false,
    auto: false,
};

/// One mode as PX4 knows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Px4Mode {
    /// The mode.
    pub mode: FlightMode,
    /// PX4 main mode (`PX4_CUSTOM_MAIN_MODE_*`).
    pub main_mode: u8,
    /// PX4 sub mode (`PX4_CUSTOM_SUB_MODE_*`; 0 for the main modes without sub modes).
    pub sub_mode: u8,
    /// `vehicle_status.nav_state` (`NAVIGATION_STATE_*`).
    pub nav_state: u8,
    /// The name PX4's shell and QGroundControl give it.
    pub name: &'static str,
    /// What kind of mode it is.
    pub kind: ModeKind,
}

const fn px4(
    mode: FlightMode,
    (main_mode, sub_mode): (u8, u8),
    nav_state: u8,
    name: &'static str,
    kind: ModeKind,
) -> Px4Mode {
    Px4Mode {
        mode,
        main_mode,
        sub_mode,
        nav_state,
        name,
        kind,
    }
}

/// How many modes a user can select: the first entries of [`PX4_MODES`].
const SELECTABLE_COUNT: usize = 12;

/// Every mode of the vehicle. The selectable ones come first, in the order AVAILABLE_MODES
/// lists them; AUTO.READY, which PX4 reports before the first mode change but nobody can
/// select, is last.
pub const PX4_MODES: [Px4Mode; SELECTABLE_COUNT + 1] = [
    px4(FlightMode::Manual, (1, 0), 0, "MANUAL", STABILIZED),
    px4(FlightMode::Stabilized, (7, 0), 15, "STABILIZED", STABILIZED),
    px4(FlightMode::Acro, (5, 0), 10, "ACRO", RATES),
    px4(FlightMode::AltCtl, (2, 0), 1, "ALTCTL", STABILIZED),
    px4(FlightMode::PosCtl, (3, 0), 2, "POSCTL", POSITION),
    px4(FlightMode::Orbit, (3, 1), 21, "ORBIT", POSITION),
    px4(FlightMode::Offboard, (6, 0), 14, "OFFBOARD", AUTO),
    auto(AutoMode::Takeoff, 2, 17, "AUTO.TAKEOFF"),
    auto(AutoMode::Loiter, 3, 4, "AUTO.LOITER"),
    auto(AutoMode::Mission, 4, 3, "AUTO.MISSION"),
    auto(AutoMode::Rtl, 5, 5, "AUTO.RTL"),
    auto(AutoMode::Land, 6, 18, "AUTO.LAND"),
    // nav_state AUTO_LOITER: PX4 has no nav_state of its own for READY.
    auto(AutoMode::Ready, 1, 4, "AUTO.READY"),
];

/// An automatic mode: PX4 main mode AUTO (4) with sub mode `sub`.
const fn auto(a: AutoMode, sub: u8, nav_state: u8, name: &'static str) -> Px4Mode {
    px4(FlightMode::Auto(a), (4, sub), nav_state, name, AUTO)
}

/// Every mode a user can select, in the order AVAILABLE_MODES lists them.
pub const SELECTABLE: [FlightMode; SELECTABLE_COUNT] = {
    let mut modes = [FlightMode::Manual; SELECTABLE_COUNT];
    let mut i = 0;
    while i < SELECTABLE_COUNT {
        modes[i] = PX4_MODES[i].mode;
        i += 1;
    }
    modes
};

/// PX4's identity of `mode`.
pub fn px4_mode(mode: FlightMode) -> &'static Px4Mode {
    // Every FlightMode has an entry (a test checks it); the fallback is never taken.
    PX4_MODES
        .iter()
        .find(|m| m.mode == mode)
        .unwrap_or(&PX4_MODES[0])
}

/// The mode with PX4 main mode `main` and sub mode `sub`, if this vehicle has it. PX4 reads
/// the sub mode only for the main modes that have sub modes (POSCTL and AUTO).
pub fn from_main_sub(main: u8, sub: u8) -> Option<FlightMode> {
    let has_sub_modes = PX4_MODES
        .iter()
        .any(|m| m.main_mode == main && m.sub_mode != 0);
    PX4_MODES
        .iter()
        .find(|m| m.main_mode == main && (m.sub_mode == sub || !has_sub_modes))
        .map(|m| m.mode)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every mode there is, written out independently of the table.
    const ALL: [FlightMode; 13] = [
        FlightMode::Manual,
        FlightMode::AltCtl,
        FlightMode::PosCtl,
        FlightMode::Orbit,
        FlightMode::Acro,
        FlightMode::Offboard,
        FlightMode::Stabilized,
        FlightMode::Auto(AutoMode::Ready),
        FlightMode::Auto(AutoMode::Takeoff),
        FlightMode::Auto(AutoMode::Loiter),
        FlightMode::Auto(AutoMode::Mission),
        FlightMode::Auto(AutoMode::Rtl),
        FlightMode::Auto(AutoMode::Land),
    ];

    #[test]
    fn every_mode_has_exactly_one_entry_and_its_own_numbers() {
        for mode in ALL {
            let entries: Vec<_> = PX4_MODES.iter().filter(|m| m.mode == mode).collect();
            assert_eq!(entries.len(), 1, "{mode:?}");
            assert_eq!(px4_mode(mode).mode, mode);
        }
        for (i, a) in PX4_MODES.iter().enumerate() {
            for b in &PX4_MODES[i + 1..] {
                assert_ne!((a.main_mode, a.sub_mode), (b.main_mode, b.sub_mode));
                assert_ne!(a.name, b.name);
            }
        }
    }

    #[test]
    fn the_names_are_the_modes_own() {
        for m in &PX4_MODES {
            assert_eq!(m.name, m.mode.name());
        }
    }

    #[test]
    fn main_and_sub_modes_read_back_and_unknown_ones_do_not() {
        for m in &PX4_MODES {
            assert_eq!(from_main_sub(m.main_mode, m.sub_mode), Some(m.mode));
        }
        assert_eq!(from_main_sub(9, 0), None);
        assert_eq!(from_main_sub(4, 9), None);
        assert_eq!(from_main_sub(4, 0), None);
        assert_eq!(from_main_sub(3, 2), None);
        // A main mode without sub modes ignores the sub mode, as PX4 does.
        assert_eq!(from_main_sub(1, 5), Some(FlightMode::Manual));
    }

    #[test]
    fn ready_is_the_one_mode_nobody_selects() {
        assert!(!SELECTABLE.contains(&FlightMode::Auto(AutoMode::Ready)));
        assert_eq!(SELECTABLE.len() + 1, ALL.len());
        // PX4's NAVIGATION_STATE numbers for a few modes.
        assert_eq!(px4_mode(FlightMode::Offboard).nav_state, 14);
        assert_eq!(px4_mode(FlightMode::Auto(AutoMode::Land)).nav_state, 18);
        assert_eq!(px4_mode(FlightMode::Orbit).nav_state, 21);
    }
}
