//! The error-state Kalman filter's arithmetic: the nominal state, its strapdown prediction,
//! the covariance prediction written out block by block, scalar fusion and resets.
//!
//! Error state (15): attitude error φ in the world frame (q_true = Exp(φ) ⊗ q), velocity,
//! position, gyro bias, accelerometer bias — blocks 0 to 4 of three each. With the error in
//! the world frame the attitude block of the transition is the identity, and the transition
//! F = I + A·dt has only seven non-trivial 3×3 blocks, so F·P·Fᵀ is thirty 3×3 products
//! rather than two dense 15×15 ones.

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

/// The number of error states.
pub(crate) const N: usize = 15;
/// The error state's blocks: first index of each.
pub(crate) const ATT: usize = 0;
pub(crate) const VEL: usize = 3;
pub(crate) const POS: usize = 6;
pub(crate) const GYRO_BIAS: usize = 9;
pub(crate) const ACCEL_BIAS: usize = 12;

/// The covariance of the error state.
pub(crate) type Cov = SMatrix<f64, N, N>;

/// The estimated (nominal) state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Nominal {
    /// Attitude, body FRD to world NED.
    pub q: UnitQuaternion<f64>,
    /// Velocity NED, m/s.
    pub v: Vector3<f64>,
    /// Position NED, m.
    pub p: Vector3<f64>,
    /// Gyro bias, rad/s.
    pub gyro_bias: Vector3<f64>,
    /// Accelerometer bias, m/s².
    pub accel_bias: Vector3<f64>,
}

/// The process noise of one prediction, as PX4's EKF2 models it: standard deviations of the
/// gyro and accelerometer samples (rad/s, m/s²) and the rates their biases wander at
/// (rad/s², m/s³), each variance growing with (σ·dt)².
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ProcessNoise {
    pub gyro: f64,
    pub accel: f64,
    pub gyro_bias: f64,
    pub accel_bias: f64,
}

/// The skew-symmetric matrix of `v`: [v]× w = v × w.
#[inline]
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// One strapdown step of the nominal state on the bias-corrected increments `dtheta` (rad)
/// and `dvel` (m/s, in the body frame of the interval's start) over `dt` s, with gravity `g` m/s² down. Returns the velocity increment
/// in the world frame (specific force × dt), which the covariance prediction needs.
pub(crate) fn predict_state(
    x: &mut Nominal,
    dtheta: &Vector3<f64>,
    dvel: &Vector3<f64>,
    dt: f64,
    g: f64,
) -> Vector3<f64> {
    let dv_world = x.q.transform_vector(dvel);
    let v0 = x.v;
    x.v += dv_world + Vector3::new(0.0, 0.0, g * dt);
    x.p += (v0 + x.v) * (0.5 * dt);
    x.q = UnitQuaternion::new_normalize(
        *(x.q * UnitQuaternion::from_scaled_axis(*dtheta)).quaternion(),
    );
    dv_world
}

/// The 3×3 block (`i`, `j`) of `p`.
#[inline]
fn block(p: &Cov, i: usize, j: usize) -> Matrix3<f64> {
    p.fixed_view::<3, 3>(3 * i, 3 * j).into_owned()
}

/// P ← F·P·Fᵀ + Q for one prediction with attitude `r` (body to world, at the start of the
/// interval), world velocity increment `dv_world` and length `dt`.
pub(crate) fn predict_covariance(
    p: &mut Cov,
    r: &Matrix3<f64>,
    dv_world: &Vector3<f64>,
    dt: f64,
    noise: &ProcessNoise,
) {
    // F's blocks besides the identities: F03 = −R·dt, F10 = −[Δv]×, F14 = −R·dt, F21 = I·dt.
    let r_dt = r * dt;
    let dv_x = skew(dv_world);
    let old: &Cov = p;
    let b: [[Matrix3<f64>; 5]; 5] =
        std::array::from_fn(|i| std::array::from_fn(|j| block(old, i, j)));
    // A = F·P, row block by row block.
    let a: [[Matrix3<f64>; 5]; 5] = std::array::from_fn(|j| {
        // (Built column-wise: a[j][i] holds A_ij, transposed back below.)
        let col = |i: usize| b[i][j];
        [
            col(0) - r_dt * col(3),
            col(1) - dv_x * col(0) - r_dt * col(4),
            col(2) + col(1) * dt,
            col(3),
            col(4),
        ]
    });
    let a_ij = |i: usize, j: usize| a[j][i];
    let r_dt_t = r_dt.transpose();
    for i in 0..5 {
        // P' = A·Fᵀ, column block by column block.
        let (a0, a1, a2, a3, a4) = (a_ij(i, 0), a_ij(i, 1), a_ij(i, 2), a_ij(i, 3), a_ij(i, 4));
        let cols = [
            a0 - a3 * r_dt_t,
            a1 + a0 * dv_x - a4 * r_dt_t,
            a2 + a1 * dt,
            a3,
            a4,
        ];
        for (j, c) in cols.iter().enumerate() {
            p.fixed_view_mut::<3, 3>(3 * i, 3 * j).copy_from(c);
        }
    }
    let dt2 = dt * dt;
    let q = [
        noise.gyro * noise.gyro * dt2,
        noise.accel * noise.accel * dt2,
        0.0,
        noise.gyro_bias * noise.gyro_bias * dt2,
        noise.accel_bias * noise.accel_bias * dt2,
    ];
    for (blk, var) in q.iter().enumerate() {
        for k in 0..3 {
            p[(3 * blk + k, 3 * blk + k)] += var;
        }
    }
    symmetrise(p);
}

