//! The paper's Euler model (its eqs 17–37, in NED/FRD).
//!
//! Translation of the whole mass under gravity and thrust; rotation about the shell centre
//! with the plate-dependent diagonal MOI (eqs 27–29) and the thrust arms taken to the
//! shifted COM; plates driven by r̈ = U/w (eqs 36–37), independent of the body's motion.

use super::airframe::{Airframe, ModelOptions};
use super::forces;
use super::state::{Inputs, X};
use nalgebra::{Vector2, Vector3};

/// ẋ for the paper's model.
pub(crate) fn derivative(af: &Airframe, opts: &ModelOptions, x: &X, u: &Inputs) -> X {
    let q = x.quat_raw();
    let vel = x.vel();
    let omega = x.omega();
    let r = x.plate_pos();
    let m = af.total_mass_kg();

    // Body z axis in the world, from the stored quaternion without renormalising it
    // (dividing by |q|² makes the rotation exact for any non-zero q).
    let (w, i, j, k) = (q.w, q.i, q.j, q.k);
    let n2 = w * w + i * i + j * j + k * k;
    let z_world = Vector3::new(
        2.0 * (i * k + w * j),
        2.0 * (j * k - w * i),
        w * w - i * i - j * j + k * k,
    ) / n2;
    let thrust = u.total_thrust_n;
    let mut accel = Vector3::new(0.0, 0.0, af.gravity_mps2) - z_world * (thrust / m);
    if opts.drag_lin_per_s != 0.0 {
        accel += forces::drag_accel(opts, &vel, &u.wind_ned);
    }

    // Thrust torques about the shifted COM c: τ_O − c × (0, 0, −T) = τ_O + (T·c_y, −T·c_x, 0).
    let com = af.com_frd(r);
    let mut tau = u.rotor_torque_o + Vector3::new(thrust * com.y, -thrust * com.x, 0.0);
    if opts.rotor_inertia != 0.0 {
        tau += forces::gyroscopic_torque(af, opts, &u.thrust_n, &omega);
    }
    let inertia = af.inertia_paper(r);
    let i_omega = inertia.component_mul(&omega);
    let omega_dot = (tau - omega.cross(&i_omega)).component_div(&inertia);

    let plate_acc = plate_accel(af, x, u.plate_force_n);
    X::derivative(vel, accel, q, omega, omega_dot, x.plate_vel(), plate_acc)
}

/// r̈ = U/w, except that a plate held at a stop by a force pushing outward stays put.
fn plate_accel(af: &Airframe, x: &X, force: [f64; 2]) -> Vector2<f64> {
    let r = x.plate_pos();
    let v = x.plate_vel();
    Vector2::from_fn(|k, _| {
        let w = af.mass_plate_kg[k];
        if w <= 0.0 {
            return 0.0;
        }
        let a = force[k] / w;
        let pushing_out = r[k].abs() >= af.plate_travel_m && a * r[k] > 0.0 && v[k] * r[k] >= 0.0;
        if pushing_out { 0.0 } else { a }
    })
}
