//! The navigator flown on the simulated vehicle: takeoff, reposition, return, and missions
//! from their start to their landing.

use crate::params::ParamSet;
use crate::vehicle::mission;
use crate::vehicle::test_support::*;
use crate::vehicle::{
    AutoMode, Autopilot, Command, FlightMode, LandedState, MissionState, Outcome, TargetPoint,
};
use nalgebra::{Vector2, Vector3};

/// MAVProxy's `takeoff 10` sends 10 as param7, which is AMSL: the refusal says so.
#[test]
fn a_takeoff_below_the_minimum_climbs_to_mis_takeoff_alt_and_says_so_as_px4() {
    let mut ap = autopilot();
    let takeoff = |alt| Command::Takeoff {
        alt_amsl_m: Some(alt),
        yaw_rad: None,
    };
    // MAVProxy's `takeoff 10` sends 10 m AMSL, 478 m below home: PX4 takes off all the same.
    assert_eq!(ap.command(takeoff(10.0)), Outcome::Accepted);
    let texts: Vec<_> = ap.take_events().into_iter().map(|e| e.text).collect();
    assert!(
        texts.contains(&"Using minimum takeoff altitude: 2.50 m".to_string()),
        "{texts:?}"
    );
    assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
    run(&mut ap, 8.0);
    assert!(
        (ap.alt_above_home_m() - 2.5).abs() < 0.2,
        "{}",
        ap.alt_above_home_m()
    );
    // Within 10 cm of the minimum PX4 raises it without a word; beyond 1,000 m is refused.
    let mut quiet = autopilot();
    assert_eq!(quiet.command(takeoff(488.0 + 2.45)), Outcome::Accepted);
    assert!(
        quiet
            .take_events()
            .iter()
            .all(|e| !e.text.contains("minimum")),
    );
    assert!(matches!(
        quiet.command(takeoff(488.0 + 1500.0)),
        Outcome::Denied(why) if why.to_string()
            == "Takeoff denied: 1988.0 m AMSL is 1500.0 m above home (at most 1000 m)"
    ));
    assert_eq!(quiet.command(takeoff(498.0)), Outcome::Accepted);
}

#[test]
fn reposition_flies_to_the_point_and_holds_there() {
    let mut ap = airborne_at(10.0);
    let target = ap.local_frame().to_geo(&Vector3::new(50.0, 0.0, -10.0));
    let out = ap.command(Command::Reposition {
        target: TargetPoint {
            lat_deg: Some(target.lat_deg),
            lon_deg: Some(target.lon_deg),
            alt_amsl_m: None,
        },
        speed_mps: None,
        yaw_rad: None,
    });
    assert_eq!(out, Outcome::Accepted);
    run(&mut ap, 25.0);
    let p = ap.state().pos_ned;
    assert!((p - Vector3::new(50.0, 0.0, -10.0)).norm() < 0.3, "{p:?}");
}

#[test]
fn rtl_climbs_returns_and_lands_at_home() {
    let params = ParamSet {
        rtl_return_alt: 15.0,
        ..ParamSet::default()
    };
    let mut ap = Autopilot::new(params, zurich(), 0.0);
    // Arming waits for the estimator.
    ap.settle(60.0);
    ap.command(Command::Arm { force: false });
    ap.command(Command::Takeoff {
        alt_amsl_m: Some(498.0),
        yaw_rad: None,
    });
    assert!(run_until(&mut ap, 30.0, |a| a.mode()
        == FlightMode::Auto(AutoMode::Loiter)));
    let away = ap.local_frame().to_geo(&Vector3::new(-30.0, 40.0, -10.0));
    ap.command(Command::Reposition {
        target: TargetPoint {
            lat_deg: Some(away.lat_deg),
            lon_deg: Some(away.lon_deg),
            alt_amsl_m: None,
        },
        speed_mps: None,
        yaw_rad: None,
    });
    run(&mut ap, 20.0);
    assert_eq!(ap.command(Command::ReturnToLaunch), Outcome::Accepted);
    let mut max_alt: f64 = 0.0;
    for _ in 0..120_000 {
        ap.step();
        max_alt = max_alt.max(ap.alt_above_home_m());
        if ap.landed_state() == LandedState::OnGround {
            break;
        }
    }
    assert_eq!(ap.landed_state(), LandedState::OnGround);
    assert!((max_alt - 15.0).abs() < 0.5, "climbed to {max_alt}");
    let p = ap.state().pos_ned;
    assert!(p.xy().norm() < 1.0, "landed at {p:?}");
}

#[test]
fn a_mission_with_a_takeoff_flies_from_the_ground_and_disarms_after_its_landing() {
    let mut ap = with_mission(vec![
        takeoff_item(5.0),
        waypoint_item(15.0, 0.0, 5.0),
        land_item(),
    ]);
    assert_eq!(ap.mission_state(), MissionState::NotStarted);
    assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
    assert_eq!(
        ap.command(Command::SetMode(FlightMode::Auto(AutoMode::Mission))),
        Outcome::Accepted
    );
    run(&mut ap, 0.5);
    assert_eq!(ap.mission_state(), MissionState::Active);
    assert_eq!(ap.landed_state(), LandedState::Takeoff);
    let mut reached = Vec::new();
    let done = run_until(&mut ap, 90.0, |a| !a.armed());
    reached.extend(ap.take_mission_reached());
    assert!(done, "still armed; reached {reached:?}");
    assert_eq!(reached, vec![0, 1, 2]);
    assert!((ap.state().pos_ned.xy() - Vector2::new(15.0, 0.0)).norm() < 2.0);
    // Landed and disarmed at the end: the mission starts over next time.
    assert_eq!(ap.mission_state(), MissionState::NotStarted);
    assert_eq!(ap.mission().current(), 0);
}

