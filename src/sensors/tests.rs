use super::*;
use crate::params::ParamSet;
use nalgebra::Vector3;

const HOME: Home = Home {
    lat_deg: 47.397742,
    lon_deg: 8.545594,
    alt_amsl_m: 488.0,
};

/// Mean and standard deviation of `xs`.
fn stats(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

fn within(measured: f64, expected: f64, rel: f64) -> bool {
    (measured - expected).abs() <= rel * expected.abs()
}

/// A truth that moves (a circle, climbing, turning), so that every sensor sees change.
fn moving(t: f64) -> Truth {
    let w = 0.5;
    Truth {
        time_s: t,
        pos_ned: Vector3::new(5.0 * (w * t).cos(), 5.0 * (w * t).sin(), -1.0 - 0.1 * t),
        vel_ned: Vector3::new(-2.5 * (w * t).sin(), 2.5 * (w * t).cos(), -0.1),
        accel_ned: Vector3::new(-1.25 * (w * t).cos(), -1.25 * (w * t).sin(), 0.0),
        attitude: UnitQuaternion::from_euler_angles(0.1, -0.05, w * t),
        omega_frd: Vector3::new(0.0, 0.0, w),
    }
}

/// Every sample of `sensors` over `seconds` of `truth`, stepped at 1 kHz.
fn run(sensors: &mut Sensors, seconds: f64, truth: impl Fn(f64) -> Truth) -> Vec<Samples> {
    let steps = (seconds * 1000.0) as usize;
    (0..=steps)
        .map(|k| sensors.step(&truth(k as f64 * 1e-3)))
        .collect()
}

/// The IMU's samples at rest over `seconds`, one per IMU period.
fn imu_at_rest(params: &ParamSet, seconds: f64) -> Vec<ImuSample> {
    let mut imu = Imu::new(params, params.seed as u64);
    let period_us = (1e6 / f64::from(params.sim_imu_rate)) as u64;
    let n = (seconds * f64::from(params.sim_imu_rate)) as u64;
    let rest = Truth::at_rest(0.0, Vector3::zeros(), 0.0);
    (0..n)
        .filter_map(|k| imu.step(&rest, k * period_us))
        .collect()
}

#[test]
fn the_same_seed_gives_the_same_samples_bit_for_bit_and_another_seed_others() {
    let params = ParamSet::default();
    let a = run(&mut Sensors::new(&params, HOME), 20.0, moving);
    let b = run(&mut Sensors::new(&params, HOME), 20.0, moving);
    // Debug prints every f64 to the shortest string that round-trips, so equal text is
    // equal bits.
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    let other = ParamSet {
        seed: 2,
        ..params.clone()
    };
    let c = run(&mut Sensors::new(&other, HOME), 20.0, moving);
    assert_ne!(format!("{a:?}"), format!("{c:?}"));
}

#[test]
fn each_sensor_samples_at_its_rate() {
    let params = ParamSet::default();
    let samples = run(&mut Sensors::new(&params, HOME), 10.0, moving);
    let count = |f: fn(&Samples) -> bool| samples.iter().filter(|s| f(s)).count();
    // Ten seconds and the sample at time zero.
    assert_eq!(count(|s| s.imu.is_some()), 2501);
    assert_eq!(count(|s| s.baro.is_some()), 201);
    assert_eq!(count(|s| s.mag.is_some()), 501);
    assert_eq!(count(|s| s.gps.is_some()), 81);
}

#[test]
fn gyro_and_accel_white_noise_match_their_densities() {
    let params = ParamSet::default();
    let samples = imu_at_rest(&params, 400.0);
    let rate = f64::from(params.sim_imu_rate);
    for axis in 0..3 {
        let g: Vec<f64> = samples
            .iter()
            .map(|s| s.gyro_rad_s.unwrap()[axis])
            .collect();
        let a: Vec<f64> = samples
            .iter()
            .map(|s| s.accel_m_s2.unwrap()[axis])
            .collect();
        // Differences of successive samples: the white noise's √2 times, the biases'
        // wandering (which over 400 s is as large as the accelerometer's noise) gone.
        let diff = |x: &[f64]| {
            x.windows(2)
                .map(|w| (w[1] - w[0]) / 2f64.sqrt())
                .collect::<Vec<_>>()
        };
        let (_, g_std) = stats(&diff(&g));
        let (_, a_std) = stats(&diff(&a));
        let (g_exp, a_exp) = (
            params.sim_gyr_noise * rate.sqrt(),
            params.sim_acc_noise * rate.sqrt(),
        );
        assert!(
            within(g_std, g_exp, 0.1),
            "gyro axis {axis}: {g_std} against {g_exp}"
        );
        assert!(
            within(a_std, a_exp, 0.1),
            "accel axis {axis}: {a_std} against {a_exp}"
        );
    }
}

/// The Allan deviation of `xs` (sampled every `dt_s`) at `tau_s`, non-overlapping clusters.
fn allan_deviation(xs: &[f64], dt_s: f64, tau_s: f64) -> f64 {
    let m = (tau_s / dt_s).round() as usize;
    let means: Vec<f64> = xs
        .chunks_exact(m)
        .map(|c| c.iter().sum::<f64>() / m as f64)
        .collect();
    let sum: f64 = means.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum();
    (0.5 * sum / (means.len() - 1) as f64).sqrt()
}

#[test]
fn gyro_allan_deviation_at_one_second_is_its_noise_density() {
    let params = ParamSet::default();
    let samples = imu_at_rest(&params, 2000.0);
    let dt = 1.0 / f64::from(params.sim_imu_rate);
    for axis in 0..3 {
        let g: Vec<f64> = samples
            .iter()
            .map(|s| s.gyro_rad_s.unwrap()[axis])
            .collect();
        let adev = allan_deviation(&g, dt, 1.0);
        assert!(
            within(adev, params.sim_gyr_noise, 0.1),
            "axis {axis}: σ(1 s) = {adev:.4e} against N = {:.4e}",
            params.sim_gyr_noise
        );
        // At 10 s the white noise has fallen by √10 and the bias random walk K has risen as
        // K·√(τ/3): σ² = N²/τ + K²·τ/3.
        let adev10 = allan_deviation(&g, dt, 10.0);
        let (n, k) = (params.sim_gyr_noise, params.sim_gyr_rw);
        let expected = (n * n / 10.0 + k * k * 10.0 / 3.0).sqrt();
        assert!(
            within(adev10, expected, 0.15),
            "axis {axis}: σ(10 s) = {adev10:.3e} against {expected:.3e}"
        );
    }
}

#[test]
fn turn_on_biases_spread_as_their_parameter_across_seeds() {
    // Gazebo classic's iris figures (the default is none, as PX4's gz x500).
    let base = ParamSet {
        sim_gyr_bias_on: 8.7e-3,
        sim_acc_bias_on: 0.196,
        ..ParamSet::default()
    };
    let (mut gyro, mut accel) = (Vec::new(), Vec::new());
    for seed in 0..400 {
        let imu = Imu::new(&base, seed);
        gyro.extend(imu.gyro_bias().iter());
        accel.extend(imu.accel_bias().iter());
    }
    let (g_mean, g_std) = stats(&gyro);
    let (_, a_std) = stats(&accel);
    assert!(g_mean.abs() < 0.1 * base.sim_gyr_bias_on);
    assert!(within(g_std, base.sim_gyr_bias_on, 0.1), "gyro {g_std}");
    assert!(within(a_std, base.sim_acc_bias_on, 0.1), "accel {a_std}");
}

#[test]
fn a_pure_random_walk_bias_spreads_as_the_square_root_of_time() {
    // τ = 0: the bias is a random walk of K·√t; over many seeds its spread after 100 s.
    let params = ParamSet {
        sim_gyr_bias_tc: 0.0,
        sim_gyr_bias_on: 0.0,
        sim_imu_rate: 100,
        ..ParamSet::default()
    };
    let rest = Truth::at_rest(0.0, Vector3::zeros(), 0.0);
    let mut ends = Vec::new();
    for seed in 0..300 {
        let mut imu = Imu::new(&params, seed);
        for k in 0..10_000u64 {
            imu.step(&rest, k * 10_000);
        }
        ends.extend(imu.gyro_bias().iter());
    }
    let (_, std) = stats(&ends);
    let expected = params.sim_gyr_rw * 100f64.sqrt();
    assert!(
        within(std, expected, 0.1),
        "{std:.3e} against {expected:.3e}"
    );
}

#[test]
fn the_accelerometer_feels_gravity_at_rest_and_nothing_in_free_fall() {
    let params = ParamSet {
        sim_acc_bias_on: 0.0,
        sim_acc_rw: 0.0,
        ..ParamSet::default()
    };
    let mut imu = Imu::new(&params, 1);
    let level = Truth::at_rest(0.0, Vector3::zeros(), 0.7);
    let mean = |imu: &mut Imu, truth: &Truth| {
        let mut sum = Vector3::zeros();
        for k in 0..2500u64 {
            sum += imu.step(truth, k * 4000).unwrap().accel_m_s2.unwrap();
        }
        sum / 2500.0
    };
    let at_rest = mean(&mut imu, &level);
    assert!(
        (at_rest - Vector3::new(0.0, 0.0, -params.gravity)).norm() < 0.01,
        "{at_rest}"
    );
    let falling = Truth {
        accel_ned: Vector3::new(0.0, 0.0, params.gravity),
        attitude: UnitQuaternion::from_euler_angles(0.4, 0.2, 0.0),
        ..level
    };
    let mut imu = Imu::new(&params, 1);
    assert!(mean(&mut imu, &falling).norm() < 0.01);
}

#[test]
fn the_barometer_reads_isa_pressure_with_its_noise_offset_and_drift() {
    assert!((isa_pressure_pa(0.0) - 101_325.0).abs() < 1e-9);
    for h in [-100.0, 0.0, 488.0, 3000.0] {
        assert!((isa_altitude_m(isa_pressure_pa(h)) - h).abs() < 1e-6);
    }
    let params = ParamSet {
        sim_baro_off_p: 50.0,
        ..ParamSet::default()
    };
    let mut baro = Baro::new(&params, HOME, 3);
    let at_10m = Truth::at_rest(0.0, Vector3::new(0.0, 0.0, -10.0), 0.0);
    let p: Vec<f64> = (0..20_000u64)
        .filter_map(|k| baro.step(&at_10m, k * 50_000))
        .map(|s| s.pressure_pa)
        .collect();
    let (mean, std) = stats(&p);
    let expected = isa_pressure_pa(HOME.alt_amsl_m + 10.0) + 50.0;
    assert!((mean - expected).abs() < 0.05, "{mean} against {expected}");
    assert!(within(std, params.sim_baro_noise, 0.1), "{std}");
    // A drift of 1 Pa/s is 100 Pa after 100 s.
    let drifting = ParamSet {
        sim_baro_drift: 1.0,
        sim_baro_noise: 0.0,
        ..ParamSet::default()
    };
    let mut baro = Baro::new(&drifting, HOME, 3);
    let p0 = baro.step(&at_10m, 0).unwrap().pressure_pa;
    let p100 = baro.step(&at_10m, 100_000_000).unwrap().pressure_pa;
    assert!((p100 - p0 - 100.0).abs() < 1e-6);
}

#[test]
fn the_magnetometer_reads_the_earth_field_in_the_body_frame_with_its_noise() {
    let params = ParamSet::default();
    let field = earth_field_ned(params.sim_mag_decl, params.sim_mag_incl, params.sim_mag_str);
    assert!((field.norm() - params.sim_mag_str).abs() < 1e-12);
    assert!((field.y.atan2(field.x).to_degrees() - params.sim_mag_decl).abs() < 1e-9);
    let mut mag = Mag::new(&params, 4);
    // Heading east: the north component lands on the body's −y axis.
    let east = Truth::at_rest(0.0, Vector3::zeros(), std::f64::consts::FRAC_PI_2);
    let s: Vec<Vector3<f64>> = (0..50_000u64)
        .filter_map(|k| mag.step(&east, k * 20_000))
        .map(|s| s.field_gauss)
        .collect();
    let expected = Vector3::new(field.y, -field.x, field.z);
    let noise = [
        params.sim_mag_noise,
        params.sim_mag_noise,
        params.sim_mag_noise_z,
    ];
    for axis in 0..3 {
        let (mean, std) = stats(&s.iter().map(|v| v[axis]).collect::<Vec<_>>());
        assert!((mean - expected[axis]).abs() < 1e-3, "axis {axis}: {mean}");
        assert!(within(std, noise[axis], 0.1), "axis {axis}: {std}");
    }
}

/// `seconds` of GPS samples at rest at `pos`, as NED offsets and velocities.
fn gps_at_rest(
    params: &ParamSet,
    seconds: f64,
    pos: Vector3<f64>,
) -> Vec<(Vector3<f64>, GpsSample)> {
    let mut gps = Gps::new(params, HOME, 5);
    let truth = Truth::at_rest(0.0, pos, 0.0);
    (0..(seconds * 1000.0) as u64)
        .filter_map(|k| gps.step(&truth, k * 1000))
        .map(|s| (HOME.to_ned(s.lat_deg, s.lon_deg, s.alt_amsl_m), s))
        .collect()
}

#[test]
fn gps_noise_matches_its_parameters_and_its_fix_reports_pxs_figures() {
    let params = ParamSet::default();
    let pos = Vector3::new(30.0, -20.0, -10.0);
    let samples = gps_at_rest(&params, 10_000.0, pos);
    let p_std = [
        params.sim_gps_p_noise,
        params.sim_gps_p_noise,
        params.sim_gps_pz_noise,
    ];
    let v_std = [
        params.sim_gps_v_noise,
        params.sim_gps_v_noise,
        params.sim_gps_vz_noise,
    ];
    for axis in 0..3 {
        let (p_mean, p) = stats(&samples.iter().map(|(n, _)| n[axis]).collect::<Vec<_>>());
        let (_, v) = stats(
            &samples
                .iter()
                .map(|(_, s)| s.vel_ned[axis])
                .collect::<Vec<_>>(),
        );
        assert!((p_mean - pos[axis]).abs() < 0.01, "axis {axis}: {p_mean}");
        assert!(within(p, p_std[axis], 0.1), "position axis {axis}: {p}");
        assert!(within(v, v_std[axis], 0.1), "velocity axis {axis}: {v}");
    }
    let s = samples[0].1;
    assert_eq!((s.fix_type, s.satellites_used), (FixType::Fix3D, 10));
    assert_eq!((s.eph_m, s.epv_m), (params.sim_gps_eph, params.sim_gps_epv));
    // Three satellites: no fix, and accuracies of 100 m.
    let few = ParamSet {
        sim_gps_used: 3,
        ..params
    };
    let s = gps_at_rest(&few, 1.0, pos)[0].1;
    assert_eq!(
        (s.fix_type, s.satellites_used, s.eph_m),
        (FixType::NoFix, 3, 100.0)
    );
}

#[test]
fn gps_latency_delivers_each_fix_that_long_after_the_instant_it_describes() {
    let params = ParamSet {
        sim_gps_delay: 200,
        ..ParamSet::default()
    };
    let mut gps = Gps::new(&params, HOME, 5);
    let mut arrivals = Vec::new();
    for k in 0..5000u64 {
        let now = k * 1000;
        if let Some(s) = gps.step(&moving(now as f64 * 1e-6), now) {
            arrivals.push((now, s.time_us));
        }
    }
    assert!(arrivals.len() >= 38);
    assert!(
        arrivals.iter().all(|(at, of)| at - of == 200_000),
        "{arrivals:?}"
    );
}

#[test]
fn off_and_stuck_fail_each_sensor_and_ok_restores_it() {
    let params = ParamSet::default();
    let mut sensors = Sensors::new(&params, HOME);
    let mut t = 0.0;
    let mut steps = |sensors: &mut Sensors, seconds: f64| {
        let out: Vec<Samples> = (0..(seconds * 1000.0) as usize)
            .map(|_| {
                t += 1e-3;
                sensors.step(&moving(t))
            })
            .collect();
        out
    };
    steps(&mut sensors, 1.0);
    for unit in [Unit::Gyro, Unit::Accel, Unit::Mag, Unit::Baro, Unit::Gps] {
        sensors.set_failure(unit, Failure::Off).unwrap();
        assert_eq!(sensors.failure(unit), Failure::Off);
    }
    // Everything off: not one sample.
    let off = steps(&mut sensors, 1.0);
    assert!(off.iter().all(|s| *s == Samples::default()));
    for unit in [Unit::Gyro, Unit::Accel, Unit::Mag, Unit::Baro, Unit::Gps] {
        sensors.set_failure(unit, Failure::Stuck).unwrap();
    }
    // Stuck: the same values again and again, whatever the vehicle does.
    let stuck = steps(&mut sensors, 1.0);
    let imu: Vec<_> = stuck.iter().filter_map(|s| s.imu).collect();
    assert!(
        imu.windows(2)
            .all(|w| w[0].gyro_rad_s == w[1].gyro_rad_s && w[0].accel_m_s2 == w[1].accel_m_s2)
    );
    let baro: Vec<_> = stuck.iter().filter_map(|s| s.baro).collect();
    assert!(
        !baro.is_empty()
            && baro
                .windows(2)
                .all(|w| w[0].pressure_pa == w[1].pressure_pa)
    );
    let mag: Vec<_> = stuck.iter().filter_map(|s| s.mag).collect();
    assert!(!mag.is_empty() && mag.windows(2).all(|w| w[0].field_gauss == w[1].field_gauss));
    let gps: Vec<_> = stuck.iter().filter_map(|s| s.gps).collect();
    assert!(
        !gps.is_empty()
            && gps
                .windows(2)
                .all(|w| w[0].lat_deg == w[1].lat_deg && w[0].time_us < w[1].time_us)
    );
    for unit in [Unit::Gyro, Unit::Accel, Unit::Mag, Unit::Baro, Unit::Gps] {
        sensors.set_failure(unit, Failure::Ok).unwrap();
    }
    let ok = steps(&mut sensors, 1.0);
    let imu: Vec<_> = ok.iter().filter_map(|s| s.imu).collect();
    assert_eq!(imu.len(), 250);
    assert!(imu.windows(2).all(|w| w[0].gyro_rad_s != w[1].gyro_rad_s));
    assert_eq!(ok.iter().filter(|s| s.gps.is_some()).count(), 8);
}

#[test]
fn failures_px4_does_not_simulate_are_refused_and_change_nothing() {
    let mut sensors = Sensors::new(&ParamSet::default(), HOME);
    for unit in [Unit::Gyro, Unit::Accel, Unit::Mag, Unit::Baro] {
        for f in [
            Failure::Garbage,
            Failure::Wrong,
            Failure::Slow,
            Failure::Delayed,
            Failure::Drift,
        ] {
            assert_eq!(
                sensors.set_failure(unit, f),
                Err(Unsupported { unit, failure: f })
            );
            assert_eq!(sensors.failure(unit), Failure::Ok);
        }
    }
    for f in [
        Failure::Garbage,
        Failure::Slow,
        Failure::Delayed,
        Failure::Intermittent,
    ] {
        assert!(sensors.set_failure(Unit::Gps, f).is_err());
    }
}

#[test]
fn a_wrong_gps_is_a_degree_and_a_hundred_metres_off_and_a_drifting_one_walks_away() {
    let params = ParamSet::default();
    let pos = Vector3::new(0.0, 0.0, -10.0);
    let truth = Truth::at_rest(0.0, pos, 0.0);
    let mut gps = Gps::new(&params, HOME, 5);
    gps.set_failure(Failure::Wrong).unwrap();
    let s = gps.step(&truth, 0).unwrap();
    assert!((s.lat_deg - HOME.lat_deg - 1.0).abs() < 1e-5);
    assert!((s.lon_deg - HOME.lon_deg - 1.0).abs() < 1e-5);
    assert!((s.alt_amsl_m - (HOME.alt_amsl_m + 110.0)).abs() < 0.5);
    assert!((s.vel_ned - Vector3::new(5.0, -8.0, 2.0)).norm() < 0.2);
    // Drift flying north at 2 m/s: the fix runs 10 % ahead and turns 0.1 rad to the left, so
    // after 10 s it is 2 m ahead of the vehicle and 2 m to its west.
    let mut gps = Gps::new(&params, HOME, 5);
    gps.set_failure(Failure::Drift).unwrap();
    let flying = |t: f64| Truth {
        time_s: t,
        pos_ned: Vector3::new(2.0 * t, 0.0, -10.0),
        vel_ned: Vector3::new(2.0, 0.0, 0.0),
        ..truth
    };
    let mut last = None;
    for k in 0..10_000u64 {
        if let Some(s) = gps.step(&flying(k as f64 * 1e-3), k * 1000) {
            last = Some((k as f64 * 1e-3, s));
        }
    }
    let (t, s) = last.unwrap();
    let off = HOME.to_ned(s.lat_deg, s.lon_deg, s.alt_amsl_m) - flying(t).pos_ned;
    assert!(
        (off.x - 0.2 * t).abs() < 0.3 && (off.y + 0.2 * t).abs() < 0.3,
        "{off} after {t} s"
    );
    // OK ends it: back at the truth.
    gps.set_failure(Failure::Ok).unwrap();
    let s = gps.step(&truth, 10_000_000).unwrap();
    assert!((HOME.to_ned(s.lat_deg, s.lon_deg, s.alt_amsl_m) - pos).norm() < 0.3);
}

#[test]
fn home_projection_round_trips() {
    for ned in [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1234.5, -987.6, -55.0),
    ] {
        let (lat, lon, alt) = HOME.to_geo(&ned);
        assert!((HOME.to_ned(lat, lon, alt) - ned).norm() < 1e-6);
    }
}
