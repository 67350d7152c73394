//! The estimator flown beside the real plant: the flight loop flies on the truth, the
//! sensors sample it, and the estimate is compared with it.

use super::*;
use crate::control::{PlateMode, PlateSetpoint, Setpoint};
use crate::flight::FlightLoop;
use crate::sensors::{Failure, Sensors, Truth, Unit};
use nalgebra::Vector3;

const HOME: Home = Home {
    lat_deg: 47.397742,
    lon_deg: 8.545594,
    alt_amsl_m: 488.0,
};

const PLATES: PlateSetpoint = PlateSetpoint {
    mode: PlateMode::Manual,
    pos_m: [0.0, 0.0],
};

/// The errors of one step: attitude (angle between the rotations, rad), position and
/// velocity (norms, m and m/s), heading (rad).
#[derive(Clone, Copy, Debug)]
struct Errors {
    att: f64,
    pos: f64,
    vel: f64,
    yaw: f64,
    hgt: f64,
    dpos: Vector3<f64>,
    dvel: Vector3<f64>,
}

struct Rig {
    fl: FlightLoop,
    sensors: Sensors,
    ekf: Estimator,
}

impl Rig {
    fn new(params: &ParamSet) -> Rig {
        Rig {
            fl: FlightLoop::new(params),
            sensors: Sensors::new(params, HOME),
            ekf: Estimator::new(params, HOME),
        }
    }

    fn truth(&self) -> Truth {
        Truth::from(self.fl.state())
    }

    fn time_s(&self) -> f64 {
        self.fl.state().time_s
    }

    /// One step flying `sp` (`None`: idling on the ground), the sensors and the estimator
    /// after it.
    fn step(&mut self, sp: Option<&Setpoint>) -> Errors {
        match sp {
            Some(sp) => self.fl.step(sp, &PLATES),
            None => self.fl.step_idle(&PLATES),
        };
        let truth = self.truth();
        let samples = self.sensors.step(&truth);
        self.ekf.set_in_air(!crate::flight::down(self.fl.state()));
        self.ekf.update(&samples);
        self.errors(&truth)
    }

    fn errors(&self, truth: &Truth) -> Errors {
        let e = self.ekf.estimate();
        let (_, _, yaw_true) = truth.attitude.euler_angles();
        let (_, _, yaw_est) = e.attitude.euler_angles();
        Errors {
            att: e.attitude.angle_to(&truth.attitude),
            pos: (e.pos_ned - truth.pos_ned).norm(),
            vel: (e.vel_ned - truth.vel_ned).norm(),
            yaw: wrap_pi(yaw_est - yaw_true),
            hgt: (e.pos_ned.z - truth.pos_ned.z).abs(),
            dpos: e.pos_ned - truth.pos_ned,
            dvel: e.vel_ned - truth.vel_ned,
        }
    }

    /// `seconds` of flying `sp(t)` (t from now), the errors of every step.
    fn fly(&mut self, seconds: f64, sp: impl Fn(f64) -> Option<Setpoint>) -> Vec<Errors> {
        let t0 = self.time_s();
        let steps = (seconds * 1000.0).round() as usize;
        (0..steps)
            .map(|_| {
                let s = sp(self.time_s() - t0);
                self.step(s.as_ref())
            })
            .collect()
    }

    /// On the ground until the estimator has converged (at most 40 s); the time it took.
    fn converge_on_ground(&mut self) -> f64 {
        for _ in 0..40_000 {
            self.step(None);
            if self.ekf.status().converged() {
                return self.time_s();
            }
        }
        panic!("not converged in 40 s: {:?}", self.ekf.status());
    }

    /// Converged, then taken off to 10 m while turning through a full circle of heading
    /// (which is what lets the estimator tell the accelerometer's bias from its tilt), then
    /// settled for 20 s at heading north.
    fn airborne(params: &ParamSet) -> Rig {
        let mut rig = Rig::new(params);
        rig.converge_on_ground();
        let up = Vector3::new(0.0, 0.0, -10.0);
        rig.fly(32.0, |t| {
            let yaw = (t / 30.0).min(1.0) * std::f64::consts::TAU;
            Some(Setpoint::hold(up, wrap_pi(yaw)))
        });
        rig.fly(20.0, |_| Some(Setpoint::hold(up, 0.0)));
        rig
    }
}

fn rms(errors: &[Errors], f: impl Fn(&Errors) -> f64) -> f64 {
    (errors.iter().map(|e| f(e).powi(2)).sum::<f64>() / errors.len() as f64).sqrt()
}

fn hold_10m(_: f64) -> Option<Setpoint> {
    Some(Setpoint::hold(Vector3::new(0.0, 0.0, -10.0), 0.0))
}