#[test]
fn a_mission_starting_with_a_waypoint_takes_off_first_as_px4() {
    let mut ap = with_mission(vec![waypoint_item(10.0, 0.0, 6.0), land_item()]);
    ap.command(Command::Arm { force: false });
    assert_eq!(
        ap.command(Command::SetMode(FlightMode::Auto(AutoMode::Mission))),
        Outcome::Accepted
    );
    assert!(run_until(&mut ap, 30.0, |a| a.alt_above_home_m() > 5.0));
    assert!(
        ap.state().pos_ned.x.abs() < 1.0,
        "climbs before it flies: {:?}",
        ap.state().pos_ned
    );
    assert!(run_until(&mut ap, 90.0, |a| !a.armed()));
    assert_eq!(ap.take_mission_reached(), vec![0, 1]);
}

#[test]
fn start_mission_arms_and_a_mission_in_flight_is_flown_from_where_the_vehicle_is() {
    let mut ap = with_mission(vec![takeoff_item(4.0), waypoint_item(0.0, 10.0, 4.0)]);
    assert_eq!(
        ap.command(Command::StartMission { first: None }),
        Outcome::Accepted
    );
    assert!(ap.armed());
    assert!(run_until(&mut ap, 60.0, |a| a.mission_state()
        == MissionState::Complete));
    assert_eq!(ap.take_mission_reached(), vec![0, 1]);
    // A new mission replaces the finished one and is flown at once from the air.
    ap.set_mission(
        mission::Mission::new(vec![takeoff_item(4.0), waypoint_item(10.0, 10.0, 6.0)]).unwrap(),
        0,
    );
    assert!(run_until(&mut ap, 60.0, |a| a.mission_state()
        == MissionState::Complete));
    assert_eq!(ap.take_mission_reached(), vec![0, 1]);
    assert!((ap.state().pos_ned - Vector3::new(10.0, 10.0, -6.0)).norm() < 2.5);
    // A cleared mission in mission mode: hold.
    ap.set_mission(mission::Mission::default(), 0);
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Loiter));
}

#[test]
fn a_paused_mission_resumes_its_current_item() {
    let mut ap = with_mission(vec![
        takeoff_item(5.0),
        waypoint_item(40.0, 0.0, 5.0),
        waypoint_item(40.0, 10.0, 5.0),
    ]);
    ap.command(Command::StartMission { first: None });
    assert!(run_until(&mut ap, 30.0, |a| a.mission().current() == 1));
    run(&mut ap, 1.0);
    ap.command(Command::SetMode(FlightMode::Auto(AutoMode::Loiter)));
    assert_eq!(ap.mission_state(), MissionState::Paused);
    let held = ap.state().pos_ned;
    run(&mut ap, 5.0);
    assert!(
        (ap.state().pos_ned.xy() - held.xy()).norm() < 3.0,
        "holds while paused"
    );
    assert_eq!(ap.mission().current(), 1);
    ap.command(Command::SetMode(FlightMode::Auto(AutoMode::Mission)));
    assert_eq!(ap.mission_state(), MissionState::Active);
    assert!(run_until(&mut ap, 60.0, |a| a.mission_state()
        == MissionState::Complete));
    assert_eq!(ap.take_mission_reached(), vec![0, 1, 2]);
}

#[test]
fn an_rtl_item_hands_the_vehicle_to_return_mode() {
    let mut ap = with_mission(vec![
        takeoff_item(5.0),
        waypoint_item(10.0, 0.0, 5.0),
        mission::MissionItem::ReturnToLaunch,
    ]);
    ap.command(Command::StartMission { first: None });
    assert!(run_until(&mut ap, 60.0, |a| a.mode()
        == FlightMode::Auto(AutoMode::Rtl)));
    assert_eq!(ap.take_mission_reached(), vec![0, 1, 2]);
    assert_eq!(ap.mission_state(), MissionState::Complete);
}

#[test]
fn do_set_plates_in_a_mission_moves_the_plates() {
    let mut ap = with_mission(vec![
        takeoff_item(3.0),
        mission::MissionItem::SetPlates {
            ep1_m: Some(0.1),
            ep2_m: None,
            mode: None,
        },
        mission::MissionItem::Delay { time_s: 3.0 },
    ]);
    ap.command(Command::StartMission { first: None });
    assert!(run_until(&mut ap, 30.0, |a| a.mission_state()
        == MissionState::Complete));
    assert_eq!(ap.plate_setpoint().pos_m, [0.1, 0.0]);
    assert!((ap.state().plate_pos_m[0] - 0.1).abs() < 0.02);
}
