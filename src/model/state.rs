//! The integrated state vector and the fixed-step RK4 integrator.
//!
//! Layout of [`X`] (17 reals): position NED (0..3), velocity NED (3..6), attitude quaternion
//! w, i, j, k (6..10), body rates FRD (10..13), plate positions (13..15), plate velocities
//! (15..17). The quaternion is integrated as four reals (q̇ = ½·q⊗ω, exact kinematics with
//! no gimbal lock) and renormalised after each step.

use nalgebra::{ArrayStorage, Matrix3, Quaternion, SVector, UnitQuaternion, Vector2, Vector3};

/// The plant's integrated state (see the module documentation for the layout).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct X(pub SVector<f64, 17>);

/// Inputs held constant over one step, with what both variants derive from them once per
/// step rather than once per derivative evaluation.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Inputs {
    /// Plate actuator forces U, N.
    pub plate_force_n: [f64; 2],
    /// The plates' accelerations U/w along their travel when free, m/s² (zero for a
    /// massless plate).
    pub plate_accel_cmd: [f64; 2],
    /// Air velocity, NED, m/s.
    pub wind_ned: Vector3<f64>,
    /// Total thrust, N.
    pub total_thrust_n: f64,
    /// Torque of the thrusts and propeller reactions about the shell centre, FRD, N·m; the
    /// torque about any body point c follows as this − c × (0, 0, −T).
    pub rotor_torque_o: Vector3<f64>,
    /// Angular momentum of the rotors, FRD, N·m·s (zero when the gyroscopic term is off):
    /// the gyroscopic torque is −ω × this.
    pub rotor_momentum: Vector3<f64>,
}

