//! The paper's Euler model (its eqs 17–37, in NED/FRD).
//!
//! Translation of the whole mass under gravity and thrust; rotation about the shell centre
//! with the plate-dependent diagonal MOI (eqs 27–29) and the thrust arms taken to the
//! shifted COM; plates driven by r̈ = U/w (eqs 36–37), independent of the body's motion.

use super::airframe::{Airframe, MassConstants, ModelOptions};
use super::forces;
use super::state::{Inputs, X};
use nalgebra::{Quaternion, Vector2, Vector3};

/// ẋ for the paper's model.
#[inline(always)]
pub(crate) fn derivative(
    af: &Airframe,
    mc: &MassConstants,
    opts: &ModelOptions,
    x: &X,
    u: &Inputs,
) -> X {
    let [_, _, _, vn, ve, vd, w, i, j, k, p, q, r, r1, r2, rd1, rd2] = *x.array();

    // Body z axis in the world, from the stored quaternion without renormalising it
    // (dividing by |q|² makes the rotation exact for any non-zero q), times T/m.
    let n2 = w * w + i * i + j * j + k * k;
    let thrust = u.total_thrust_n;
    let s = thrust / (mc.mass_kg * n2);
    let mut accel = [
        -2.0 * (i * k + w * j) * s,
        -2.0 * (j * k - w * i) * s,
        af.gravity_mps2 - (w * w - i * i - j * j + k * k) * s,
    ];
    if opts.drag_lin_per_s != 0.0 {
        let drag = forces::drag_accel(opts, &Vector3::new(vn, ve, vd), &u.wind_ned);
        accel = [accel[0] + drag.x, accel[1] + drag.y, accel[2] + drag.z];
    }

    // Thrust torques about the shifted COM c: τ_O − c × (0, 0, −T) = τ_O + (T·c_y, −T·c_x, 0).
    let [cx, cy] = [mc.com_per_travel[1] * r2, mc.com_per_travel[0] * r1];
    let mut tau = [
        u.rotor_torque_o.x + thrust * cy,
        u.rotor_torque_o.y - thrust * cx,
        u.rotor_torque_o.z,
    ];
    if opts.rotor_inertia != 0.0 {
        let g = forces::gyroscopic_torque(&u.rotor_momentum, &Vector3::new(p, q, r));
        tau = [tau[0] + g.x, tau[1] + g.y, tau[2] + g.z];
    }
    // ω̇ = I⁻¹·(τ − ω × I·ω) with the plate-dependent diagonal I (eqs 27–29).
    let [w1, w2] = mc.plate_kg;
    let (a, b) = (w1 * r1 * r1, w2 * r2 * r2);
    let ir = mc.inertia_retracted;
    let (ix, iy, iz) = (ir.x + a, ir.y + b, ir.z + (a + b));
    let (hx, hy, hz) = (ix * p, iy * q, iz * r);
    // The plates, and so I⁻¹, are known before the body rates are: dividing first keeps the
    // divisions off the chain that carries the rates from one RK4 stage to the next.
    let inv_i = [1.0 / ix, 1.0 / iy, 1.0 / iz];
    let omega_dot = [
        (tau[0] - (q * hz - r * hy)) * inv_i[0],
        (tau[1] - (r * hx - p * hz)) * inv_i[1],
        (tau[2] - (p * hy - q * hx)) * inv_i[2],
    ];

    let plate_acc = plate_accel(
        af,
        x.plate_pos().into(),
        x.plate_vel().into(),
        u.plate_accel_cmd,
    );
    X::derivative(
        Vector3::new(vn, ve, vd),
        Vector3::from(accel),
        Quaternion::new(w, i, j, k),
        Vector3::new(p, q, r),
        Vector3::from(omega_dot),
        Vector2::new(rd1, rd2),
        Vector2::from(plate_acc),
    )
}

/// r̈ = U/w (`accel_cmd`) for plates at `r` moving at `v` along their travel, except that a
/// plate held at a stop by a force pushing outward stays put.
#[inline]
pub(crate) fn plate_accel(
    af: &Airframe,
    r: [f64; 2],
    v: [f64; 2],
    accel_cmd: [f64; 2],
) -> [f64; 2] {
    std::array::from_fn(|k| {
        let a = accel_cmd[k];
        let pushing_out = r[k].abs() >= af.plate_travel_m && a * r[k] > 0.0 && v[k] * r[k] >= 0.0;
        if pushing_out { 0.0 } else { a }
    })
}
