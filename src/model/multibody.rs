//! Rigid-multibody model: the shell and two plates sliding in it, solved exactly.
//!
//! Generalised accelerations are a = (u, ω̇, r̈₁, r̈₂), with u the acceleration of the shell
//! centre O in body components. Newton–Euler for the three bodies, moments taken about O,
//! gives the symmetric positive-definite system M(r)·a = h(x, inputs):
//!
//! ```text
//! [ m·1        −m·[c]×   w₁·e_y  w₂·e_x ] [ u  ]   [ F − Σ m_b (ω×(ω×ρ_b) + 2ω×ρ̇_b)        ]
//! [ m·[c]×     J_O        0       0     ] [ ω̇  ] = [ τ_O − Σ (ω×J_b ω + m_b ρ_b×(…))          ]
//! [ w₁·e_yᵀ    0          w₁      0     ] [ r̈₁ ]   [ U₁ + w₁ e_y·(g_b − ω×(ω×ρ₁) − 2ω×ρ̇₁)   ]
//! [ w₂·e_xᵀ    0          0       w₂    ] [ r̈₂ ]   [ U₂ + w₂ e_x·(g_b − ω×(ω×ρ₂) − 2ω×ρ̇₂)   ]
//! ```
//!
//! where m·c = Σ m_b ρ_b, J_O = Σ (J_b − m_b [ρ_b]×²) is the inertia about O, F the external
//! force (gravity, thrust, drag) and τ_O its moment about O. The actuator forces are internal:
//! they appear only in the plates' own rows, and their reaction on the shell is carried by the
//! coupling terms. M is the kinetic-energy metric of these coordinates, which also gives the
//! momentum-conserving impact at a plate stop.

use super::airframe::{Airframe, ModelOptions};
use super::forces;
use super::state::{Inputs, X};
use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

type M8 = SMatrix<f64, 8, 8>;
type V8 = SVector<f64, 8>;

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

fn axis(k: usize) -> Vector3<f64> {
    if k == 0 { Vector3::y() } else { Vector3::x() }
}

/// The mass matrix M(r) in the generalised coordinates of the module documentation.
fn mass_matrix(af: &Airframe, r: Vector2<f64>) -> M8 {
    let m = af.total_mass_kg();
    let mc = af.com_frd(r) * m;
    let mut mm = M8::zeros();
    mm.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * m));
    mm.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew(&mc)));
    mm.fixed_view_mut::<3, 3>(3, 0).copy_from(&skew(&mc));
    mm.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&af.inertia_about_shell(r));
    for k in 0..2 {
        let w = af.mass_plate_kg[k];
        let e = axis(k) * w;
        mm.fixed_view_mut::<3, 1>(0, 6 + k).copy_from(&e);
        mm.fixed_view_mut::<1, 3>(6 + k, 0)
            .copy_from(&e.transpose());
        mm[(6 + k, 6 + k)] = w;
    }
    mm
}

/// Solves M(r)·a = h for the generalised accelerations by eliminating the plates (their rows
/// are scalar) and then the shell's translation (diagonal after that), leaving a 3×3
/// symmetric positive-definite system for ω̇. A `locked` plate has r̈ = 0 and its row dropped
/// (the stop or a zero mass carries its force).
fn solve_reduced(af: &Airframe, r: Vector2<f64>, h: &V8, locked: [bool; 2]) -> V8 {
    let m = af.total_mass_kg();
    let s = skew(&(af.com_frd(r) * m));
    let mut d = Vector3::new(m, m, m);
    let mut f = Vector3::new(h[0], h[1], h[2]);
    for k in 0..2 {
        if !locked[k] {
            let e = axis(k);
            d -= e * af.mass_plate_kg[k];
            f -= e * h[6 + k];
        }
    }
    let d_inv = Matrix3::from_diagonal(&d.map(|v| 1.0 / v));
    let tau = Vector3::new(h[3], h[4], h[5]);
    let a_rot = af.inertia_about_shell(r) + s * d_inv * s;
    let rhs = tau - s * d_inv * f;
    let omega_dot = match a_rot.cholesky() {
        Some(ch) => ch.solve(&rhs),
        None => a_rot
            .try_inverse()
            .map_or_else(Vector3::zeros, |inv| inv * rhs),
    };
    let u = d_inv * (f + s * omega_dot);
    let mut a = V8::zeros();
    a.fixed_rows_mut::<3>(0).copy_from(&u);
    a.fixed_rows_mut::<3>(3).copy_from(&omega_dot);
    for k in 0..2 {
        if !locked[k] {
            a[6 + k] = h[6 + k] / af.mass_plate_kg[k] - axis(k).dot(&u);
        }
    }
    a
}