impl X {
    /// At rest at `pos_ned`, level, heading `yaw_rad`, plates retracted.
    pub fn at_rest(pos_ned: Vector3<f64>, yaw_rad: f64) -> X {
        let mut x = X(SVector::zeros());
        x.0.fixed_rows_mut::<3>(0).copy_from(&pos_ned);
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rad);
        x.set_attitude(&q);
        x
    }

    /// The state of these parts, in the layout of the module documentation.
    pub(crate) fn of_parts(
        pos_ned: Vector3<f64>,
        vel_ned: Vector3<f64>,
        attitude: &UnitQuaternion<f64>,
        omega_frd: Vector3<f64>,
        plate_pos: Vector2<f64>,
        plate_vel: Vector2<f64>,
    ) -> X {
        let mut x = X(SVector::zeros());
        x.set_pos(&pos_ned);
        x.set_vel(&vel_ned);
        x.set_attitude(attitude);
        x.set_omega(&omega_frd);
        x.set_plates(plate_pos, plate_vel);
        x
    }

    /// Position NED, m.
    pub fn pos(&self) -> Vector3<f64> {
        self.0.fixed_rows::<3>(0).into()
    }
    /// Velocity NED, m/s.
    pub fn vel(&self) -> Vector3<f64> {
        self.0.fixed_rows::<3>(3).into()
    }
    /// The attitude quaternion as stored (not renormalised).
    pub fn quat_raw(&self) -> Quaternion<f64> {
        Quaternion::new(self.0[6], self.0[7], self.0[8], self.0[9])
    }
    /// Attitude, body to world.
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        UnitQuaternion::from_quaternion(self.quat_raw())
    }
    /// Body rates FRD, rad/s.
    pub fn omega(&self) -> Vector3<f64> {
        self.0.fixed_rows::<3>(10).into()
    }
    /// Plate positions, m.
    pub fn plate_pos(&self) -> Vector2<f64> {
        self.0.fixed_rows::<2>(13).into()
    }
    /// Plate velocities, m/s.
    pub fn plate_vel(&self) -> Vector2<f64> {
        self.0.fixed_rows::<2>(15).into()
    }

    /// Sets the position NED, m.
    pub fn set_pos(&mut self, p: &Vector3<f64>) {
        self.0.fixed_rows_mut::<3>(0).copy_from(p);
    }
    /// Sets the velocity NED, m/s.
    pub fn set_vel(&mut self, v: &Vector3<f64>) {
        self.0.fixed_rows_mut::<3>(3).copy_from(v);
    }
    /// Sets the attitude.
    pub fn set_attitude(&mut self, q: &UnitQuaternion<f64>) {
        self.0[6] = q.w;
        self.0[7] = q.i;
        self.0[8] = q.j;
        self.0[9] = q.k;
    }
    /// Sets the body rates, rad/s.
    pub fn set_omega(&mut self, w: &Vector3<f64>) {
        self.0.fixed_rows_mut::<3>(10).copy_from(w);
    }
    /// Sets plate `k`'s position, m.
    pub fn set_plate_pos(&mut self, k: usize, r: f64) {
        self.0[13 + k] = r;
    }
    /// Sets plate `k`'s velocity, m/s.
    pub fn set_plate_vel(&mut self, k: usize, v: f64) {
        self.0[15 + k] = v;
    }
    /// Sets both plates' positions and velocities.
    pub fn set_plates(&mut self, pos: Vector2<f64>, vel: Vector2<f64>) {
        self.0.fixed_rows_mut::<2>(13).copy_from(&pos);
        self.0.fixed_rows_mut::<2>(15).copy_from(&vel);
    }

    /// Brings the quaternion back to unit length after a step.
    pub fn normalize_attitude(&mut self) {
        let n2 = self.quat_raw().norm_squared();
        let e = n2 - 1.0;
        // The kinematics keep |q| = 1 and RK4 misses that by about (|ω|·dt/2)⁶/72 a step, a
        // rounding error in any real flight. There 1 − e/2, one Newton step from 1, is 1/|q|
        // within (3/8)·e², under half a unit in the last place for |e| < 10⁻⁸, and needs no
        // square root or division.
        let scale = if e.abs() < 1e-8 {
            1.0 - 0.5 * e
        } else if n2 > 0.0 {
            1.0 / n2.sqrt()
        } else {
            return;
        };
        self.0.fixed_rows_mut::<4>(6).scale_mut(scale);
    }

    /// Why this state cannot be integrated further, if it cannot: a value that is not finite,
    /// or body rates past [`super::MAX_BODY_RATE_RADPS`].
    #[inline]
    pub(crate) fn insane(&self) -> Option<super::DivergenceCause> {
        let a = self.array();
        // x·0 is 0 for a finite x and NaN otherwise; four partial sums keep the chain short.
        let mut acc = [0.0; 4];
        for (i, v) in a.iter().enumerate() {
            acc[i % 4] += v * 0.0;
        }
        let w = self.omega();
        if !((acc[0] + acc[1]) + (acc[2] + acc[3]) == 0.0) {
            Some(super::DivergenceCause::NotFinite)
        } else if w.norm_squared() > super::MAX_BODY_RATE_RADPS * super::MAX_BODY_RATE_RADPS {
            Some(super::DivergenceCause::BodyRate)
        } else {
            None
        }
    }

    /// The 17 reals, in the layout of the module documentation.
    #[inline]
    pub(crate) fn array(&self) -> &[f64; 17] {
        &self.0.data.0[0]
    }

    /// The 17 reals, mutably.
    #[inline]
    fn array_mut(&mut self) -> &mut [f64; 17] {
        &mut self.0.data.0[0]
    }

    /// A state from its 17 reals.
    #[inline]
    fn from_array(a: [f64; 17]) -> X {
        X(SVector::from_array_storage(ArrayStorage([a])))
    }

    /// Builds a derivative vector from its parts.
    #[inline]
    pub(crate) fn derivative(
        vel_ned: Vector3<f64>,
        accel_ned: Vector3<f64>,
        q: Quaternion<f64>,
        omega_frd: Vector3<f64>,
        omega_dot: Vector3<f64>,
        plate_vel: Vector2<f64>,
        plate_acc: Vector2<f64>,
    ) -> X {
        // q̇ = ½ q ⊗ (0, ω): body rates rotate the body-to-world quaternion on the right.
        let (w, i, j, k) = (q.w, q.i, q.j, q.k);
        let [wx, wy, wz] = [omega_frd.x, omega_frd.y, omega_frd.z];
        let qd = [
            -(i * wx + j * wy + k * wz) * 0.5,
            (w * wx + j * wz - k * wy) * 0.5,
            (w * wy + k * wx - i * wz) * 0.5,
            (w * wz + i * wy - j * wx) * 0.5,
        ];
        X::from_array([
            vel_ned.x,
            vel_ned.y,
            vel_ned.z,
            accel_ned.x,
            accel_ned.y,
            accel_ned.z,
            qd[0],
            qd[1],
            qd[2],
            qd[3],
            omega_dot.x,
            omega_dot.y,
            omega_dot.z,
            plate_vel.x,
            plate_vel.y,
            plate_acc.x,
            plate_acc.y,
        ])
    }
}

