//! One flight-loop step of a hovering vehicle with the simulated sensors and the estimator:
//! the flight loop alone, with the sensors sampling it, and with the estimator fusing them.
//!
//! The estimator predicts every second IMU sample (8 ms) and fuses at the sensors' rates, so
//! its cost per step is amortised over the flight loop's 1 kHz; criterion's mean over many
//! steps is that amortised figure. The target for the whole vehicle is 500 ns a step.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use std::hint::black_box;
use svquad::control::{PlateMode, PlateSetpoint, Setpoint};
use svquad::estimator::Estimator;
use svquad::flight::FlightLoop;
use svquad::params::ParamSet;
use svquad::sensors::{Home, Sensors, Truth};

const HOME: Home = Home {
    lat_deg: 47.397742,
    lon_deg: 8.545594,
    alt_amsl_m: 488.0,
};

const PLATES: PlateSetpoint = PlateSetpoint {
    mode: PlateMode::Manual,
    pos_m: [0.0, 0.0],
};

/// A vehicle converged on the ground and then taken off to a 10 m hover, with its sensors
/// and estimator.
fn hovering() -> (FlightLoop, Sensors, Estimator, Setpoint) {
    let params = ParamSet::default();
    let mut fl = FlightLoop::new(&params);
    let mut sensors = Sensors::new(&params, HOME);
    let mut ekf = Estimator::new(&params, HOME);
    let sp = Setpoint::hold(Vector3::new(0.0, 0.0, -10.0), 0.0);
    for k in 0..40_000 {
        if k < 12_000 {
            fl.step_idle(&PLATES);
        } else {
            fl.step(&sp, &PLATES);
            ekf.set_in_air(true);
        }
        let samples = sensors.step(&Truth::from(fl.state()));
        ekf.update(&samples);
    }
    assert!(ekf.status().converged(), "{:?}", ekf.status());
    (fl, sensors, ekf, sp)
}

fn step(c: &mut Criterion) {
    let (mut fl, _, _, sp) = hovering();
    c.bench_function("vehicle_step/flight_loop", |b| {
        b.iter(|| {
            fl.step(black_box(&sp), &PLATES);
        })
    });
    let (mut fl, mut sensors, _, sp) = hovering();
    c.bench_function("vehicle_step/flight_loop+sensors", |b| {
        b.iter(|| {
            fl.step(black_box(&sp), &PLATES);
            black_box(sensors.step(&Truth::from(fl.state())));
        })
    });
    let (mut fl, mut sensors, mut ekf, sp) = hovering();
    c.bench_function("vehicle_step/flight_loop+sensors+estimator", |b| {
        b.iter(|| {
            fl.step(black_box(&sp), &PLATES);
            let samples = sensors.step(&Truth::from(fl.state()));
            ekf.update(black_box(&samples));
        })
    });
    assert!(ekf.status().converged(), "{:?}", ekf.status());
}

criterion_group!(benches, step);
criterion_main!(benches);
