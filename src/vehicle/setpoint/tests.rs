//! The setpoints of the stick modes, flown on the simulated vehicle.

use crate::vehicle::test_support::*;
use crate::vehicle::{Command, FlightMode};

#[test]
fn altctl_with_ep1_extended_rolls_right_and_drifts_east() {
    let mut ap = airborne_at(10.0);
    ap.command(Command::SetMode(FlightMode::AltCtl));
    ap.command(Command::SetPlates {
        ep1_m: Some(0.15),
        ep2_m: None,
        mode: None,
    });
    run(&mut ap, 3.0);
    let s = ap.state();
    let (roll, _, yaw) = s.euler();
    assert!(roll > 0.1, "roll {roll}");
    assert!(yaw.abs() < 0.01);
    assert!(s.vel_ned.y > 1.0, "east speed {}", s.vel_ned.y);
    assert!((ap.alt_above_home_m() - 10.0).abs() < 0.3);
}