/// The rotation matrix (body to world) of a quaternion that need not be of unit length:
/// the products are divided by |q|², which makes the rotation exact for any non-zero q.
#[inline]
pub(crate) fn rotation_matrix(q: &Quaternion<f64>) -> Matrix3<f64> {
    let (w, i, j, k) = (q.w, q.i, q.j, q.k);
    let (ww, ii, jj, kk) = (w * w, i * i, j * j, k * k);
    let s = 1.0 / (ww + ii + jj + kk);
    let d = 2.0 * s;
    let (ij, wk, ik, wj, jk, wi) = (i * j, w * k, i * k, w * j, j * k, w * i);
    Matrix3::new(
        (ww + ii - jj - kk) * s,
        (ij - wk) * d,
        (ik + wj) * d,
        (ij + wk) * d,
        (ww - ii + jj - kk) * s,
        (jk - wi) * d,
        (ik - wj) * d,
        (jk + wi) * d,
        (ww - ii - jj + kk) * s,
    )
}

/// What RK4 integrates: a fixed number of reals, [`X`] or a plain array of them.
pub(crate) trait Reals<const N: usize> {
    /// The reals.
    fn reals(&self) -> &[f64; N];
    /// The reals, mutably.
    fn reals_mut(&mut self) -> &mut [f64; N];
    /// A state of these reals.
    fn of_reals(a: [f64; N]) -> Self;
}

impl Reals<17> for X {
    #[inline(always)]
    fn reals(&self) -> &[f64; 17] {
        self.array()
    }
    #[inline(always)]
    fn reals_mut(&mut self) -> &mut [f64; 17] {
        self.array_mut()
    }
    #[inline(always)]
    fn of_reals(a: [f64; 17]) -> X {
        X::from_array(a)
    }
}

impl<const N: usize> Reals<N> for [f64; N] {
    #[inline(always)]
    fn reals(&self) -> &[f64; N] {
        self
    }
    #[inline(always)]
    fn reals_mut(&mut self) -> &mut [f64; N] {
        self
    }
    #[inline(always)]
    fn of_reals(a: [f64; N]) -> [f64; N] {
        a
    }
}

