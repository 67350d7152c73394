//! The commander: its decisions on their own (each told what it looks at), then flown on
//! the simulated vehicle: arming and its checks, the auto-disarm, mode refusals, home, what
//! each failsafe comes to, reboots and the halt.

use super::{Armed, Commander, Disarmed, ModeChange, PrearmFailure, Readiness, Refusal, Response};
use crate::params::ParamSet;
use crate::vehicle::failsafe::{Action, BatteryLevel, Decision, Reason};
use crate::vehicle::geo::{DEFAULT_HOME, LocalFrame};
use crate::vehicle::inputs::Moment;
use crate::vehicle::mission::{self, Progress};
use crate::vehicle::test_support::*;
use crate::vehicle::{
    AutoMode, Autopilot, Command, FailureKind, FailureUnit, FlightMode, LandedState, OffboardFrame,
    OffboardSetpoint, Outcome, Severity, TargetPoint, fence,
};
use nalgebra::{Vector2, Vector3};

/// A vehicle on the ground with everything a check looks at in order: sticks, setpoints,
/// a mission to fly, a full battery and a fix.
fn ready() -> Readiness {
    Readiness {
        landed: true,
        has_position: true,
        estimator: None,
        sticks_fresh: true,
        offboard_fresh: true,
        battery_remaining: 1.0,
        mission_empty: false,
        mission_can_start_on_ground: true,
    }
}

const BOOT: Moment = Moment {
    sim_s: 0.0,
    wall_s: None,
};

fn frame() -> LocalFrame {
    LocalFrame {
        origin: DEFAULT_HOME,
    }
}

#[test]
fn the_pre_arm_checks_give_the_first_reason_and_a_halt_beats_even_force() {
    let mut c = Commander::new(DEFAULT_HOME, 0.0);
    assert_eq!(c.prearm_check(&ready()), Ok(()));
    let flying_empty = Readiness {
        landed: false,
        battery_remaining: 0.0,
        ..ready()
    };
    assert_eq!(c.prearm_check(&flying_empty), Err(PrearmFailure::NotLanded));
    let empty = Readiness {
        battery_remaining: 0.05,
        ..ready()
    };
    assert_eq!(c.prearm_check(&empty), Err(PrearmFailure::BatteryEmpty));
    c.halt();
    assert_eq!(
        c.arm(true, &ready(), BOOT, Vector3::zeros(), &frame()),
        Err(Refusal::Arming(PrearmFailure::Diverged))
    );
    assert!(!c.armed());
}

#[test]
fn arming_on_the_ground_moves_home_there_unless_a_command_put_it_elsewhere() {
    let mut c = Commander::new(DEFAULT_HOME, 0.0);
    let here = Vector3::new(30.0, 0.0, 0.0);
    assert_eq!(
        c.arm(false, &ready(), BOOT, here, &frame()),
        Ok(Armed::Now { takeoff: false })
    );
    assert_eq!(c.home_ned(), here);
    assert_eq!(
        c.arm(false, &ready(), BOOT, Vector3::zeros(), &frame()),
        Ok(Armed::Already)
    );
    assert_eq!(c.check_disarm(false, true), Ok(Disarmed::Now));
    c.disarm_now();
    let put = frame().to_geo(&Vector3::new(-10.0, 5.0, 0.0));
    assert_eq!(c.set_home(put, &frame()), Ok(()));
    c.arm(false, &ready(), BOOT, here, &frame()).unwrap();
    assert!((c.home_ned() - Vector3::new(-10.0, 5.0, 0.0)).norm() < 1e-6);
    assert_eq!(c.check_disarm(false, false), Err(Refusal::DisarmInAir));
    assert_eq!(c.check_reboot(), Err(Refusal::RebootArmed));
}

#[test]
fn offboard_without_setpoints_is_refused_for_now_only() {
    let c = Commander::new(DEFAULT_HOME, 0.0);
    let silent = Readiness {
        offboard_fresh: false,
        ..ready()
    };
    let why = c.check_mode(FlightMode::Offboard, &silent).unwrap_err();
    assert!(why.is_temporary(), "{why}");
    assert_eq!(
        c.check_mode(FlightMode::PosCtl, &silent),
        Ok(ModeChange::Already)
    );
    let no_mission = Readiness {
        mission_empty: true,
        ..ready()
    };
    let why = c
        .check_mode(FlightMode::Auto(AutoMode::Mission), &no_mission)
        .unwrap_err();
    assert!(!why.is_temporary(), "{why}");
}