#[test]
fn it_converges_from_a_level_start_at_rest() {
    let mut rig = Rig::new(&ParamSet::default());
    let t = rig.converge_on_ground();
    // GPS is used once it has passed its checks for EKF2_REQ_GPS_H (10 s), as in EKF2.
    assert!((10.0..12.0).contains(&t), "converged at {t:.2} s");
    let s = *rig.ekf.status();
    assert!(
        s.tilt_aligned && s.yaw_aligned && s.gps_fused && s.baro_hgt_fused && s.mag_hdg_fused,
        "{s:?}"
    );
    let e = rig.fly(5.0, |_| None);
    assert_eq!(rig.ekf.status().height_ref, Some(HeightSource::Gps));
    let last = e.last().unwrap();
    // At rest the accelerometer's bias cannot be told from a tilt: the attitude is good to
    // the turn-on bias over g (0.196 m/s² is 1.1°) and what that leaks into the heading.
    assert!(last.att.to_degrees() < 3.0, "{last:?}");
    assert!(last.pos < 0.5 && last.vel < 0.1, "{last:?}");
    eprintln!("converged at {t:.2} s; 5 s later {last:?}");
}

#[test]
fn in_a_hover_the_estimate_tracks_the_truth_within_pxs_figures() {
    let mut rig = Rig::airborne(&ParamSet::default());
    let e = rig.fly(60.0, hold_10m);
    let (att, pos, vel) = (
        rms(&e, |e| e.att).to_degrees(),
        rms(&e, |e| e.pos),
        rms(&e, |e| e.vel),
    );
    eprintln!("hover RMS: attitude {att:.3}°, position {pos:.3} m, velocity {vel:.3} m/s");
    let n = e.len() as f64;
    let mp = e.iter().map(|e| e.dpos).sum::<Vector3<f64>>() / n;
    let mv = e.iter().map(|e| e.dvel).sum::<Vector3<f64>>() / n;
    let sp = (e
        .iter()
        .map(|e| (e.dpos - mp).component_mul(&(e.dpos - mp)))
        .sum::<Vector3<f64>>()
        / n)
        .map(f64::sqrt);
    let sv = (e
        .iter()
        .map(|e| (e.dvel - mv).component_mul(&(e.dvel - mv)))
        .sum::<Vector3<f64>>()
        / n)
        .map(f64::sqrt);
    let (est, imu) = (rig.ekf.estimate(), &rig.sensors.imu);
    eprintln!(
        "accel bias: estimated {:?}, true {:?}; gyro bias: estimated {:?}, true {:?}",
        est.accel_bias,
        imu.accel_bias(),
        est.gyro_bias,
        imu.gyro_bias()
    );
    eprintln!(
        "hover mean pos err {mp:?} std {sp:?}; mean vel err {mv:?} std {sv:?}; status {:?}",
        rig.ekf.status()
    );
    assert!(
        att < 0.5 && pos < 0.5 && vel < 0.2,
        "attitude {att}°, position {pos} m, velocity {vel} m/s"
    );
}

#[test]
fn in_a_manoeuvre_the_estimate_tracks_the_truth_within_pxs_figures() {
    let mut rig = Rig::airborne(&ParamSet::default());
    // A circle of 8 m at 2 m/s, facing along the track, climbing and sinking 2 m.
    let (r, w) = (8.0, 0.25);
    let e = rig.fly(50.0, |t| {
        let a = w * t;
        let mut sp = Setpoint::hold(
            Vector3::new(
                r * a.sin(),
                r * (1.0 - a.cos()),
                -10.0 - 2.0 * (0.5 * a).sin(),
            ),
            wrap_pi(a),
        );
        sp.horizontal = crate::control::Horizontal::Position {
            ne_m: nalgebra::Vector2::new(r * a.sin(), r * (1.0 - a.cos())),
            vel_ff_mps: nalgebra::Vector2::new(r * w * a.cos(), r * w * a.sin()),
        };
        Some(sp)
    });
    let (att, pos, vel) = (
        rms(&e, |e| e.att).to_degrees(),
        rms(&e, |e| e.pos),
        rms(&e, |e| e.vel),
    );
    eprintln!("manoeuvre RMS: attitude {att:.3}°, position {pos:.3} m, velocity {vel:.3} m/s");
    assert!(
        att < 0.5 && pos < 0.5 && vel < 0.2,
        "attitude {att}°, position {pos} m, velocity {vel} m/s"
    );
}

