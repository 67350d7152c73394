//! The actions flown on the simulated vehicle: orbit, region of interest, the mission's
//! landing, CONDITION_YAW in a mission, the motor test.

use super::*;
use crate::control::wrap_pi;
use crate::vehicle::mission::{self, YawChange};
use crate::vehicle::test_support::*;
use crate::vehicle::{FailureKind, FailureUnit};
use nalgebra::{Vector2, Vector3};

fn orbit_here(ap: &mut Autopilot, radius_m: f64, speed_mps: f64) -> Outcome {
    ap.command(super::super::Command::Orbit {
        radius_m: Some(radius_m),
        speed_mps: Some(speed_mps),
        yaw: None,
        center: TargetPoint::default(),
    })
}

/// Samples (distance from the centre, ground speed, altitude, heading error to the centre,
/// turning sense: +1 clockwise) over `seconds` once the orbit has settled.
fn orbit_figures(ap: &mut Autopilot, center: Vector2<f64>, seconds: f64) -> Vec<[f64; 5]> {
    let mut out = Vec::new();
    for _ in 0..(seconds / 0.1) as usize {
        run(ap, 0.1);
        let s = ap.state();
        let r = s.pos_ned.xy() - center;
        let v = s.vel_ned.xy();
        let to_center = (-r.y).atan2(-r.x);
        let sense = (r.x * v.y - r.y * v.x).signum();
        out.push([
            r.norm(),
            v.norm(),
            ap.alt_above_home_m(),
            wrap_pi(s.euler().2 - to_center).abs(),
            sense,
        ]);
    }
    out
}

#[test]
fn do_orbit_circles_at_the_asked_radius_and_speed_clockwise_for_a_positive_radius() {
    for radius in [10.0, -10.0] {
        let mut ap = airborne_at(10.0);
        let center = ap.state().pos_ned.xy();
        assert_eq!(orbit_here(&mut ap, radius, 2.0), Outcome::Accepted);
        assert_eq!(ap.mode(), FlightMode::Orbit);
        run(&mut ap, 40.0);
        let figures = orbit_figures(&mut ap, center, 20.0);
        for [dist, speed, alt, yaw_err, sense] in figures {
            assert!((dist - 10.0).abs() < 0.5, "radius {dist}");
            assert!((speed - 2.0).abs() < 0.2, "speed {speed}");
            assert!((alt - 10.0).abs() < 0.3, "altitude {alt}");
            assert!(yaw_err < 0.1, "front to the centre: {yaw_err}");
            assert_eq!(sense, radius.signum(), "the sense of turning");
        }
        let o = ap.orbit().expect("orbiting");
        assert_eq!(o.signed_radius_m(), radius);
    }
}

#[test]
fn orbit_is_refused_on_the_ground_and_left_for_another_mode() {
    let mut ap = autopilot();
    assert_eq!(
        orbit_here(&mut ap, 5.0, 1.0),
        Outcome::Denied(Refusal::OrbitNotFlying)
    );
    let mut ap = airborne_at(5.0);
    assert_eq!(orbit_here(&mut ap, 5.0, 1.0), Outcome::Accepted);
    assert!(ap.orbit().is_some());
    assert_eq!(
        ap.command(super::super::Command::SetMode(FlightMode::Auto(
            AutoMode::Loiter
        ))),
        Outcome::Accepted
    );
    assert!(ap.orbit().is_none(), "no orbit status outside ORBIT");
}

#[test]
fn a_region_of_interest_turns_the_holding_vehicle_toward_it_until_cleared() {
    let mut ap = airborne_at(10.0);
    let east = ap.local_frame().to_geo(&Vector3::new(0.0, 50.0, -10.0));
    assert_eq!(
        ap.command(super::super::Command::SetRoi(Some(east))),
        Outcome::Accepted
    );
    run(&mut ap, 8.0);
    let yaw = ap.state().euler().2;
    assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 0.05, "{yaw}");
    assert_eq!(
        ap.command(super::super::Command::SetRoi(None)),
        Outcome::Accepted
    );
    assert_eq!(ap.roi_ned(), None);
}

#[test]
fn do_land_start_jumps_to_the_missions_landing() {
    let mut ap = with_mission(vec![
        takeoff_item(5.0),
        waypoint_item(200.0, 0.0, 5.0),
        mission::MissionItem::LandStart,
        waypoint_item(0.0, 10.0, 5.0),
        land_item(),
    ]);
    assert_eq!(
        ap.command(super::super::Command::LandStart),
        Outcome::Denied(Refusal::LandStartNotFlying)
    );
    assert_eq!(
        ap.command(super::super::Command::StartMission { first: None }),
        Outcome::Accepted
    );
    assert!(run_until(&mut ap, 30.0, |a| a.mission().current() == 1
        && a.state().pos_ned.x > 5.0));
    assert_eq!(
        ap.command(super::super::Command::LandStart),
        Outcome::Accepted
    );
    assert_eq!(ap.mission().current(), 2);
    assert!(run_until(&mut ap, 90.0, |a| !a.armed()));
    // The landing's waypoint is reached within NAV_ACC_RAD; the land item lands there.
    let s = ap.state().pos_ned;
    let reach = ap.params().nav_acc_rad + 0.5;
    assert!((s.xy() - Vector2::new(0.0, 10.0)).norm() < reach, "{s}");
    let mut none = airborne_at(5.0);
    assert_eq!(
        none.command(super::super::Command::LandStart),
        Outcome::Denied(Refusal::LandStartNone)
    );
}

