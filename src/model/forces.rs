//! Forces and torques of the rotors, shared by both plant variants.

use super::airframe::{Airframe, ModelOptions};
use nalgebra::Vector3;
use std::f64::consts::TAU;

/// Total thrust of the four motors along body −z, N.
#[inline]
pub(crate) fn total_thrust(thrust_n: &[f64; 4]) -> f64 {
    thrust_n.iter().sum()
}

/// Torque of the thrusts about the shell centre O plus the propellers' yaw reaction, FRD,
/// N·m: τ_O = Σ p_i × (0, 0, −T_i) + (0, 0, −Σ spin_i·(d/b)·T_i). About any other body point
/// c it is τ_O − c × (0, 0, −ΣT_i).
#[inline]
pub(crate) fn rotor_torque(af: &Airframe, thrust_n: &[f64; 4]) -> Vector3<f64> {
    let mut tau = Vector3::zeros();
    for ((arm, spin), &t) in af.motor_pos_frd.iter().zip(af.motor_spin).zip(thrust_n) {
        // (arm) × (0, 0, −t), written out.
        tau.x -= arm.y * t;
        tau.y += arm.x * t;
        tau.z -= spin * af.yaw_per_thrust_m * t;
    }
    tau
}

/// Angular momentum of the rotors J_r·Ω_r·e_z, FRD, N·m·s, with Ω_r the signed sum of rotor
/// speeds (clockwise seen from above is positive about FRD z). The gyroscopic torque on the
/// body is −ω × this. Zero when the option is off.
pub(crate) fn rotor_momentum(
    af: &Airframe,
    opts: &ModelOptions,
    thrust_n: &[f64; 4],
) -> Vector3<f64> {
    if opts.rotor_inertia == 0.0 {
        return Vector3::zeros();
    }
    let omega_r: f64 = (0..4)
        .map(|i| af.motor_spin[i] * TAU * (thrust_n[i].max(0.0) / af.thrust_factor).sqrt())
        .sum();
    Vector3::new(0.0, 0.0, opts.rotor_inertia * omega_r)
}

/// Rotor gyroscopic torque −ω × h for the rotors' angular momentum `h`
/// ([`rotor_momentum`]), FRD, N·m.
#[inline]
pub(crate) fn gyroscopic_torque(h: &Vector3<f64>, omega_frd: &Vector3<f64>) -> Vector3<f64> {
    -omega_frd.cross(h)
}

/// Linear drag acceleration on the air-relative velocity, NED, m/s².
pub(crate) fn drag_accel(
    opts: &ModelOptions,
    vel_ned: &Vector3<f64>,
    wind_ned: &Vector3<f64>,
) -> Vector3<f64> {
    -(vel_ned - wind_ned) * opts.drag_lin_per_s
}