#[test]
fn without_gps_the_position_drifts_and_with_it_back_it_resets_and_converges() {
    let mut rig = Rig::airborne(&ParamSet::default());
    let resets = rig.ekf.status().resets;
    let accuracy = rig.ekf.status().pos_horiz_accuracy_m;
    rig.sensors.set_failure(Unit::Gps, Failure::Off).unwrap();
    // The vehicle (flown on the truth) moves 15 m north; the estimate, on inertia alone
    // and then a held position, does not follow it.
    let there = Vector3::new(15.0, 0.0, -10.0);
    let e = rig.fly(30.0, |_| Some(Setpoint::hold(there, 0.0)));
    let s = *rig.ekf.status();
    assert!(
        !s.gps_fused && s.dead_reckoning && s.fake_pos_fused,
        "{s:?}"
    );
    assert_eq!(s.height_ref, Some(HeightSource::Baro));
    let drift = e.last().unwrap().pos;
    eprintln!("GPS off: {drift:.3} m off after 30 s");
    // A good IMU dead-reckons well for the first seconds; then the held position pulls the
    // estimate back from where the vehicle went.
    assert!(
        drift > 0.5,
        "the estimate followed the vehicle without GPS: {drift} m off"
    );
    assert!(
        s.pos_horiz_accuracy_m > 2.0 * accuracy,
        "{accuracy} m before: {s:?}"
    );
    rig.sensors.set_failure(Unit::Gps, Failure::Ok).unwrap();
    let e = rig.fly(10.0, |_| Some(Setpoint::hold(there, 0.0)));
    let s = *rig.ekf.status();
    assert!(s.gps_fused && !s.fake_pos_fused, "{s:?}");
    assert_eq!(s.resets.pos_horiz, resets.pos_horiz + 1);
    assert_eq!(s.resets.vel, resets.vel + 1);
    let after = rms(&e[5000..], |e| e.pos);
    assert!(after < 0.5, "not reconverged: {after} m RMS");
}

#[test]
fn without_the_barometer_the_height_comes_from_gps() {
    let params = ParamSet {
        ekf2_hgt_ref: 0,
        ..ParamSet::default()
    };
    let mut rig = Rig::airborne(&params);
    assert_eq!(rig.ekf.status().height_ref, Some(HeightSource::Baro));
    rig.sensors.set_failure(Unit::Baro, Failure::Off).unwrap();
    let e = rig.fly(30.0, |t| {
        Some(Setpoint::hold(
            Vector3::new(0.0, 0.0, -10.0 - (t / 3.0).min(5.0)),
            0.0,
        ))
    });
    let s = *rig.ekf.status();
    assert_eq!(s.height_ref, Some(HeightSource::Gps));
    assert!(s.gps_hgt_fused && !s.baro_hgt_fused, "{s:?}");
    let worst = e[2000..].iter().map(|e| e.hgt).fold(0.0, f64::max);
    assert!(worst < 0.5, "height lost with the barometer: {worst} m");
}

#[test]
fn without_the_magnetometer_the_heading_holds_then_degrades() {
    let mut rig = Rig::airborne(&ParamSet::default());
    let var0 = rig.ekf.yaw_variance();
    rig.sensors.set_failure(Unit::Mag, Failure::Off).unwrap();
    let e = rig.fly(10.0, hold_10m);
    assert!(!rig.ekf.status().mag_hdg_fused);
    let var10 = rig.ekf.yaw_variance();
    let held = e
        .iter()
        .map(|x| (x.yaw - e[0].yaw).abs())
        .fold(0.0, f64::max)
        .to_degrees();
    assert!(held < 1.0, "the heading moved {held}° in 10 s");
    rig.fly(110.0, hold_10m);
    let var120 = rig.ekf.yaw_variance();
    // Nothing observes the heading in a hover: its uncertainty only grows.
    assert!(var0 < var10 && var10 < var120, "{var0} {var10} {var120}");
    assert!(var120.sqrt() > 1.5 * var0.sqrt(), "{var0} {var120}");
}

#[test]
fn the_gate_rejects_an_outlier_and_leaves_the_estimate_alone() {
    let mut rig = Rig::airborne(&ParamSet::default());
    // Step until a GPS sample comes, and feed it 30 m off instead.
    loop {
        rig.fl
            .step(&Setpoint::hold(Vector3::new(0.0, 0.0, -10.0), 0.0), &PLATES);
        let truth = rig.truth();
        let mut samples = rig.sensors.step(&truth);
        if let Some(g) = &mut samples.gps {
            let before = rig.ekf.estimate().pos_ned;
            g.lat_deg += (30.0 / crate::sensors::EARTH_RADIUS_M).to_degrees();
            rig.ekf.update(&samples);
            let s = rig.ekf.status();
            assert!(s.test_ratios.pos_horiz > 1.0, "{s:?}");
            let moved = (rig.ekf.estimate().pos_ned - before).norm();
            assert!(moved < 0.05, "the outlier moved the estimate {moved} m");
            break;
        }
        rig.ekf.update(&samples);
    }
    // And the next, good, fixes pass the gate again.
    rig.fly(1.0, hold_10m);
    assert!(rig.ekf.status().test_ratios.pos_horiz < 1.0);
}

#[test]
fn the_same_seed_gives_the_same_estimate_bit_for_bit() {
    let run = || {
        let mut rig = Rig::new(&ParamSet::default());
        rig.fly(15.0, |t| {
            (t > 12.0).then(|| Setpoint::hold(Vector3::new(0.0, 0.0, -3.0), 0.0))
        });
        format!("{:?} {:?}", rig.ekf.estimate(), rig.ekf.status())
    };
    assert_eq!(run(), run());
}
