//! The calibrations' tests: their texts, offsets, retries and refusals.

use super::*;

fn at_rest(time_s: f64, gyro: Vector3<f64>) -> Input {
    Input {
        time_s,
        raw_gyro: Some(gyro),
        accel: Some(Vector3::new(0.0, 0.0, -ONE_G)),
        attitude_updated: true,
        attitude: UnitQuaternion::identity(),
        board_offset_deg: (0.0, 0.0),
        has_sensors: true,
    }
}

/// Runs `kind` at 250 Hz with `input` for up to `max_s`, returning every effect.
fn run(kind: CalibrationKind, max_s: f64, input: impl Fn(f64) -> Input) -> Vec<Effect> {
    let mut out = Vec::new();
    let mut cal = Calibration::start(kind, &input(0.0), &mut out);
    let mut t = 0.0;
    while t < max_s {
        t += 0.004;
        if !cal.step(&input(t), &mut out) {
            break;
        }
    }
    out
}

fn texts(effects: &[Effect]) -> Vec<&str> {
    effects
        .iter()
        .filter_map(|e| match e {
            Effect::Say(_, s) => Some(s.as_str()),
            _ => None,
        })
        .collect()
}

#[test]
fn gyro_calibration_averages_the_resting_gyro_into_its_offsets_with_px4s_messages() {
    let bias = Vector3::new(0.01, -0.02, 0.003);
    let out = run(CalibrationKind::Gyro, 10.0, |t| at_rest(t, bias));
    let t = texts(&out);
    assert_eq!(t[0], "[cal] calibration started: 2 gyro");
    assert_eq!(t[1], "[cal] progress <0>");
    assert!(t.contains(&"[cal] progress <50>"));
    assert_eq!(t[t.len() - 2], "[cal] progress <100>");
    assert_eq!(t[t.len() - 1], "[cal] calibration done: gyro");
    let offsets = out.iter().find_map(|e| match e {
        Effect::GyroOffsets(o) => Some(*o),
        _ => None,
    });
    assert!((offsets.unwrap() - bias).norm() < 1e-12);
}

#[test]
fn gyro_calibration_retries_while_the_vehicle_turns() {
    // A turn in the last samples: their median is far from the mean.
    let out = run(CalibrationKind::Gyro, 1.5, |t| {
        let turning = (t % 1.0) > 0.95;
        at_rest(t, Vector3::new(if turning { 0.5 } else { 0.0 }, 0.0, 0.0))
    });
    assert!(texts(&out).contains(&"motion, retrying.."));
    assert!(!out.iter().any(|e| matches!(e, Effect::GyroOffsets(_))));
}

#[test]
fn level_calibration_takes_the_resting_tilt_as_the_board_offsets() {
    let tilt = UnitQuaternion::from_euler_angles(0.01, -0.02, 1.0);
    let out = run(CalibrationKind::Level, 5.0, |t| Input {
        attitude: tilt,
        ..at_rest(t, Vector3::zeros())
    });
    let t = texts(&out);
    assert_eq!(t[0], "[cal] calibration started: 2 level");
    assert_eq!(t[t.len() - 1], "[cal] calibration done: level");
    let Some(Effect::BoardOffsets {
        roll_deg,
        pitch_deg,
    }) = out
        .iter()
        .find(|e| matches!(e, Effect::BoardOffsets { .. }))
    else {
        panic!("no offsets: {out:?}");
    };
    assert!((roll_deg - 0.01f64.to_degrees()).abs() < 1e-9);
    assert!((pitch_deg - (-0.02f64).to_degrees()).abs() < 1e-9);
}

#[test]
fn accelerometer_calibration_measures_the_down_side_then_times_out_as_px4_sitl() {
    let out = run(CalibrationKind::Accel, 120.0, |t| {
        at_rest(t, Vector3::zeros())
    });
    let t = texts(&out);
    assert_eq!(t[0], "[cal] calibration started: 2 accel");
    assert!(t.contains(&"[cal] pending: back front left right up down"));
    assert!(t.contains(&"[cal] down orientation detected"));
    assert!(t.contains(&"[cal] down side done, rotate to a different side"));
    let already = t
        .iter()
        .filter(|s| **s == "[cal] down side already completed")
        .count();
    assert_eq!(already, 5);
    assert_eq!(
        t[t.len() - 1],
        "[cal] calibration failed: timeout: no motion"
    );
}

#[test]
fn magnetometer_calibration_fails_for_want_of_a_rotation_as_px4_sitl() {
    let out = run(CalibrationKind::Mag, 120.0, |t| {
        at_rest(t, Vector3::zeros())
    });
    let t = texts(&out);
    assert_eq!(t[0], "[cal] calibration started: 2 mag");
    assert!(t.contains(&"[cal] Continue rotation for down 7.0 s"));
    assert_eq!(
        t[t.len() - 2],
        "Failed: This calibration requires rotation."
    );
    assert_eq!(t[t.len() - 1], "[cal] calibration failed: mag");
}

#[test]
fn a_cancelled_calibration_says_so_and_then_fails() {
    let mut out = Vec::new();
    let mut cal = Calibration::start(
        CalibrationKind::Gyro,
        &at_rest(0.0, Vector3::zeros()),
        &mut out,
    );
    assert!(cal.cancellable());
    cal.cancel(0.1, &mut out);
    let t = texts(&out);
    assert_eq!(
        &t[1..],
        [
            "[cal] calibration cancelled",
            "[cal] calibration failed: gyro"
        ]
    );
    assert!(!cal.cancellable());
    assert!(cal.step(&at_rest(0.2, Vector3::zeros()), &mut out));
    assert!(!cal.step(&at_rest(1.0, Vector3::zeros()), &mut out));
}
