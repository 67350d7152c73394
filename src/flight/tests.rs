//! Closed-loop behaviour of the controller on the plant.

use super::*;
use crate::control::{Heading, Horizontal, PlateMode, PositionProfile, Vertical, wrap_pi};
use nalgebra::{Vector2, Vector3};

fn hovering(params: &ParamSet, alt_m: f64) -> FlightLoop {
    let mut fl = FlightLoop::new(params);
    fl.plant.place(Vector3::new(0.0, 0.0, -alt_m), 0.0);
    fl
}

fn paper_params() -> ParamSet {
    ParamSet {
        pos_profile: 1,
        ..ParamSet::default()
    }
}

/// Runs `seconds` of flight toward `sp`, returning the states seen at every step.
fn fly(fl: &mut FlightLoop, sp: &Setpoint, seconds: f64) -> Vec<PlantState> {
    let plates = PlateSetpoint::default();
    let n = (seconds / fl.dt_s()).round() as usize;
    (0..n)
        .map(|_| {
            fl.step(sp, &plates);
            *fl.state()
        })
        .collect()
}

#[test]
fn hover_holds_altitude_within_a_centimetre() {
    for params in [ParamSet::default(), paper_params()] {
        let mut fl = hovering(&params, 10.0);
        let sp = Setpoint::hold(Vector3::new(0.0, 0.0, -10.0), 0.0);
        let worst = fly(&mut fl, &sp, 30.0)
            .iter()
            .map(|s| (s.pos_ned.z + 10.0).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.01, "altitude error {worst} m");
    }
}

#[test]
fn hover_with_a_plate_extended_settles_level_and_in_place() {
    let mut fl = hovering(&ParamSet::default(), 10.0);
    let sp = Setpoint::hold(Vector3::new(0.0, 0.0, -10.0), 0.0);
    let plates = PlateSetpoint {
        mode: PlateMode::Manual,
        pos_m: [0.1, 0.0],
    };
    for _ in 0..60_000 {
        fl.step(&sp, &plates);
    }
    let s = fl.state();
    assert!((s.plate_pos_m[0] - 0.1).abs() < 1e-3);
    assert!(s.pos_ned.xy().norm() < 0.5, "{:?}", s.pos_ned);
}

fn overshoot_of_north_step(params: &ParamSet, step_m: f64, seconds: f64) -> (f64, f64) {
    let mut fl = hovering(params, 10.0);
    let sp = Setpoint::hold(Vector3::new(step_m, 0.0, -10.0), 0.0);
    let trace = fly(&mut fl, &sp, seconds);
    let peak = trace.iter().map(|s| s.pos_ned.x).fold(f64::MIN, f64::max);
    let last = trace.last().map(|s| s.pos_ned.x).unwrap_or_default();
    ((peak - step_m) / step_m, (last - step_m).abs())
}

#[test]
fn ten_metre_step_with_the_default_profile_overshoots_less_than_five_percent() {
    let (overshoot, final_err) = overshoot_of_north_step(&ParamSet::default(), 10.0, 20.0);
    assert!(overshoot < 0.05, "overshoot {:.1} %", overshoot * 100.0);
    assert!(final_err < 0.05, "final error {final_err} m");
}

#[test]
fn long_moves_overshoot_with_the_paper_profile_but_not_with_the_default() {
    let (paper, _) = overshoot_of_north_step(&paper_params(), 300.0, 60.0);
    let (limited, final_err) = overshoot_of_north_step(&ParamSet::default(), 300.0, 60.0);
    assert!(
        paper > 0.05,
        "paper profile overshoot {:.1} %",
        paper * 100.0
    );
    assert!(
        limited < 0.01,
        "default profile overshoot {:.2} %",
        limited * 100.0
    );
    assert!(final_err < 0.1);
}

#[test]
fn the_default_profile_cruises_near_the_speed_limit() {
    let params = ParamSet {
        xy_vel_max: 6.0,
        ..ParamSet::default()
    };
    let mut fl = hovering(&params, 10.0);
    let sp = Setpoint::hold(Vector3::new(0.0, 200.0, -10.0), 0.0);
    let top = fly(&mut fl, &sp, 30.0)
        .iter()
        .map(|s| s.vel_ned.xy().norm())
        .fold(0.0, f64::max);
    // The attitude loop's lag lets the speed pass the limit briefly, by a few per cent.
    assert!(top > 5.9 && top < 6.0 * 1.08, "top speed {top}");
}

#[test]
fn climb_rate_is_limited_on_a_big_altitude_step() {
    let mut fl = hovering(&ParamSet::default(), 10.0);
    let sp = Setpoint::hold(Vector3::new(0.0, 0.0, -60.0), 0.0);
    let trace = fly(&mut fl, &sp, 40.0);
    let top = trace.iter().map(|s| -s.vel_ned.z).fold(0.0, f64::max);
    assert!(top < 3.0 * 1.05, "climb rate {top}");
    let last = trace.last().map(|s| -s.pos_ned.z).unwrap_or_default();
    assert!((last - 60.0).abs() < 0.05, "altitude {last}");
}

