//! The autopilot's step, flown on the simulated vehicle: when the flight loop controls and
//! when the vehicle idles on the ground.

use crate::params::ParamSet;
use crate::vehicle::test_support::*;
use crate::vehicle::{Autopilot, Command, LandedState, Outcome};

/// On the ground the wind moves nothing, disarmed, armed and idling, or after a landing, in
/// either model and with gusts; in the air the same wind is felt (the vehicle leans into it).
#[test]
fn in_wind_a_vehicle_on_the_ground_stays_where_it_is() {
    let cases = [
        (0, 0.0, false, false),
        (0, 0.0, true, false),
        (1, 2.0, false, false),
        (1, 2.0, true, false),
        (0, 2.0, true, true),
        (1, 0.0, true, true),
    ];
    for (model, gust_std, armed, after_landing) in cases {
        let mut p = ParamSet::default();
        (p.drag_lin, p.wind_n, p.model, p.gust_std) = (0.5, 10.0, model, gust_std);
        (p.disarm_prflt, p.disarm_land) = (-1.0, -1.0);
        let mut ap = Autopilot::new(p, zurich(), 0.0);
        ap.settle(60.0);
        if armed {
            assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
        }
        if after_landing {
            let takeoff = Command::Takeoff {
                alt_amsl_m: None,
                yaw_rad: None,
            };
            assert_eq!(ap.command(takeoff), Outcome::Accepted);
            run(&mut ap, 10.0);
            let pitch = ap.state().euler().1;
            assert!(
                pitch > 0.02,
                "hovering, it leans into the wind: pitch {pitch}"
            );
            assert_eq!(
                ap.command(Command::Land { yaw_rad: None }),
                Outcome::Accepted
            );
            assert!(run_until(&mut ap, 30.0, |a| a.landed_state() == LandedState::OnGround));
        }
        let before = ap.truth().pos_ned;
        run(&mut ap, 10.0);
        let s = ap.truth();
        let moved = (s.pos_ned - before).xy().norm();
        let case = (model, gust_std, armed, after_landing);
        assert!(
            moved < 1e-3,
            "{case:?}: moved {moved} m in 10 s on the ground"
        );
        assert!(s.vel_ned.norm() < 1e-3, "{case:?}: {:?}", s.vel_ned);
    }
}
