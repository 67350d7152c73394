//! The plates as the autopilot commands them, flown on the simulated vehicle: the checks on
//! a setpoint, and a stuck plate.

use crate::control::PlateMode;
use crate::vehicle::test_support::*;
use crate::vehicle::{Command, FailureKind, FailureUnit, Outcome, TargetPoint};
use nalgebra::Vector3;

#[test]
fn plates_follow_commands_and_reject_bad_values() {
    let mut ap = autopilot();
    assert_eq!(
        ap.command(Command::SetPlates {
            ep1_m: Some(0.1),
            ep2_m: None,
            mode: None
        }),
        Outcome::Accepted
    );
    run(&mut ap, 2.0);
    assert!((ap.state().plate_pos_m[0] - 0.1).abs() < 1e-3);
    for bad in [Some(f64::NAN), Some(0.3), Some(f64::INFINITY)] {
        assert!(matches!(
            ap.command(Command::SetPlates {
                ep1_m: None,
                ep2_m: bad,
                mode: None
            }),
            Outcome::Denied(_)
        ));
    }
    assert_eq!(ap.plate_setpoint().pos_m, [0.1, 0.0]);
}

#[test]
fn a_plate_stuck_at_its_stop_stays_there_and_the_vehicle_still_flies_to_a_point() {
    let mut ap = airborne_with_failure_injection(10.0);
    let travel = ap.params().plate_travel;
    ap.command(Command::SetPlates {
        ep1_m: Some(travel),
        ep2_m: None,
        mode: Some(PlateMode::Manual),
    });
    run(&mut ap, 3.0);
    assert!(ap.state().plate_at_stop[0]);
    assert_eq!(
        inject(&mut ap, FailureUnit::Plate(1), FailureKind::Stuck),
        Outcome::Accepted
    );
    assert_eq!(
        ap.failures().plate_stuck_m[0],
        Some(ap.state().plate_pos_m.x)
    );
    // Told to move, and then to assist, the plate stays at its stop.
    ap.command(Command::SetPlates {
        ep1_m: Some(-0.1),
        ep2_m: Some(0.05),
        mode: None,
    });
    run(&mut ap, 2.0);
    assert!((ap.state().plate_pos_m.x - travel).abs() < 1e-3);
    assert!(
        (ap.state().plate_pos_m.y - 0.05).abs() < 2e-3,
        "the free plate follows"
    );
    ap.command(Command::SetPlates {
        ep1_m: None,
        ep2_m: None,
        mode: Some(PlateMode::Assist),
    });
    let target = ap.local_frame().to_geo(&Vector3::new(20.0, 0.0, -10.0));
    assert_eq!(
        ap.command(Command::Reposition {
            target: TargetPoint {
                lat_deg: Some(target.lat_deg),
                lon_deg: Some(target.lon_deg),
                alt_amsl_m: Some(target.alt_amsl_m),
            },
            speed_mps: None,
            yaw_rad: None,
        }),
        Outcome::Accepted
    );
    let mut worst_tilt: f64 = 0.0;
    for _ in 0..20 {
        run(&mut ap, 1.0);
        let (roll, pitch, _) = ap.state().euler();
        worst_tilt = worst_tilt.max(roll.abs()).max(pitch.abs());
    }
    let s = ap.state();
    assert!(ap.armed() && worst_tilt < 0.7, "tilt {worst_tilt}");
    assert!(
        (s.pos_ned - Vector3::new(20.0, 0.0, -10.0)).norm() < 0.5,
        "{:?}",
        s.pos_ned
    );
    assert!((s.plate_pos_m.x - travel).abs() < 1e-3);
}