/// Makes `p` exactly symmetric (the mean of it and its transpose), which rounding erodes.
pub(crate) fn symmetrise(p: &mut Cov) {
    for i in 0..N {
        for j in (i + 1)..N {
            let m = 0.5 * (p[(i, j)] + p[(j, i)]);
            p[(i, j)] = m;
            p[(j, i)] = m;
        }
    }
}

/// The outcome of testing one scalar observation against the filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Test {
    /// The innovation, measured minus predicted.
    pub innovation: f64,
    /// Its variance, H·P·Hᵀ + R.
    pub variance: f64,
    /// innovation² / (gate² · variance): above 1 fails the gate (ESTIMATOR_STATUS's ratio).
    pub ratio: f64,
}

/// The innovation test of a direct observation of error state `k` with innovation `y`,
/// observation variance `r` and gate `gate` (standard deviations).
pub(crate) fn test_direct(p: &Cov, k: usize, y: f64, r: f64, gate: f64) -> Test {
    let variance = p[(k, k)] + r;
    Test {
        innovation: y,
        variance,
        ratio: y * y / (gate * gate * variance),
    }
}

/// Fuses a direct observation of error state `k` (H = ±e_k folded into `y`) of innovation `y`
/// and variance `r`; returns the error-state correction. P ← P − P·eₖ·eₖᵀ·P / S.
pub(crate) fn fuse_direct(p: &mut Cov, k: usize, y: f64, r: f64) -> SVector<f64, N> {
    let s = p[(k, k)] + r;
    let pk: SVector<f64, N> = p.column(k).into_owned();
    let gain = pk / s;
    for j in 0..N {
        for i in 0..N {
            p[(i, j)] -= gain[i] * pk[j];
        }
    }
    gain * y
}

/// Applies an error-state correction to the nominal state.
pub(crate) fn inject(x: &mut Nominal, dx: &SVector<f64, N>) {
    let phi = Vector3::new(dx[ATT], dx[ATT + 1], dx[ATT + 2]);
    x.q = UnitQuaternion::from_scaled_axis(phi) * x.q;
    x.v += dx.fixed_rows::<3>(VEL);
    x.p += dx.fixed_rows::<3>(POS);
    x.gyro_bias += dx.fixed_rows::<3>(GYRO_BIAS);
    x.accel_bias += dx.fixed_rows::<3>(ACCEL_BIAS);
}

/// Forgets every correlation of error states `first..first + len` and gives each variance
/// `var`: what a reset of those states to a measurement leaves.
pub(crate) fn reset_block(p: &mut Cov, first: usize, len: usize, var: f64) {
    for k in first..first + len {
        for j in 0..N {
            p[(k, j)] = 0.0;
            p[(j, k)] = 0.0;
        }
        p[(k, k)] = var;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// F for one prediction, dense, from its definition.
    fn dense_f(r: &Matrix3<f64>, dv: &Vector3<f64>, dt: f64) -> Cov {
        let mut f = Cov::identity();
        f.fixed_view_mut::<3, 3>(ATT, GYRO_BIAS)
            .copy_from(&(-r * dt));
        f.fixed_view_mut::<3, 3>(VEL, ATT).copy_from(&(-skew(dv)));
        f.fixed_view_mut::<3, 3>(VEL, ACCEL_BIAS)
            .copy_from(&(-r * dt));
        f.fixed_view_mut::<3, 3>(POS, VEL)
            .copy_from(&(Matrix3::identity() * dt));
        f
    }

    #[test]
    fn the_block_covariance_prediction_is_the_dense_one() {
        // A full, symmetric, positive definite P.
        let m = Cov::from_fn(|i, j| {
            ((i * 7 + j * 3) % 11) as f64 * 0.01 + if i == j { 1.0 } else { 0.0 }
        });
        let mut p = m * m.transpose();
        let r = *UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1)
            .to_rotation_matrix()
            .matrix();
        let dv = Vector3::new(0.02, -0.05, -0.098);
        let noise = ProcessNoise {
            gyro: 0.015,
            accel: 0.35,
            gyro_bias: 0.001,
            accel_bias: 0.003,
        };
        let dt = 0.008;
        let f = dense_f(&r, &dv, dt);
        let mut expected = f * p * f.transpose();
        for (blk, s) in [
            (0, noise.gyro),
            (1, noise.accel),
            (3, noise.gyro_bias),
            (4, noise.accel_bias),
        ] {
            for k in 0..3 {
                expected[(3 * blk + k, 3 * blk + k)] += (s * dt).powi(2);
            }
        }
        predict_covariance(&mut p, &r, &dv, dt, &noise);
        assert!((p - expected).amax() < 1e-12, "{}", (p - expected).amax());
    }

    #[test]
    fn fusing_a_direct_observation_shrinks_its_variance_as_kalman_says() {
        let mut p = Cov::identity() * 4.0;
        p[(POS, VEL)] = 1.0;
        p[(VEL, POS)] = 1.0;
        let dx = fuse_direct(&mut p, POS, 2.0, 4.0);
        // Half the variance, half the innovation, and the correlated velocity moved too.
        assert!((p[(POS, POS)] - 2.0).abs() < 1e-12);
        assert!((dx[POS] - 1.0).abs() < 1e-12);
        assert!((dx[VEL] - 0.25).abs() < 1e-12);
        let t = test_direct(&p, POS, 3.0, 1.0, 2.0);
        assert!((t.ratio - 9.0 / (4.0 * 3.0)).abs() < 1e-12);
    }
}
