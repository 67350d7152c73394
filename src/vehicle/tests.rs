//! Autopilot behaviour, flown on the simulated vehicle without any link.

use super::*;
use mission::Progress;
use nalgebra::Vector2;

fn zurich() -> GeoPoint {
    geo::DEFAULT_HOME
}

pub(super) fn autopilot() -> Autopilot {
    Autopilot::new(ParamSet::default(), zurich(), 0.0)
}

pub(super) fn run(ap: &mut Autopilot, seconds: f64) {
    let n = (seconds / ap.flight().dt_s()).round() as usize;
    for _ in 0..n {
        ap.step();
    }
}

pub(super) fn run_until(
    ap: &mut Autopilot,
    timeout_s: f64,
    cond: impl Fn(&Autopilot) -> bool,
) -> bool {
    let n = (timeout_s / ap.flight().dt_s()).round() as usize;
    for _ in 0..n {
        if cond(ap) {
            return true;
        }
        ap.step();
    }
    cond(ap)
}

pub(super) fn airborne_at(alt: f64) -> Autopilot {
    let mut ap = autopilot();
    assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
    assert_eq!(
        ap.command(Command::Takeoff {
            alt_amsl_m: Some(488.0 + alt),
            yaw_rad: None
        }),
        Outcome::Accepted
    );
    assert!(run_until(&mut ap, 60.0, |a| a.mode()
        == FlightMode::Auto(AutoMode::Loiter)));
    ap
}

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
fn arm_takeoff_hold_land_and_auto_disarm() {
    let mut ap = autopilot();
    assert_eq!(ap.landed_state(), LandedState::OnGround);
    assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
    assert!(ap.armed());
    assert_eq!(
        ap.command(Command::Takeoff {
            alt_amsl_m: None,
            yaw_rad: None
        }),
        Outcome::Accepted
    );
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Takeoff));
    run(&mut ap, 1.0);
    assert_eq!(ap.landed_state(), LandedState::Takeoff);
    assert!(run_until(&mut ap, 30.0, |a| a.mode()
        == FlightMode::Auto(AutoMode::Loiter)));
    assert!((ap.alt_above_home_m() - 2.5).abs() < 0.25);
    assert_eq!(ap.landed_state(), LandedState::InAir);
    run(&mut ap, 5.0);
    assert!((ap.alt_above_home_m() - 2.5).abs() < 0.05);
    assert_eq!(
        ap.command(Command::Land { yaw_rad: None }),
        Outcome::Accepted
    );
    assert!(run_until(&mut ap, 30.0, |a| a.landed_state() == LandedState::OnGround));
    assert!(ap.armed());
    assert!(run_until(&mut ap, 3.0, |a| !a.armed()));
    let events: Vec<String> = ap.take_events().into_iter().map(|e| e.text).collect();
    assert!(
        events.iter().any(|e| e == "Disarmed after landing"),
        "{events:?}"
    );
}

#[test]
fn disarming_in_the_air_is_denied_with_a_reason() {
    let mut ap = airborne_at(10.0);
    ap.take_events();
    // Already armed: arming again is a no-op. Disarming in the air is refused.
    assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
    assert!(matches!(
        ap.command(Command::Disarm { force: false }),
        Outcome::Denied(_)
    ));
    assert!(ap.armed());
    let events = ap.take_events();
    assert!(
        events
            .iter()
            .any(|e| e.text.to_string().contains("not landed")),
        "{events:?}"
    );
}