/// ẋ for the multibody model.
pub(crate) fn derivative(af: &Airframe, opts: &ModelOptions, x: &X, u: &Inputs) -> X {
    let q = x.attitude();
    let vel = x.vel();
    let omega = x.omega();
    let r = x.plate_pos();
    let rdot = x.plate_vel();
    let m = af.total_mass_kg();
    let g_body = q.inverse() * Vector3::new(0.0, 0.0, af.gravity_mps2);
    let rho = af.plate_centres_frd(r);
    let rho_dot = [
        Vector3::new(0.0, rdot[0], 0.0),
        Vector3::new(rdot[1], 0.0, 0.0),
    ];

    // External force and its moment about O.
    let mut force = g_body * m + Vector3::new(0.0, 0.0, -u.total_thrust_n);
    if opts.drag_lin_per_s != 0.0 {
        force += q.inverse() * forces::drag_accel(opts, &vel, &u.wind_ned) * m;
    }
    let mc = af.com_frd(r) * m;
    let mut tau_o = u.rotor_torque_o + mc.cross(&g_body);
    if opts.rotor_inertia != 0.0 {
        tau_o += forces::gyroscopic_torque(af, opts, &u.thrust_n, &omega);
    }

    // Velocity-dependent terms.
    let mut h = V8::zeros();
    let mut f_lin = force;
    let mut tau = tau_o - omega.cross(&af.inertia_shell.component_mul(&omega));
    for k in 0..2 {
        let w = af.mass_plate_kg[k];
        let a_rel = omega.cross(&omega.cross(&rho[k])) + 2.0 * omega.cross(&rho_dot[k]);
        f_lin -= w * a_rel;
        tau -= omega.cross(&af.inertia_plate[k].component_mul(&omega)) + w * rho[k].cross(&a_rel);
        h[6 + k] = u.plate_force_n[k] + w * axis(k).dot(&(g_body - a_rel));
    }
    h.fixed_rows_mut::<3>(0).copy_from(&f_lin);
    h.fixed_rows_mut::<3>(3).copy_from(&tau);

    // Massless plates carry no dynamics of their own.
    let mut locked = [af.mass_plate_kg[0] <= 0.0, af.mass_plate_kg[1] <= 0.0];
    let mut a = solve_reduced(af, r, &h, locked);
    // A plate at a stop, pushed outward, is held there by the stop.
    let mut relock = false;
    for k in 0..2 {
        let at_stop = r[k].abs() >= af.plate_travel_m && rdot[k] * r[k] >= 0.0;
        if !locked[k] && at_stop && a[6 + k] * r[k] > 0.0 {
            locked[k] = true;
            relock = true;
        }
    }
    if relock {
        a = solve_reduced(af, r, &h, locked);
    }

    let accel_ned = q * Vector3::new(a[0], a[1], a[2]);
    let omega_dot = Vector3::new(a[3], a[4], a[5]);
    X::derivative(
        vel,
        accel_ned,
        x.quat_raw(),
        omega,
        omega_dot,
        rdot,
        Vector2::new(a[6], a[7]),
    )
}

/// Inelastic impact of plate `k` on its stop: its relative velocity goes to zero and the
/// system's momentum is conserved (Δv = −M⁻¹·eₖ·ṙₖ / (M⁻¹)ₖₖ).
pub(crate) fn stop_impact(af: &Airframe, x: &mut X, k: usize) {
    let q = x.attitude();
    let mm = mass_matrix(af, x.plate_pos());
    let Some(inv) = mm.try_inverse() else {
        x.set_plate_vel(k, 0.0);
        return;
    };
    let i = 6 + k;
    let mut v = V8::zeros();
    let v_body = q.inverse() * x.vel();
    v.fixed_rows_mut::<3>(0).copy_from(&v_body);
    v.fixed_rows_mut::<3>(3).copy_from(&x.omega());
    v[6] = x.plate_vel()[0];
    v[7] = x.plate_vel()[1];
    let dv = -inv.column(i) * (v[i] / inv[(i, i)]);
    let v = v + dv;
    x.set_vel(&(q * Vector3::new(v[0], v[1], v[2])));
    x.set_omega(&Vector3::new(v[3], v[4], v[5]));
    x.set_plate_vel(0, v[6]);
    x.set_plate_vel(1, v[7]);
    x.set_plate_vel(k, 0.0);
}

/// Shifts the shell so that moving plate `k` by `delta_m` along its travel keeps the system's
/// COM fixed in the world.
pub(crate) fn keep_com(af: &Airframe, x: &mut X, k: usize, delta_m: f64) {
    let shift_body = -axis(k) * (af.mass_plate_kg[k] * delta_m / af.total_mass_kg());
    let pos = x.pos() + x.attitude() * shift_body;
    x.set_pos(&pos);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reduced_solve_equals_the_full_mass_matrix_solve() {
        let af = Airframe::default();
        let r = Vector2::new(0.11, -0.07);
        let h = V8::from_column_slice(&[0.3, -1.2, -18.0, 0.02, -0.05, 0.01, 0.4, -0.2]);
        let full = mass_matrix(&af, r)
            .cholesky()
            .map(|c| c.solve(&h))
            .unwrap_or_else(V8::zeros);
        let reduced = solve_reduced(&af, r, &h, [false, false]);
        assert!(
            (full - reduced).norm() < 1e-12 * full.norm(),
            "{full} vs {reduced}"
        );
        // Locking EP2 is the full system with EP2's row and column replaced by r̈₂ = 0.
        let mut mm = mass_matrix(&af, r);
        let mut h2 = h;
        mm.row_mut(7).fill(0.0);
        mm.column_mut(7).fill(0.0);
        mm[(7, 7)] = 1.0;
        h2[7] = 0.0;
        let full = mm
            .cholesky()
            .map(|c| c.solve(&h2))
            .unwrap_or_else(V8::zeros);
        let reduced = solve_reduced(&af, r, &h, [false, true]);
        assert!((full - reduced).norm() < 1e-12 * full.norm());
        assert_eq!(reduced[7], 0.0);
    }
}
