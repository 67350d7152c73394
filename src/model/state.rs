//! The integrated state vector and the fixed-step RK4 integrator.
//!
//! Layout of [`X`] (17 reals): position NED (0..3), velocity NED (3..6), attitude quaternion
//! w, i, j, k (6..10), body rates FRD (10..13), plate positions (13..15), plate velocities
//! (15..17). The quaternion is integrated as four reals (q̇ = ½·q⊗ω, exact kinematics with
//! no gimbal lock) and renormalised after each step.

use nalgebra::{Quaternion, SVector, UnitQuaternion, Vector2, Vector3};

/// The plant's integrated state (see the module documentation for the layout).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct X(pub SVector<f64, 17>);

/// Inputs held constant over one step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Inputs {
    pub thrust_n: [f64; 4],
    pub plate_force_n: [f64; 2],
    pub wind_ned: Vector3<f64>,
    /// Total thrust, N.
    pub total_thrust_n: f64,
    /// Torque of the thrusts and propeller reactions about the shell centre, FRD, N·m; the
    /// torque about any body point c follows as this − c × (0, 0, −T).
    pub rotor_torque_o: Vector3<f64>,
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
        let n = self.quat_raw().norm();
        if n > 0.0 {
            self.0.fixed_rows_mut::<4>(6).scale_mut(1.0 / n);
        }
    }

    /// Builds a derivative vector from its parts.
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
        let qd = q * Quaternion::from_parts(0.0, omega_frd) * 0.5;
        let mut d = SVector::<f64, 17>::zeros();
        d.fixed_rows_mut::<3>(0).copy_from(&vel_ned);
        d.fixed_rows_mut::<3>(3).copy_from(&accel_ned);
        d[6] = qd.w;
        d[7] = qd.i;
        d[8] = qd.j;
        d[9] = qd.k;
        d.fixed_rows_mut::<3>(10).copy_from(&omega_dot);
        d.fixed_rows_mut::<2>(13).copy_from(&plate_vel);
        d.fixed_rows_mut::<2>(15).copy_from(&plate_acc);
        X(d)
    }
}

/// One classical fourth-order Runge–Kutta step of length `dt` for ẋ = f(x).
pub(crate) fn rk4(x: &X, dt: f64, f: impl Fn(&X) -> X) -> X {
    let k1 = f(x).0;
    let k2 = f(&X(x.0 + k1 * (dt / 2.0))).0;
    let k3 = f(&X(x.0 + k2 * (dt / 2.0))).0;
    let k4 = f(&X(x.0 + k3 * dt)).0;
    X(x.0 + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0))
}