#[test]
fn an_unused_arming_times_out() {
    let mut ap = autopilot();
    ap.command(Command::Arm { force: false });
    run(&mut ap, 9.0);
    assert!(ap.armed());
    run(&mut ap, 1.5);
    assert!(!ap.armed());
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

#[test]
fn offboard_needs_a_stream_and_falls_back_when_it_stops() {
    let mut ap = airborne_at(10.0);
    assert!(matches!(
        ap.command(Command::SetMode(FlightMode::Offboard)),
        Outcome::TemporarilyRejected(_)
    ));
    let sp = OffboardSetpoint::Local {
        frame: OffboardFrame::LocalNed,
        pos: [Some(5.0), Some(-5.0), Some(-12.0)],
        vel: [None; 3],
        acc: [None; 3],
        yaw_rad: Some(0.5),
        yaw_rate_radps: None,
    };
    ap.offboard_setpoint(sp).unwrap();
    assert_eq!(
        ap.command(Command::SetMode(FlightMode::Offboard)),
        Outcome::Accepted
    );
    for _ in 0..100 {
        ap.offboard_setpoint(sp).unwrap();
        run(&mut ap, 0.1);
    }
    let s = ap.state();
    assert!(
        (s.pos_ned - Vector3::new(5.0, -5.0, -12.0)).norm() < 0.2,
        "{:?}",
        s.pos_ned
    );
    assert!((s.euler().2 - 0.5).abs() < 0.02);
    // The stream stops: after COM_OF_LOSS_T the vehicle falls back to POSCTL and holds.
    run(&mut ap, 1.5);
    assert_eq!(ap.mode(), FlightMode::PosCtl);
    let here = ap.state().pos_ned;
    run(&mut ap, 5.0);
    assert!((ap.state().pos_ned - here).norm() < 0.5);
}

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

#[test]
fn data_link_loss_triggers_the_configured_action_on_sim_time() {
    let params = ParamSet {
        dll_act: 2,
        dl_loss_t: 5.0,
        rtl_return_alt: 12.0,
        ..ParamSet::default()
    };
    let mut ap = Autopilot::new(params, zurich(), 0.0);
    ap.gcs_heartbeat();
    ap.command(Command::Arm { force: false });
    ap.command(Command::Takeoff {
        alt_amsl_m: Some(498.0),
        yaw_rad: None,
    });
    for _ in 0..40 {
        ap.gcs_heartbeat();
        run(&mut ap, 0.5);
    }
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Loiter));
    run(&mut ap, 4.5);
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Loiter));
    run(&mut ap, 1.0);
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Rtl));
}

#[test]
fn set_home_moves_the_return_point() {
    let mut ap = airborne_at(10.0);
    let target = ap.local_frame().to_geo(&Vector3::new(20.0, 20.0, 0.0));
    assert_eq!(
        ap.command(Command::SetHome {
            use_current: false,
            point: target
        }),
        Outcome::Accepted
    );
    assert!((ap.home_ned() - Vector3::new(20.0, 20.0, 0.0)).norm() < 1e-6);
    ap.command(Command::ReturnToLaunch);
    assert!(run_until(&mut ap, 200.0, |a| a.landed_state()
        == LandedState::OnGround));
    assert!((ap.state().pos_ned.xy() - Vector2::new(20.0, 20.0)).norm() < 1.0);
}

/// Flies from where `ap` is to `north_m` north of the origin, lands there and waits for the
/// disarm.
fn fly_north_and_land(ap: &mut Autopilot, north_m: f64) {
    if !ap.armed() {
        assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
    }
    let alt = ap.home().alt_amsl_m + 5.0;
    ap.command(Command::Takeoff {
        alt_amsl_m: Some(alt),
        yaw_rad: None,
    });
    assert!(run_until(ap, 30.0, |a| a.mode() == FlightMode::Auto(AutoMode::Loiter)));
    let to = ap.local_frame().to_geo(&Vector3::new(north_m, 0.0, -5.0));
    ap.command(Command::Reposition {
        target: TargetPoint {
            lat_deg: Some(to.lat_deg),
            lon_deg: Some(to.lon_deg),
            alt_amsl_m: None,
        },
        speed_mps: None,
        yaw_rad: None,
    });
    run(ap, 20.0);
    ap.command(Command::Land { yaw_rad: None });
    assert!(
        run_until(ap, 60.0, |a| !a.armed()),
        "no disarm after the landing"
    );
}

