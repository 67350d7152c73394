//! One fixed simulation step, per plant variant: the plant alone, and plant + controller.
//!
//! The real-time factor of a headless run at 1 kHz is 1 / (1000 × the closed-loop figure).

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use std::hint::black_box;
use svquad::control::{PlateMode, PlateSetpoint, Setpoint};
use svquad::flight::FlightLoop;
use svquad::model::{PlantInput, Variant};
use svquad::params::ParamSet;

fn hovering(variant: Variant) -> FlightLoop {
    let params = ParamSet {
        model: match variant {
            Variant::Paper => 0,
            Variant::Multibody => 1,
        },
        ..ParamSet::default()
    };
    let mut fl = FlightLoop::new(&params);
    fl.plant.place(Vector3::new(0.0, 0.0, -10.0), 0.0);
    fl
}

fn step(c: &mut Criterion) {
    // A plate on the move and a position error, so that no branch is idle.
    let sp = Setpoint::hold(Vector3::new(2.0, -1.0, -10.0), 0.3);
    let plates = PlateSetpoint {
        mode: PlateMode::Manual,
        pos_m: [0.1, -0.05],
    };
    for (name, variant) in [("paper", Variant::Paper), ("multibody", Variant::Multibody)] {
        let mut fl = hovering(variant);
        c.bench_function(&format!("flight_loop_step/{name}"), |b| {
            b.iter(|| {
                fl.step(black_box(&sp), black_box(&plates));
            })
        });

        let mut fl = hovering(variant);
        let hover = fl.plant.airframe().hover_thrust_n();
        // Balanced hover, so that the open-loop state stays put however long criterion runs.
        let input = PlantInput {
            thrust_cmd_n: [hover; 4],
            plate_force_n: [0.0; 2],
        };
        c.bench_function(&format!("plant_step/{name}"), |b| {
            b.iter(|| fl.plant.step(black_box(&input)))
        });
    }
}

criterion_group!(benches, step);
criterion_main!(benches);