#[test]
fn takeoff_from_the_ground_reaches_the_altitude_setpoint() {
    let mut fl = FlightLoop::new(&ParamSet::default());
    let sp = Setpoint::hold(Vector3::new(0.0, 0.0, -10.0), 0.0);
    let trace = fly(&mut fl, &sp, 15.0);
    let s = trace.last().copied().unwrap_or_else(|| *fl.state());
    assert!(
        !s.on_ground && (s.pos_ned.z + 10.0).abs() < 0.05,
        "{:?}",
        s.pos_ned
    );
}

#[test]
fn yaw_setpoint_is_reached_the_short_way_round() {
    let mut fl = hovering(&ParamSet::default(), 10.0);
    fl.plant.place(Vector3::new(0.0, 0.0, -10.0), 3.0);
    let mut sp = Setpoint::hold(Vector3::new(0.0, 0.0, -10.0), -3.0);
    sp.heading = Heading::Angle(-3.0);
    let trace = fly(&mut fl, &sp, 10.0);
    // From +3 to −3 rad the short way is through ±π: |yaw| never drops below 3.
    assert!(trace.iter().all(|s| s.euler().2.abs() > 2.9));
    let yaw = trace.last().map(|s| s.euler().2).unwrap_or_default();
    assert!(wrap_pi(yaw + 3.0).abs() < 0.01, "yaw {yaw}");
}

/// The paper's cascade written out from the spec, for one step from rest.
fn paper_cascade(
    cfg: &ControllerConfig,
    m: &Measured,
    target_ne: Vector2<f64>,
    alt_d: f64,
    yaw_d: f64,
    dt: f64,
) -> [f64; 4] {
    let [roll, pitch, yaw] = [m.euler_rad.x, m.euler_rad.y, m.euler_rad.z];
    let pid = |g: crate::control::Gains, e: f64, de: f64| g.p * e + g.i * e * dt + g.d * de;
    let a_n = pid(cfg.xy, target_ne.x - m.pos_ned.x, -m.vel_ned.x);
    let a_e = pid(cfg.xy, target_ne.y - m.pos_ned.y, -m.vel_ned.y);
    let g = cfg.gravity_mps2;
    let theta_d = (-(a_n * yaw.cos() + a_e * yaw.sin()) / g).clamp(-0.6, 0.6);
    let phi_d = ((-a_n * yaw.sin() + a_e * yaw.cos()) / g).clamp(-0.6, 0.6);
    let u1 = cfg.mass_kg * g / (4.0 * roll.cos() * pitch.cos())
        + pid(cfg.alt, alt_d + m.pos_ned.z, m.vel_ned.z);
    let u2 = pid(cfg.roll, phi_d - roll, -m.omega_frd.x);
    let u3 = pid(cfg.pitch, theta_d - pitch, -m.omega_frd.y);
    let u4 = pid(cfg.yaw, wrap_pi(yaw_d - yaw), -m.omega_frd.z);
    [u1 + u3 - u4, u1 - u2 + u4, u1 - u3 - u4, u1 + u2 + u4].map(|t| t.clamp(0.0, 12.0))
}

#[test]
fn the_paper_profile_is_the_pure_cascade() {
    let cfg = ControllerConfig::from_params(&paper_params());
    assert_eq!(cfg.profile, PositionProfile::Paper);
    let cases = [
        (
            Vector3::new(1.0, -2.0, -9.0),
            Vector3::new(0.3, 0.1, -0.2),
            Vector3::new(0.05, -0.1, 0.4),
        ),
        (
            Vector3::new(-4.0, 0.5, -11.0),
            Vector3::new(-1.0, 0.4, 0.3),
            Vector3::new(-0.2, 0.15, -2.0),
        ),
        (
            Vector3::new(0.0, 0.0, -10.0),
            Vector3::zeros(),
            Vector3::new(0.0, 0.0, 3.1),
        ),
    ];
    for (pos, vel, euler) in cases {
        let m = Measured {
            pos_ned: pos,
            vel_ned: vel,
            euler_rad: euler,
            yaw_sin_cos: euler.z.sin_cos(),
            tilt_cos: euler.x.cos() * euler.y.cos(),
            omega_frd: Vector3::new(0.2, -0.3, 0.1),
            plate_pos_m: Vector2::zeros(),
            plate_vel_mps: Vector2::zeros(),
        };
        let target = Vector2::new(2.0, 1.0);
        let sp = Setpoint {
            horizontal: Horizontal::Position {
                ne_m: target,
                vel_ff_mps: Vector2::zeros(),
            },
            vertical: Vertical::Altitude {
                alt_m: 10.0,
                climb_ff_mps: 0.0,
            },
            heading: Heading::Angle(-3.0),
            speed_limit_mps: None,
            climb_limit_mps: None,
        };
        let mut c = Controller::new(cfg.clone());
        let out = c.update(&sp, &PlateSetpoint::default(), &m, 1e-3);
        let expected = paper_cascade(&cfg, &m, target, 10.0, -3.0, 1e-3);
        for i in 0..4 {
            assert!(
                (out.thrust_cmd_n[i] - expected[i]).abs() < 1e-12,
                "{:?} vs {expected:?}",
                out.thrust_cmd_n
            );
        }
    }
}