#[test]
fn condition_yaw_in_a_mission_turns_before_going_on_and_the_heading_is_kept() {
    let mut ap = with_mission(vec![
        takeoff_item(5.0),
        mission::MissionItem::ConditionYaw(YawChange::To(std::f64::consts::FRAC_PI_2)),
        mission::MissionItem::ConditionYaw(YawChange::By(-std::f64::consts::PI)),
        waypoint_item(20.0, 0.0, 5.0),
    ]);
    assert_eq!(
        ap.command(super::super::Command::StartMission { first: None }),
        Outcome::Accepted
    );
    assert!(run_until(&mut ap, 30.0, |a| a.mission().current() == 2));
    let yaw = ap.state().euler().2;
    let tol = ap.params().yaw_err.to_radians();
    assert!(
        (yaw - std::f64::consts::FRAC_PI_2).abs() <= tol + 1e-9,
        "{yaw}"
    );
    assert!(ap.state().pos_ned.xy().norm() < 0.5, "it turns where it is");
    assert!(run_until(&mut ap, 60.0, |a| a.mission().current() == 3));
    run(&mut ap, 10.0);
    let yaw = ap.state().euler().2;
    assert!(
        wrap_pi(yaw + std::f64::consts::FRAC_PI_2).abs() < 0.05,
        "{yaw}"
    );
}

#[test]
fn the_motor_test_spins_one_motor_disarmed_on_the_ground_for_its_time() {
    let mut ap = autopilot();
    let test = |motor, fraction| super::super::Command::MotorTest {
        motor,
        fraction,
        duration_s: 1.0,
    };
    assert_eq!(ap.command(test(1, Some(0.2))), Outcome::Accepted);
    run(&mut ap, 0.5);
    let max = ap.params().thrust_max;
    let m = ap.motor_commands();
    assert!((m[1] - 0.2 * max).abs() < 1e-9, "{m:?}");
    assert_eq!([m[0], m[2], m[3]], [ap.params().thrust_min; 3]);
    assert!(ap.truth().pos_ned.z.abs() < 1e-3, "one motor lifts nothing");
    run(&mut ap, 0.6);
    assert_eq!(ap.motor_commands()[1], ap.params().thrust_min, "timed out");
    assert_eq!(
        ap.command(test(4, Some(0.2))),
        Outcome::Denied(Refusal::MotorTestNoMotor(5))
    );
    assert_eq!(ap.command(test(0, Some(0.5))), Outcome::Accepted);
    assert_eq!(ap.command(test(0, None)), Outcome::Accepted);
    run(&mut ap, 0.1);
    assert_eq!(ap.motor_commands()[0], ap.params().thrust_min, "stopped");
    assert_eq!(
        ap.command(super::super::Command::Arm { force: false }),
        Outcome::Accepted
    );
    assert_eq!(
        ap.command(test(0, Some(0.2))),
        Outcome::Denied(Refusal::MotorTestArmed)
    );
    let mut off = autopilot();
    let mut p = off.params().clone();
    p.mot_test_en = 0;
    off.set_params(p);
    assert_eq!(
        off.command(test(0, Some(0.2))),
        Outcome::Denied(Refusal::MotorTestDisabled)
    );
}

#[test]
fn an_orbit_in_plate_assist_is_flown_with_the_plates_leaning_into_the_turn() {
    let mut ap = airborne_at(10.0);
    let assist = super::super::Command::SetPlates {
        ep1_m: None,
        ep2_m: None,
        mode: Some(crate::control::PlateMode::Assist),
    };
    assert_eq!(ap.command(assist), Outcome::Accepted);
    let center = ap.state().pos_ned.xy();
    assert_eq!(orbit_here(&mut ap, 10.0, 3.0), Outcome::Accepted);
    run(&mut ap, 40.0);
    let mut travel = 0.0f64;
    for [dist, speed, ..] in orbit_figures(&mut ap, center, 10.0) {
        assert!((dist - 10.0).abs() < 0.5, "radius {dist}");
        assert!((speed - 3.0).abs() < 0.3, "speed {speed}");
        travel = travel.max(ap.state().plate_pos_m.norm());
    }
    // 0.9 m/s² toward the centre needs a steady tilt, and assist moves the plates with it.
    assert!(travel > 0.005, "the plates took part: {travel} m");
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
        inject(&mut ap, FailureUnit::Gps, FailureKind::Garbage),
        Outcome::Unsupported
    );
    assert!(matches!(
        inject(&mut ap, FailureUnit::Motor(7), FailureKind::Off),
        Outcome::Denied(_)
    ));
    assert!(ap.failures().none());
}
