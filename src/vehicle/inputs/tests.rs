//! What the autopilot hears, flown on the simulated vehicle: the offboard setpoints it
//! refuses, and the two clocks a client's silence is measured on.

use crate::vehicle::test_support::*;
use crate::vehicle::{Autopilot, Command, FlightMode, OffboardFrame, OffboardSetpoint, Outcome};

/// Steps `ap` through `sim_s` of simulation time at `speedup` × real time, telling it the
/// wall time as `svquad run` does; returns the wall time reached.
fn run_at_speedup(ap: &mut Autopilot, sim_s: f64, speedup: f64, wall_s: f64) -> f64 {
    let dt = ap.flight().dt_s();
    let n = (sim_s / dt).round() as usize;
    for k in 1..=n {
        ap.set_wall_time(wall_s + k as f64 * dt / speedup);
        ap.step();
    }
    wall_s + n as f64 * dt / speedup
}

/// A client keeps its pace in wall time: at 30×, MAVSDK's 20 Hz offboard stream comes 1.5 s
/// of simulation time apart, more than COM_OF_LOSS_T, and is still a live stream. The loss is
/// declared once the stream has been quiet for COM_OF_LOSS_T on both clocks.
#[test]
fn at_a_speed_up_a_client_keeping_its_wall_time_pace_is_not_taken_for_lost() {
    let hold = OffboardSetpoint::Local {
        frame: OffboardFrame::LocalNed,
        pos: [Some(0.0), Some(0.0), Some(-10.0)],
        vel: [None; 3],
        acc: [None; 3],
        yaw_rad: None,
        yaw_rate_radps: None,
    };
    let (speedup, period_wall_s) = (30.0, 0.05);
    let fly = |told_wall_time: bool| {
        let mut ap = airborne_at(10.0);
        let mut wall = 0.0;
        if told_wall_time {
            ap.set_wall_time(wall);
        }
        ap.offboard_setpoint(hold).unwrap();
        assert_eq!(
            ap.command(Command::SetMode(FlightMode::Offboard)),
            Outcome::Accepted
        );
        for _ in 0..20 {
            if told_wall_time {
                wall = run_at_speedup(&mut ap, period_wall_s * speedup, speedup, wall);
            } else {
                run(&mut ap, period_wall_s * speedup);
            }
            if ap.mode() != FlightMode::Offboard {
                return (ap, None);
            }
            ap.offboard_setpoint(hold).unwrap();
        }
        // The client goes quiet.
        let quiet = (ap.time_s(), wall);
        while ap.mode() == FlightMode::Offboard {
            wall = run_at_speedup(&mut ap, 0.001, speedup, wall);
        }
        let lost_after = (ap.time_s() - quiet.0, wall - quiet.1);
        (ap, Some(lost_after))
    };
    let (ap, lost_after) = fly(true);
    let (sim_s, wall_s) = lost_after.expect("OFFBOARD held while the stream kept its pace");
    let timeout = ap.params().of_loss_t;
    assert!(
        wall_s > timeout && wall_s < timeout + 0.01,
        "{wall_s} s of wall time"
    );
    assert!(
        (sim_s - wall_s * speedup).abs() < 0.01,
        "{sim_s} s of simulation time"
    );
    // Never told the wall time, the autopilot has only simulation time to go by.
    let (ap, lost_after) = fly(false);
    assert!(lost_after.is_none() && ap.mode() == FlightMode::PosCtl);
}

#[test]
fn offboard_rejects_non_finite_setpoints() {
    let mut ap = autopilot();
    let bad = OffboardSetpoint::Local {
        frame: OffboardFrame::LocalNed,
        pos: [Some(f64::NAN), Some(0.0), Some(-5.0)],
        vel: [None; 3],
        acc: [None; 3],
        yaw_rad: None,
        yaw_rate_radps: None,
    };
    assert!(ap.offboard_setpoint(bad).is_err());
    assert!(matches!(
        ap.command(Command::SetMode(FlightMode::Offboard)),
        Outcome::TemporarilyRejected(_)
    ));
}