#[test]
fn home_is_where_the_vehicle_arms_unless_a_command_set_it() {
    let mut ap = autopilot();
    fly_north_and_land(&mut ap, 30.0);
    // Landed 30 m north; home is still the first launch point until the next arming.
    assert!(ap.home_ned().norm() < 1e-9);
    assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
    let here = ap.state().pos_ned;
    assert!((here.x - 30.0).abs() < 0.5, "{here:?}");
    assert!(
        (ap.home_ned() - here).norm() < 1e-9,
        "home {:?}",
        ap.home_ned()
    );
    assert!(ap.alt_above_home_m().abs() < 1e-9);
    // A return now comes back here, not to the first launch point.
    fly_north_and_land(&mut ap, 60.0);
    assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
    assert!((ap.home_ned().x - 60.0).abs() < 0.5);

    // A home a command set stays where it was put.
    let mut ap = autopilot();
    let elsewhere = ap.local_frame().to_geo(&Vector3::new(-10.0, 5.0, 0.0));
    ap.command(Command::SetHome {
        use_current: false,
        point: elsewhere,
    });
    assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
    assert!((ap.home_ned() - Vector3::new(-10.0, 5.0, 0.0)).norm() < 1e-6);
}

// ----- Missions and the geofence (issue 4) -----

pub(super) fn local_item(n: f64, e: f64, up: f64) -> mission::ItemPosition {
    mission::ItemPosition::Local {
        north_m: n,
        east_m: e,
        down_m: Some(-up),
    }
}

pub(super) fn takeoff_item(up: f64) -> mission::MissionItem {
    mission::MissionItem::Takeoff {
        at: local_item(0.0, 0.0, up),
        yaw_rad: None,
    }
}

pub(super) fn waypoint_item(n: f64, e: f64, up: f64) -> mission::MissionItem {
    mission::MissionItem::Waypoint {
        at: local_item(n, e, up),
        hold_s: 0.0,
        accept_radius_m: None,
        yaw_rad: None,
    }
}

pub(super) fn land_item() -> mission::MissionItem {
    mission::MissionItem::Land {
        at: mission::ItemPosition::Global {
            lat_lon_deg: None,
            alt_m: None,
            alt_ref: mission::AltRef::Home,
        },
        yaw_rad: None,
    }
}