#[test]
fn a_battery_failsafe_that_would_not_change_the_mode_only_warns_and_without_a_fix_rtl_lands() {
    let mut c = Commander::new(DEFAULT_HOME, 0.0);
    let critical = Decision {
        reason: Reason::Battery {
            level: BatteryLevel::Critical,
            percent: 10.0,
        },
        action: Action::Rtl,
    };
    let rtl = FlightMode::Auto(AutoMode::Rtl);
    assert!(matches!(
        c.respond(critical, true),
        Some(Response::Switch { mode, .. }) if mode == rtl
    ));
    assert!(matches!(
        c.respond(critical, false),
        Some(Response::Switch { mode, .. }) if mode == FlightMode::Auto(AutoMode::Land)
    ));
    c.enter(rtl);
    assert!(matches!(
        c.respond(critical, true),
        Some(Response::Tell(Severity::Warning, _))
    ));
    let terminate = Decision {
        reason: Reason::MotorFailure,
        action: Action::Terminate,
    };
    assert!(matches!(
        c.respond(terminate, true),
        Some(Response::Terminate { .. })
    ));
    let none = Decision {
        reason: Reason::Geofence,
        action: Action::None,
    };
    assert_eq!(c.respond(none, true), None);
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

#[test]
fn on_the_truth_gps_off_descends_level_at_once_lands_and_refuses_position_modes() {
    // On the truth the vehicle knows its position from the GPS alone, so it loses it at once
    // (on the estimate it dead-reckons first: see the tests below).
    let mut ap = with_failure_injection(airborne(autopilot_on_truth(), 10.0));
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
    // Landed 30 m north; home is still the first launch point until the next arming (where
    // the estimate put the vehicle then: the boot point within the GPS's noise).
    assert!(ap.home_ned().norm() < 0.5, "{:?}", ap.home_ned());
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

#[test]
fn data_link_loss_triggers_the_configured_action_on_sim_time() {
    let params = ParamSet {
        dll_act: 2,
        dl_loss_t: 5.0,
        rtl_return_alt: 12.0,
        ..ParamSet::default()
    };
    let mut ap = Autopilot::new(params, zurich(), 0.0);
    // Arming waits for the estimator.
    ap.settle(60.0);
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
    // Arming waits for the estimator.
    ap.settle(60.0);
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

#[test]
fn without_gps_a_failsafe_that_asks_for_a_position_mode_lands_instead() {
    // Battery critical asks for RTL, a lost motor (COM_ACT_FAIL_ACT 1) for LOITER: without
    // a position both land, and the vehicle never leaves AUTO.LAND once it is there.
    let mut ap = airborne_with_failure_injection(10.0);
    inject(&mut ap, FailureUnit::Gps, FailureKind::Off);
    // The estimate dead-reckons for EKF2_NOAID_TOUT before its position is invalid.
    assert!(run_until(&mut ap, 15.0, |a| a.mode()
        == FlightMode::Auto(AutoMode::Land)));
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
    // The dead-reckoning before the fallback drained the small pack past critical already.
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("Battery critical") || t.starts_with("Battery emergency")),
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
    let s = ap.truth();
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
    // The estimator starts again cold: no position until it has converged.
    assert!(ap.failures().none() && !ap.has_position() && !ap.in_failsafe());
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
    // And it flies again, once the estimator has converged: the mission from its takeoff.
    ap.settle(60.0);
    assert!(ap.has_position());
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
    let frozen = *ap.truth();
    run(&mut ap, 1.0);
    assert_eq!(ap.truth().pos_ned, frozen.pos_ned);
    assert_eq!(ap.truth().attitude, frozen.attitude);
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

fn texts(ap: &mut Autopilot) -> Vec<String> {
    ap.take_events().into_iter().map(|e| e.text).collect()
}

#[test]
fn gps_off_in_a_hold_dead_reckons_then_descends_and_ok_brings_the_hold_back() {
    let mut ap = airborne_with_failure_injection(10.0);
    assert!(ap.has_position());
    ap.take_events();
    let t0 = ap.time_s();
    assert_eq!(
        inject(&mut ap, FailureUnit::Gps, FailureKind::Off),
        Outcome::Accepted
    );
    // The estimate dead-reckons: still a hold, until EKF2_NOAID_TOUT without aiding.
    run(&mut ap, 2.0);
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Loiter));
    assert!(ap.has_position());
    assert!(run_until(&mut ap, 15.0, |a| a.mode()
        == FlightMode::Auto(AutoMode::Land)));
    let fallback_s = ap.time_s() - t0;
    // EKF2_NOAID_TOUT (5 s) after the last GPS fusion, within a step or two.
    assert!((4.5..6.5).contains(&fallback_s), "{fallback_s} s");
    let said = texts(&mut ap);
    assert!(
        said.contains(&"Failure injected: GPS off".to_string()),
        "{said:?}"
    );
    assert!(
        said.contains(&"GNSS data fusion stopped".to_string()),
        "{said:?}"
    );
    assert!(
        said.contains(
            &"Failsafe activated: Autopilot disengaged, switching to AUTO.LAND (descend)"
                .to_string()
        ),
        "{said:?}"
    );
    let drift = (ap.state().pos_ned.xy() - ap.truth().pos_ned.xy()).norm();
    eprintln!("GPS off: fallback after {fallback_s:.2} s, estimate {drift:.2} m off the truth");
    assert!(
        drift < 5.0,
        "the estimate drifted {drift} m in the dead-reckoning"
    );
    // Position modes are refused meanwhile.
    assert!(matches!(
        ap.command(Command::SetMode(FlightMode::Auto(AutoMode::Loiter))),
        Outcome::Denied(_)
    ));
    // GPS back: fusion restarts, the position is valid a second later and the hold comes back.
    run(&mut ap, 1.0);
    inject(&mut ap, FailureUnit::Gps, FailureKind::Ok);
    assert!(run_until(&mut ap, 5.0, |a| a.mode()
        == FlightMode::Auto(AutoMode::Loiter)));
    let said = texts(&mut ap);
    assert!(
        said.contains(&"GNSS data fusion started".to_string()),
        "{said:?}"
    );
    assert!(
        said.iter()
            .any(|t| t.starts_with("Position estimate valid again")),
        "{said:?}"
    );
    run(&mut ap, 3.0);
    let err = (ap.state().pos_ned - ap.truth().pos_ned).norm();
    assert!(err < 1.0, "the estimate converged again to within {err} m");
    assert!(ap.armed() && !ap.landed());
}

#[test]
fn gps_off_in_posctl_with_sticks_falls_back_to_altctl() {
    let mut ap = airborne_with_failure_injection(10.0);
    ap.command(Command::SetMode(FlightMode::PosCtl));
    let heard = |ap: &mut Autopilot| {
        ap.manual_control(crate::vehicle::Sticks {
            throttle: 0.5,
            ..Default::default()
        })
    };
    heard(&mut ap);
    inject(&mut ap, FailureUnit::Gps, FailureKind::Off);
    for _ in 0..150 {
        heard(&mut ap);
        run(&mut ap, 0.1);
    }
    assert_eq!(ap.mode(), FlightMode::AltCtl);
    assert!(
        texts(&mut ap)
            .contains(&"Failsafe activated: Autopilot disengaged, switching to ALTCTL".to_string())
    );
}

#[test]
fn baro_off_the_height_comes_from_gps() {
    let mut ap = airborne_with_failure_injection(10.0);
    assert_eq!(
        inject(&mut ap, FailureUnit::Baro, FailureKind::Off),
        Outcome::Accepted
    );
    run(&mut ap, 20.0);
    let status = *ap.flight().sensing().unwrap().estimator.status();
    assert_eq!(status.height_ref, Some(crate::estimator::HeightSource::Gps));
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Loiter));
    let alt = -ap.truth().pos_ned.z;
    assert!((alt - 10.0).abs() < 1.5, "true height {alt} m");
}

