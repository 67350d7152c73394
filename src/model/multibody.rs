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

use super::airframe::{Airframe, MassConstants, ModelOptions};
use super::forces;
use super::state::{Inputs, X, rotation_matrix};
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
/// (the stop or a zero mass carries its force). `plate_h_per_mass` is h₆₊ₖ / wₖ, which the
/// caller has without dividing.
///
/// The plates slide along the body's y and x axes, so m·c = (a, b, 0) and J_O is diagonal,
/// and the reduced matrix J_O + [m·c]×·D⁻¹·[m·c]× has a 2×2 block in x, y and a scalar in z:
/// it is solved in closed form.
#[inline(always)]
fn solve_reduced(
    mc: &MassConstants,
    r: Vector2<f64>,
    h: &V8,
    plate_h_per_mass: [f64; 2],
    locked: [bool; 2],
) -> V8 {
    let [w1, w2] = mc.plate_kg;
    // m·c = (a, b, 0): EP2 (r₂) moves it along x, EP1 (r₁) along y.
    let (a, b) = (w2 * r[1], w1 * r[0]);
    // D = diag(m − w₂, m − w₁, m) for free plates (EP1 moves along y, EP2 along x), and the
    // plates' rows taken out of the force.
    let inv_m = mc.inv_mass;
    let (px, fx) = if locked[1] {
        (inv_m, h[0])
    } else {
        (mc.inv_mass_without_plate[1], h[0] - h[7])
    };
    let (py, fy) = if locked[0] {
        (inv_m, h[1])
    } else {
        (mc.inv_mass_without_plate[0], h[1] - h[6])
    };
    let (pz, fz) = (inv_m, h[2]);
    let j = mc.inertia_paper(r);
    // A = J_O + S·D⁻¹·S and rhs = τ − S·D⁻¹·f, with S = [m·c]×, written out.
    let a00 = j.x - b * b * pz;
    let a01 = a * b * pz;
    let a11 = j.y - a * a * pz;
    let a22 = j.z - b * b * px - a * a * py;
    let rhs = Vector3::new(
        h[3] - b * pz * fz,
        h[4] + a * pz * fz,
        h[5] + b * px * fx - a * py * fy,
    );
    let det = a00 * a11 - a01 * a01;
    let omega_dot = if det != 0.0 && a22 != 0.0 {
        // The matrix depends on the plates alone, so its inverses are ready before the
        // right-hand side is, and the rates' chain from stage to stage has no division.
        let (inv_det, inv_a22) = (1.0 / det, 1.0 / a22);
        Vector3::new(
            (a11 * rhs.x - a01 * rhs.y) * inv_det,
            (a00 * rhs.y - a01 * rhs.x) * inv_det,
            rhs.z * inv_a22,
        )
    } else {
        Vector3::zeros()
    };
    // u = D⁻¹·(f + S·ω̇).
    let u = Vector3::new(
        px * (fx + b * omega_dot.z),
        py * (fy - a * omega_dot.z),
        pz * (fz - b * omega_dot.x + a * omega_dot.y),
    );
    let mut acc = V8::zeros();
    acc.fixed_rows_mut::<3>(0).copy_from(&u);
    acc.fixed_rows_mut::<3>(3).copy_from(&omega_dot);
    for k in 0..2 {
        if !locked[k] {
            acc[6 + k] = plate_h_per_mass[k] - axis(k).dot(&u);
        }
    }
    acc
}