pub(super) fn with_mission(items: Vec<mission::MissionItem>) -> Autopilot {
    let mut ap = autopilot();
    ap.set_mission(mission::Mission::new(items).unwrap(), 0);
    ap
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
fn mission_mode_needs_a_mission_with_something_to_fly() {
    let mut ap = autopilot();
    assert!(matches!(
        ap.command(Command::SetMode(FlightMode::Auto(AutoMode::Mission))),
        Outcome::Denied(_)
    ));
    let mut ap = with_mission(vec![mission::MissionItem::ChangeSpeed(
        mission::SpeedChange::To(3.0),
    )]);
    // Disarmed the mode may be selected; arming in it is then refused.
    assert_eq!(
        ap.command(Command::SetMode(FlightMode::Auto(AutoMode::Mission))),
        Outcome::Accepted
    );
    assert!(matches!(
        ap.command(Command::Arm { force: false }),
        Outcome::Denied(why) if why.to_string().contains("nothing")
    ));
    assert!(matches!(
        ap.command(Command::StartMission { first: Some(3) }),
        Outcome::Denied(_)
    ));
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

fn fenced_at(radius_m: f64, action: i32) -> Autopilot {
    let mut ap = airborne_at(5.0);
    let mut p = ap.params().clone();
    p.gf_action = action;
    p.rtl_return_alt = 5.0;
    ap.set_params(p);
    let home = ap.home();
    ap.set_fence(&[fence::FenceZone {
        shape: fence::ZoneShape::Circle {
            center_deg: (home.lat_deg, home.lon_deg),
            radius_m,
        },
        inclusion: true,
    }]);
    let far = ap.local_frame().to_geo(&Vector3::new(40.0, 0.0, -5.0));
    ap.command(Command::Reposition {
        target: TargetPoint {
            lat_deg: Some(far.lat_deg),
            lon_deg: Some(far.lon_deg),
            alt_amsl_m: Some(far.alt_amsl_m),
        },
        speed_mps: None,
        yaw_rad: None,
    });
    ap
}

#[test]
fn leaving_the_geofence_returns_home_by_default() {
    let mut ap = fenced_at(15.0, ParamSet::default().gf_action);
    assert!(run_until(&mut ap, 30.0, |a| a.mode()
        == FlightMode::Auto(AutoMode::Rtl)));
    let d = ap.state().pos_ned.xy().norm();
    assert!((15.0..20.0).contains(&d), "breach acted on at {d:.1} m");
    assert!(
        ap.take_events()
            .iter()
            .any(|e| e.text.to_string().contains("Geofence breached"))
    );
    assert!(run_until(&mut ap, 120.0, |a| !a.armed()));
    assert!(ap.state().pos_ned.xy().norm() < 1.5);
}

#[test]
fn the_geofence_action_follows_gf_action() {
    // Hold: the vehicle was repositioning to 40 m (itself a hold mode); it stops at the fence.
    let mut ap = fenced_at(15.0, 2);
    run(&mut ap, 20.0);
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Loiter));
    let x = ap.state().pos_ned.x;
    assert!((14.0..20.0).contains(&x), "held at {x:.1} m");
    let mut ap = fenced_at(15.0, 0);
    assert!(run_until(&mut ap, 30.0, |a| a.state().pos_ned.x > 30.0));
    assert_eq!(
        ap.mode(),
        FlightMode::Auto(AutoMode::Loiter),
        "GF_ACTION 0 does nothing"
    );
}

#[test]
fn a_takeoff_sent_before_arming_waits_and_climbs_once_armed() {
    // QGroundControl's order: NAV_TAKEOFF (AMSL) first, arm when it is accepted.
    let mut ap = autopilot();
    let out = ap.command(Command::Takeoff {
        alt_amsl_m: Some(488.0 + 7.0),
        yaw_rad: None,
    });
    assert_eq!(out, Outcome::Accepted);
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Takeoff));
    run(&mut ap, 1.0);
    assert!(ap.state().on_ground, "nothing moves while disarmed");
    assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
    assert!(run_until(&mut ap, 30.0, |a| a.mode()
        == FlightMode::Auto(AutoMode::Loiter)));
    assert!((ap.alt_above_home_m() - 7.0).abs() < 0.25);
}

/// Steps `ap` at most `steps` times, until it disarms, calling `before_step(ap, k)` before
/// step `k`: the modes it was in, in turn (the first included), and every text it said.
fn fly_recording(
    ap: &mut Autopilot,
    steps: usize,
    mut before_step: impl FnMut(&mut Autopilot, usize),
) -> (Vec<FlightMode>, Vec<String>) {
    let mut modes = vec![ap.mode()];
    let mut texts = Vec::new();
    for k in 0..steps {
        before_step(ap, k);
        ap.step();
        texts.extend(ap.take_events().into_iter().map(|e| e.text));
        if modes.last() != Some(&ap.mode()) {
            modes.push(ap.mode());
        }
        if !ap.armed() {
            break;
        }
    }
    (modes, texts)
}