#[test]
fn mag_off_the_heading_holds_and_its_uncertainty_grows() {
    let mut ap = airborne_with_failure_injection(10.0);
    let var0 = ap.flight().sensing().unwrap().estimator.yaw_variance();
    inject(&mut ap, FailureUnit::Mag, FailureKind::Off);
    run(&mut ap, 30.0);
    let sensing = ap.flight().sensing().unwrap();
    assert!(!sensing.estimator.status().mag_hdg_fused);
    let var = sensing.estimator.yaw_variance();
    assert!(var > 2.0 * var0, "yaw variance {var0} -> {var}");
    let (_, _, yaw_est) = ap.state().euler();
    let (_, _, yaw_true) = ap.truth().euler();
    assert!((yaw_est - yaw_true).abs() < 0.1, "{yaw_est} vs {yaw_true}");
    assert_eq!(ap.mode(), FlightMode::Auto(AutoMode::Loiter));
}

#[test]
fn gyro_or_accel_off_leaves_no_attitude_and_the_flight_is_terminated() {
    for unit in [FailureUnit::Gyro, FailureUnit::Accel] {
        let mut ap = airborne_with_failure_injection(10.0);
        ap.take_events();
        inject(&mut ap, unit, FailureKind::Off);
        run(&mut ap, 0.9);
        assert!(ap.armed(), "{unit:?}");
        assert!(run_until(&mut ap, 0.3, |a| !a.armed()), "{unit:?}");
        assert!(
            texts(&mut ap).contains(
                &"Failsafe activated: no attitude estimate, flight terminated".to_string()
            ),
            "{unit:?}"
        );
    }
}

#[test]
fn arming_is_refused_with_px4s_words_until_the_estimator_has_converged() {
    // A cold start: asked to arm every half second, the vehicle says why not until it can.
    let params = ParamSet {
        ekf2_en: 1,
        ..ParamSet::default()
    };
    let mut ap = Autopilot::new(params, zurich(), 0.0);
    let mut refusals: Vec<String> = Vec::new();
    while ap.command(Command::Arm { force: false }) != Outcome::Accepted {
        for t in texts(&mut ap) {
            assert!(t.starts_with("Preflight Fail: "), "{t}");
            if refusals.last() != Some(&t) {
                refusals.push(t);
            }
        }
        run(&mut ap, 0.5);
        assert!(ap.time_s() < 30.0, "{refusals:?}");
    }
    // Levelling, then EKF2_REQ_GPS_H (10 s) of good GPS, then PX4's second of probation.
    assert_eq!(
        refusals,
        [
            "Preflight Fail: ekf2 missing data",
            "Preflight Fail: Estimator not using GPS"
        ]
    );
    eprintln!(
        "cold start: armed at {:.1} s after {refusals:?}",
        ap.time_s()
    );
    assert!((10.0..13.0).contains(&ap.time_s()), "{} s", ap.time_s());
}
