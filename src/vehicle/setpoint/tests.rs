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
    // The physics, so the truth; the heading held is the estimate's, so the true one is off
    // by the estimate's heading error (the magnetometer's noise): 0.05 rad, not 0.01.
    let s = ap.truth();
    let (roll, _, yaw) = s.euler();
    assert!(roll > 0.1, "roll {roll}");
    assert!(yaw.abs() < 0.05, "yaw {yaw}");
    assert!(s.vel_ned.y > 1.0, "east speed {}", s.vel_ned.y);
    assert!((ap.alt_above_home_m() - 10.0).abs() < 0.3);
}