#[test]
fn a_draining_battery_warns_then_returns_then_lands() {
    // A small pack: hover draws about 11 A, so 30 mAh lasts about ten seconds.
    let params = ParamSet {
        bat_capacity: 30.0,
        rtl_return_alt: 10.0,
        ..ParamSet::default()
    };
    let mut ap = Autopilot::new(params, zurich(), 0.0);
    ap.command(Command::Arm { force: false });
    ap.command(Command::Takeoff {
        alt_amsl_m: Some(498.0),
        yaw_rad: None,
    });
    let (modes, texts) = fly_recording(&mut ap, 60_000, |_, _| {});
    assert!(
        texts.iter().any(|t| t.starts_with("Battery low")),
        "{texts:?}"
    );
    assert!(
        texts
            .iter()
            .any(|t| t.to_string().contains("battery critical")),
        "{texts:?}"
    );
    assert!(
        modes.contains(&FlightMode::Auto(AutoMode::Rtl)),
        "{modes:?}"
    );
    assert!(
        modes.contains(&FlightMode::Auto(AutoMode::Land)),
        "{modes:?}"
    );
    assert_eq!(ap.landed_state(), LandedState::OnGround);
}

/// A vehicle hovering at `alt` m with failure injection allowed.
fn airborne_with_failure_injection(alt: f64) -> Autopilot {
    let mut ap = airborne_at(alt);
    let params = ParamSet {
        failure_en: 1,
        ..ap.params().clone()
    };
    ap.set_params(params);
    ap
}

fn inject(ap: &mut Autopilot, unit: FailureUnit, kind: FailureKind) -> Outcome {
    ap.command(Command::InjectFailure { unit, kind })
}

#[test]
fn failure_injection_is_denied_unless_sys_failure_en_allows_it() {
    let mut ap = airborne_at(5.0);
    let o = inject(&mut ap, FailureUnit::Gps, FailureKind::Off);
    assert!(
        matches!(o, Outcome::Denied(ref t) if t.to_string().contains("SYS_FAILURE_EN")),
        "{o:?}"
    );
    assert!(ap.failures().none());
    let mut ap = airborne_with_failure_injection(5.0);
    assert_eq!(
        inject(&mut ap, FailureUnit::Gps, FailureKind::Stuck),
        Outcome::Unsupported
    );
    assert!(matches!(
        inject(&mut ap, FailureUnit::Motor(7), FailureKind::Off),
        Outcome::Denied(_)
    ));
    assert!(ap.failures().none());
}

#[test]
fn without_gps_the_vehicle_descends_level_lands_and_refuses_position_modes() {
    let mut ap = airborne_with_failure_injection(10.0);
    let start = ap.state().pos_ned;
    assert_eq!(
        inject(&mut ap, FailureUnit::Gps, FailureKind::Off),
        Outcome::Accepted
    );
    run(&mut ap, 0.01);
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Land));
    assert!(matches!(
        ap.command(Command::SetMode(FlightMode::PosCtl)),
        Outcome::Denied(_)
    ));
    assert!(matches!(
        ap.command(Command::SetMode(FlightMode::Auto(AutoMode::Loiter))),
        Outcome::Denied(_)
    ));
    assert!(run_until(&mut ap, 40.0, |a| a.landed_state() == LandedState::OnGround));
    let s = ap.state();
    let (roll, pitch, _) = s.euler();
    assert!(roll.abs() < 0.01 && pitch.abs() < 0.01);
    // Level all the way down: without wind it comes down where it was.
    assert!(
        (s.pos_ned.xy() - start.xy()).norm() < 0.5,
        "{:?}",
        s.pos_ned
    );
    assert!(run_until(&mut ap, 5.0, |a| !a.armed()));
    assert!(matches!(
        ap.command(Command::SetMode(FlightMode::PosCtl)),
        Outcome::Denied(ref t) if t.to_string().contains("position fix")
    ));
    assert_eq!(
        inject(&mut ap, FailureUnit::Gps, FailureKind::Ok),
        Outcome::Accepted
    );
    assert_eq!(
        ap.command(Command::SetMode(FlightMode::PosCtl)),
        Outcome::Accepted
    );
    assert_eq!(ap.command(Command::Arm { force: false }), Outcome::Accepted);
}

