//! The attitude as the controller, the autopilot and telemetry read it: ZYX Euler angles and
//! two entries of the rotation matrix, taken from the quaternion once per step.

use super::trig;
use nalgebra::{Quaternion, Vector3};
use std::f64::consts::FRAC_PI_2;

/// Euler angles of an attitude, with what the controller takes from the same matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EulerAngles {
    /// Roll, pitch, yaw (ZYX), rad: nalgebra's `euler_angles` to rounding.
    pub rad: Vector3<f64>,
    /// sin ψ and cos ψ of the yaw (for rotations into the heading frame), without
    /// trigonometry.
    pub yaw_sin_cos: (f64, f64),
    /// cos(roll)·cos(pitch), R₂₂: the vertical component of the body z axis.
    pub tilt_cos: f64,
}

impl EulerAngles {
    /// Level, heading north.
    pub const LEVEL: EulerAngles = EulerAngles {
        rad: Vector3::new(0.0, 0.0, 0.0),
        yaw_sin_cos: (0.0, 1.0),
        tilt_cos: 1.0,
    };

    /// The angles of the unit quaternion `q` (body to world).
    ///
    /// They are nalgebra's `euler_angles`, from the few matrix entries they need and without
    /// its divisions by cos θ (atan2 does not need them), with the faster [`trig::atan2`]; at
    /// gimbal lock (|R₂₀| = 1) yaw is 0, as there.
    #[inline]
    pub fn of(q: &Quaternion<f64>) -> EulerAngles {
        let (w, i, j, k) = (q.w, q.i, q.j, q.k);
        // R = Rz(ψ)·Ry(θ)·Rx(φ); R₂₂ = cos φ·cos θ.
        let r22 = 1.0 - 2.0 * (i * i + j * j);
        let r20 = 2.0 * (i * k - w * j);
        if r20.abs() < 1.0 {
            // (R₀₀, R₁₀) = cos θ·(cos ψ, sin ψ), with cos θ > 0.
            let r00 = 1.0 - 2.0 * (j * j + k * k);
            let r10 = 2.0 * (i * j + w * k);
            let r21 = 2.0 * (j * k + w * i);
            let yaw = trig::atan2(r10, r00);
            let norm = (r00 * r00 + r10 * r10).sqrt();
            let yaw_sin_cos = if norm > 0.0 {
                let inv = 1.0 / norm;
                (r10 * inv, r00 * inv)
            } else {
                yaw.sin_cos()
            };
            EulerAngles {
                rad: Vector3::new(trig::atan2(r21, r22), -r20.asin(), yaw),
                yaw_sin_cos,
                tilt_cos: r22,
            }
        } else {
            let r01 = 2.0 * (i * j - w * k);
            let r02 = 2.0 * (i * k + w * j);
            let rad = if r20 <= -1.0 {
                Vector3::new(r01.atan2(r02), FRAC_PI_2, 0.0)
            } else {
                Vector3::new(-(-r01).atan2(-r02), -FRAC_PI_2, 0.0)
            };
            EulerAngles {
                rad,
                yaw_sin_cos: (0.0, 1.0),
                tilt_cos: r22,
            }
        }
    }
}