/// ẋ for the multibody model.
#[inline(always)]
pub(crate) fn derivative(
    af: &Airframe,
    mc: &MassConstants,
    opts: &ModelOptions,
    x: &X,
    u: &Inputs,
) -> X {
    let q = x.quat_raw();
    let rot = rotation_matrix(&q);
    let vel = x.vel();
    let omega = x.omega();
    let r = x.plate_pos();
    let rdot = x.plate_vel();
    let m = mc.mass_kg;
    // Gravity in the body frame: Rᵀ·(0, 0, g), the world's down axis seen from the body.
    let g_body = rot.row(2).transpose() * af.gravity_mps2;

    // External force and its moment about O.
    let mut force = g_body * m + Vector3::new(0.0, 0.0, -u.total_thrust_n);
    if opts.drag_lin_per_s != 0.0 {
        force += rot.tr_mul(&forces::drag_accel(opts, &vel, &u.wind_ned)) * m;
    }
    let m_com = Vector3::new(mc.plate_kg[1] * r[1], mc.plate_kg[0] * r[0], 0.0);
    let mut tau_o = u.rotor_torque_o + m_com.cross(&g_body);
    if opts.rotor_inertia != 0.0 {
        tau_o += forces::gyroscopic_torque(&u.rotor_momentum, &omega);
    }

    // Velocity-dependent terms. The bodies' spin about their own centres, Σ ω × J_b·ω, is
    // ω × J·ω for their summed (diagonal) inertia. Each plate's acceleration relative to O,
    // a_rel = ω×(ω×ρ) + 2ω×ρ̇, and its moment ρ × a_rel are written out for ρ and ρ̇ along
    // the plate's axis: ρ₁ = (0, r₁, 0) for EP1, ρ₂ = (r₂, 0, 0) for EP2.
    let (wx, wy, wz) = (omega.x, omega.y, omega.z);
    let ([r1, r2], [v1, v2]) = ([r[0], r[1]], [rdot[0], rdot[1]]);
    let a_rel = [
        Vector3::new(
            wx * wy * r1 - 2.0 * wz * v1,
            -(wx * wx + wz * wz) * r1,
            wy * wz * r1 + 2.0 * wx * v1,
        ),
        Vector3::new(
            -(wy * wy + wz * wz) * r2,
            wx * wy * r2 + 2.0 * wz * v2,
            wx * wz * r2 - 2.0 * wy * v2,
        ),
    ];
    let moment = [
        Vector3::new(r1 * a_rel[0].z, 0.0, -r1 * a_rel[0].x),
        Vector3::new(0.0, -r2 * a_rel[1].z, r2 * a_rel[1].y),
    ];
    // The plates' own rows: gravity less a_rel along each plate's axis.
    let along = [g_body.y - a_rel[0].y, g_body.x - a_rel[1].x];
    let mut h = V8::zeros();
    let mut f_lin = force;
    let mut tau = tau_o - omega.cross(&mc.inertia_retracted.component_mul(&omega));
    let mut plate_h_per_mass = [0.0; 2];
    for k in 0..2 {
        let w = mc.plate_kg[k];
        f_lin -= w * a_rel[k];
        tau -= w * moment[k];
        h[6 + k] = u.plate_force_n[k] + w * along[k];
        plate_h_per_mass[k] = u.plate_accel_cmd[k] + along[k];
    }
    h.fixed_rows_mut::<3>(0).copy_from(&f_lin);
    h.fixed_rows_mut::<3>(3).copy_from(&tau);

    // Massless plates carry no dynamics of their own.
    let mut locked = [mc.plate_kg[0] <= 0.0, mc.plate_kg[1] <= 0.0];
    let mut a = solve_reduced(mc, r, &h, plate_h_per_mass, locked);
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
        a = solve_reduced(mc, r, &h, plate_h_per_mass, locked);
    }

    let accel_ned = rot * Vector3::new(a[0], a[1], a[2]);
    let omega_dot = Vector3::new(a[3], a[4], a[5]);
    X::derivative(
        vel,
        accel_ned,
        q,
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
        let mc = MassConstants::of(&af);
        let per_mass = [h[6] / af.mass_plate_kg[0], h[7] / af.mass_plate_kg[1]];
        let reduced = solve_reduced(&mc, r, &h, per_mass, [false, false]);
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
        let reduced = solve_reduced(&mc, r, &h, per_mass, [false, true]);
        assert!((full - reduced).norm() < 1e-12 * full.norm());
        assert_eq!(reduced[7], 0.0);
    }
}