#[test]
fn without_gps_a_failsafe_that_asks_for_a_position_mode_lands_instead() {
    // Battery critical asks for RTL, a lost motor (COM_ACT_FAIL_ACT 1) for LOITER: without
    // a position both land, and the vehicle never leaves AUTO.LAND once it is there.
    let mut ap = airborne_with_failure_injection(10.0);
    inject(&mut ap, FailureUnit::Gps, FailureKind::Off);
    run(&mut ap, 0.01);
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Land));
    let _ = ap.take_events();
    let params = ParamSet {
        bat_capacity: 30.0,
        act_fail_act: 1,
        ..ap.params().clone()
    };
    ap.set_params(params);
    let (modes, texts) = fly_recording(&mut ap, 40_000, |ap, k| {
        if k == 100 {
            inject(ap, FailureUnit::Motor(1), FailureKind::Off);
        }
    });
    assert_eq!(modes, vec![FlightMode::Auto(AutoMode::Land)], "{texts:?}");
    assert!(
        texts.iter().any(|t| t.starts_with("Battery critical")),
        "{texts:?}"
    );
    assert!(
        texts
            .iter()
            .any(|t| t.to_string().contains("motor failure, AUTO.LAND")),
        "{texts:?}"
    );
    assert!(
        !texts
            .iter()
            .any(|t| t.to_string().contains("RTL") || t.to_string().contains("LOITER")),
        "{texts:?}"
    );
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

#[test]
fn a_failed_motor_terminates_the_flight_and_the_vehicle_falls_to_the_ground() {
    let mut ap = airborne_with_failure_injection(10.0);
    assert_eq!(
        inject(&mut ap, FailureUnit::Motor(1), FailureKind::Off),
        Outcome::Accepted
    );
    assert!(!ap.armed(), "COM_ACT_FAIL_ACT 4 terminates at once");
    let events: Vec<String> = ap.take_events().into_iter().map(|e| e.text).collect();
    assert!(
        events
            .iter()
            .any(|t| t == "Failsafe: motor failure, flight terminated"),
        "{events:?}"
    );
    assert!(run_until(&mut ap, 10.0, |a| a.landed_state() == LandedState::OnGround));
    let s = ap.state();
    assert!(s.pos_ned.iter().all(|v| v.is_finite()) && s.pos_ned.z.abs() < 0.1);
}

#[test]
fn with_com_act_fail_act_0_a_lost_motor_spins_the_vehicle_down_and_only_warns() {
    let mut ap = airborne_with_failure_injection(10.0);
    let params = ParamSet {
        act_fail_act: 0,
        ..ap.params().clone()
    };
    ap.set_params(params);
    inject(&mut ap, FailureUnit::Motor(1), FailureKind::Off);
    run(&mut ap, 2.0);
    assert!(ap.armed());
    let s = ap.state();
    assert!(s.omega_frd.z.abs() > 10.0, "yaw rate {}", s.omega_frd.z);
    assert!(-s.pos_ned.z < 8.0, "coming down: {}", -s.pos_ned.z);
}

#[test]
fn the_failure_detector_terminates_a_flight_whose_attitude_is_lost() {
    // Two neighbouring rotors gone: the vehicle flips, and the attitude detector acts.
    let mut ap = airborne_with_failure_injection(10.0);
    let params = ParamSet {
        act_fail_act: 0,
        ..ap.params().clone()
    };
    ap.set_params(params);
    inject(&mut ap, FailureUnit::Motor(1), FailureKind::Off);
    inject(&mut ap, FailureUnit::Motor(2), FailureKind::Off);
    assert!(run_until(&mut ap, 3.0, |a| !a.armed()));
    let events: Vec<String> = ap.take_events().into_iter().map(|e| e.text).collect();
    assert!(
        events
            .iter()
            .any(|t| t == "Failure detector: attitude failure, flight terminated"),
        "{events:?}"
    );
    assert!(run_until(&mut ap, 10.0, |a| a.landed_state() == LandedState::OnGround));
}