/// One classical fourth-order Runge–Kutta step of length `dt` for ẋ = f(x), in place.
///
/// Each stage is one fused pass over the reals (no temporaries per vector operation).
#[inline(always)]
pub(crate) fn rk4<const N: usize, S: Reals<N>>(x: &mut S, dt: f64, f: impl Fn(&S) -> S) {
    let stage = |x: &S, k: &S, h: f64| {
        let (x, k) = (x.reals(), k.reals());
        S::of_reals(std::array::from_fn(|i| x[i] + k[i] * h))
    };
    let k1 = f(x);
    let k2 = f(&stage(x, &k1, dt / 2.0));
    let k3 = f(&stage(x, &k2, dt / 2.0));
    let k4 = f(&stage(x, &k3, dt));
    let (k1, k2, k3, k4) = (k1.reals(), k2.reals(), k3.reals(), k4.reals());
    let h = dt / 6.0;
    for (i, xi) in x.reals_mut().iter_mut().enumerate() {
        *xi += (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * h;
    }
}

/// The same step as [`rk4`], to the last bit, with the four stages as a loop: `f` is then
/// compiled once rather than four times. For a large `f` (the multibody model) that halves
/// the code a step runs through, which then stays in the processor's instruction caches when
/// another thread shares the core; for a small one the written-out stages are faster.
#[inline(always)]
pub(crate) fn rk4_looped<const N: usize, S: Reals<N>>(x: &mut S, dt: f64, f: impl Fn(&S) -> S) {
    let x0 = *x.reals();
    let mut k = [[0.0; N]; 4];
    let mut input = S::of_reals(x0);
    // Each stage's successor starts from x + k·h.
    let next_h = [dt / 2.0, dt / 2.0, dt];
    for s in 0..4 {
        k[s] = *f(&input).reals();
        if s < 3 {
            let h = next_h[s];
            input = S::of_reals(std::array::from_fn(|i| x0[i] + k[s][i] * h));
        }
    }
    // rk4's final combination, written out again: through a helper shared with rk4 the
    // compiler laid the loop out worse (3,417 instructions a multibody step against 3,345).
    let [k1, k2, k3, k4] = &k;
    let h = dt / 6.0;
    for (i, xi) in x.reals_mut().iter_mut().enumerate() {
        *xi += (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * h;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalising_brings_the_attitude_to_unit_length_whatever_it_was_off_by() {
        let q = UnitQuaternion::from_euler_angles(0.3, -0.2, 2.0);
        // From rounding-sized errors (the one-step path) to gross ones (square root).
        for e in [0.0_f64, 1e-16, -3e-12, 9e-9, -9e-9, 1.1e-8, 1e-6, -0.2, 3.0] {
            let mut x = X::at_rest(Vector3::zeros(), 0.0);
            let f = (1.0 + e).sqrt();
            for (i, v) in [q.w, q.i, q.j, q.k].into_iter().enumerate() {
                x.0[6 + i] = v * f;
            }
            x.normalize_attitude();
            let n = x.quat_raw().norm();
            assert!(
                (n - 1.0).abs() <= 2.0 * f64::EPSILON,
                "off by {e}: |q| = {n}"
            );
            let moved = (x.quat_raw().coords - q.coords).amax();
            assert!(moved < 1e-15, "off by {e}: the rotation moved by {moved}");
        }
        // Nothing to scale: left as it is.
        let mut x = X::at_rest(Vector3::zeros(), 0.0);
        x.0.fixed_rows_mut::<4>(6).fill(0.0);
        x.normalize_attitude();
        assert_eq!(x.quat_raw().norm(), 0.0);
    }

    #[test]
    fn the_looped_stages_give_the_written_out_step_to_the_last_bit() {
        // A nonlinear, coupled right-hand side, so that every stage's input matters.
        let f = |x: &[f64; 3]| {
            [
                x[1] * x[2].cos(),
                -x[0] * x[0] + 0.3 * x[2],
                (x[0] * x[1]).sin(),
            ]
        };
        let (mut a, mut b) = ([0.7, -1.3, 2.1], [0.7, -1.3, 2.1]);
        for _ in 0..1000 {
            rk4(&mut a, 1e-2, f);
            rk4_looped(&mut b, 1e-2, f);
        }
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        // And the step is RK4's: against a step a quarter as long, the error falls 16 times.
        let one = |dt: f64, n: usize| {
            let mut x = [0.7, -1.3, 2.1];
            for _ in 0..n {
                rk4_looped(&mut x, dt, f);
            }
            x
        };
        let (coarse, fine, finest) = (one(0.1, 10), one(0.025, 40), one(0.00625, 160));
        let ratio = (coarse[0] - fine[0]).abs() / (fine[0] - finest[0]).abs();
        assert!((200.0..300.0).contains(&ratio), "ratio {ratio}");
    }
}