#[test]
fn with_fd_act_en_0_an_attitude_failure_is_only_reported() {
    let mut ap = airborne_with_failure_injection(30.0);
    let params = ParamSet {
        act_fail_act: 0,
        fd_act_en: 0,
        ..ap.params().clone()
    };
    ap.set_params(params);
    inject(&mut ap, FailureUnit::Motor(1), FailureKind::Off);
    inject(&mut ap, FailureUnit::Motor(2), FailureKind::Off);
    run(&mut ap, 1.5);
    assert!(ap.armed());
    let events: Vec<String> = ap.take_events().into_iter().map(|e| e.text).collect();
    assert!(
        events
            .iter()
            .any(|t| t == "Failure detector: attitude failure"),
        "{events:?}"
    );
}

#[test]
fn a_reboot_says_that_a_new_sim_rate_waits_for_svquad_to_start_again() {
    let mut ap = autopilot();
    let mut p = ap.params().clone();
    p.rate_hz = 250;
    ap.set_params(p);
    ap.take_events();
    assert_eq!(ap.command(Command::Reboot), Outcome::Accepted);
    let texts: Vec<String> = ap.take_events().into_iter().map(|e| e.text).collect();
    assert!(
        texts.iter().any(|t| t
            == "SIM_RATE_HZ 250 applies when svquad restarts; the simulation runs on at 1000 Hz"),
        "{texts:?}"
    );
    assert_eq!(ap.flight().dt_s(), 1e-3);
    // Nothing to say when the rate is the one running.
    let mut ap = autopilot();
    ap.take_events();
    ap.command(Command::Reboot);
    assert!(
        !ap.take_events()
            .iter()
            .any(|e| e.text.to_string().contains("SIM_RATE_HZ"))
    );
}

#[test]
fn a_reboot_brings_a_diverged_vehicle_back_where_it_booted_and_keeps_what_is_stored() {
    let mut ap = with_mission(vec![takeoff_item(5.0), waypoint_item(10.0, 0.0, 5.0)]);
    ap.set_rally(vec![mission::RallyPoint {
        lat_deg: 47.4,
        lon_deg: 8.5,
        alt_m: 20.0,
        alt_ref: mission::AltRef::Home,
    }]);
    let mut p = ap.params().clone();
    p.xy_cruise = 3.0;
    p.failure_en = 1;
    ap.set_params(p.clone());
    assert_eq!(
        ap.command(Command::StartMission { first: None }),
        Outcome::Accepted
    );
    assert!(run_until(&mut ap, 30.0, |a| a.state().pos_ned.x > 3.0));
    assert!(matches!(
        ap.command(Command::Reboot),
        Outcome::Denied(why) if why.to_string() == "Reboot denied: disarm first"
    ));
    // Spun up until the integration blows up: halted, disarmed, frozen 3 m out and 5 m up.
    let mut x = *ap.flight.plant.raw();
    x.set_omega(&Vector3::new(0.5, -0.5, 9_000.0));
    ap.flight.plant.set_raw(x);
    assert!(run_until(&mut ap, 0.1, |a| a.diverged().is_some() && !a.armed()));
    run(&mut ap, 0.5);
    // Broken parts too, all to be mended by the reboot.
    for (unit, kind) in [
        (FailureUnit::Gps, FailureKind::Off),
        (FailureUnit::Motor(2), FailureKind::Off),
        (FailureUnit::Plate(1), FailureKind::Stuck),
    ] {
        assert_eq!(inject(&mut ap, unit, kind), Outcome::Accepted);
    }
    assert!(!ap.failures().none());
    let before = ap.time_s();
    ap.take_events();

    assert_eq!(ap.command(Command::Reboot), Outcome::Accepted);
    assert!(
        ap.take_events()
            .iter()
            .any(|e| e.text == "Rebooted: disarmed at the boot position")
    );
    assert!(ap.diverged().is_none() && !ap.armed());
    assert!(ap.failures().none() && ap.has_position() && !ap.in_failsafe());
    assert_eq!(ap.mode(), FlightMode::PosCtl);
    let s = ap.state();
    assert_eq!(
        (s.pos_ned, s.vel_ned, s.on_ground),
        (Vector3::zeros(), Vector3::zeros(), true)
    );
    assert_eq!(ap.home(), zurich());
    // The clock runs on; the parameters, the mission (from its start) and rally points stay.
    assert!((ap.time_s() - before).abs() < 1e-9);
    assert_eq!(ap.params(), &p);
    assert_eq!(ap.mission().mission().len(), 2);
    assert_eq!(
        (ap.mission().current(), ap.mission().progress()),
        (0, Progress::NotStarted)
    );
    assert_eq!(ap.rally().len(), 1);
    // And it flies again: the mission from its takeoff.
    assert_eq!(
        ap.command(Command::StartMission { first: None }),
        Outcome::Accepted
    );
    assert!(run_until(&mut ap, 30.0, |a| a.alt_above_home_m() > 4.5));
    assert!(ap.armed() && ap.diverged().is_none() && ap.time_s() > before + 1.0);
}

#[test]
fn a_diverging_physics_halts_the_vehicle_disarmed_and_says_why() {
    let mut ap = airborne_at(5.0);
    ap.take_events();
    // Spinning at 9,000 rad/s, the integration blows up within a few steps.
    let mut x = *ap.flight.plant.raw();
    x.set_omega(&Vector3::new(0.5, -0.5, 9_000.0));
    ap.flight.plant.set_raw(x);
    assert!(run_until(&mut ap, 0.1, |a| a.diverged().is_some()));
    run(&mut ap, 0.01);
    assert!(!ap.armed());
    let events = ap.take_events();
    let halted: Vec<_> = events
        .iter()
        .filter(|e| e.severity == Severity::Emergency)
        .collect();
    assert_eq!(halted.len(), 1, "{events:?}");
    assert!(
        halted[0]
            .text
            .starts_with("Simulation halted: the physics diverged at t = ")
            && halted[0].text.to_string().contains("SIM_RATE_HZ"),
        "{}",
        halted[0].text
    );
    assert!(
        events
            .iter()
            .any(|e| e.text == "Disarmed: simulation halted")
    );
    // Frozen where it was, telling nothing more, and it cannot be armed again.
    let frozen = *ap.state();
    run(&mut ap, 1.0);
    assert_eq!(ap.state().pos_ned, frozen.pos_ned);
    assert_eq!(ap.state().attitude, frozen.attitude);
    assert!((ap.time_s() - frozen.time_s - 1.0).abs() < 1e-9);
    assert!(ap.take_events().is_empty());
    let crate::mavlink::dialect::MavMessage::HEARTBEAT(hb) =
        crate::mavlink::telemetry::heartbeat(&ap)
    else {
        unreachable!()
    };
    assert_eq!(
        hb.system_status,
        crate::mavlink::dialect::MavState::MAV_STATE_EMERGENCY
    );
    for force in [false, true] {
        assert!(matches!(
            ap.command(Command::Arm { force }),
            Outcome::Denied(why) if why.to_string().contains("diverged")
        ));
    }
}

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
        let before = ap.state().pos_ned;
        run(&mut ap, 10.0);
        let s = ap.state();
        let moved = (s.pos_ned - before).xy().norm();
        let case = (model, gust_std, armed, after_landing);
        assert!(
            moved < 1e-3,
            "{case:?}: moved {moved} m in 10 s on the ground"
        );
        assert!(s.vel_ned.norm() < 1e-3, "{case:?}: {:?}", s.vel_ned);
    }
}
