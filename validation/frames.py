"""Frames: svquad's NED world / FRD body and MuJoCo's z-up ENU world / FLU body.

svquad works in local NED (x north, y east, z down) with an FRD body (x forward, y right,
z down); MuJoCo's gravity points along its world -z, so the MuJoCo model is built in ENU
(x east, y north, z up) with an FLU body (x forward, y left, z up), the ROS convention.
Both changes of axes are proper rotations (determinant +1), so cross products, torques and
angular velocities convert with the same matrices as vectors:

* world:  p_enu = A·p_ned,  A = [[0,1,0],[1,0,0],[0,0,-1]]   (A = Aᵀ = A⁻¹)
* body:   v_flu = B·v_frd,  B = diag(1,-1,-1)                (B = Bᵀ = B⁻¹)
* attitude (body to world): R_enu_flu = A·R_ned_frd·B, and back R_ned_frd = A·R_enu_flu·B.

Consequences used in the model: a thrust along FRD −z is along FLU +z; a yaw reaction torque
about FRD z (down) changes sign about FLU z (up); EP1, which slides along FRD +y, slides along
FLU −y; EP2 slides along x in both. Diagonal inertias are unchanged (B·diag·B = diag).
"""

from __future__ import annotations

import math

import numpy as np

A = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
B = np.diag([1.0, -1.0, -1.0])


def ned_to_enu(v):
    """A world vector NED -> ENU (and, A being its own inverse, ENU -> NED)."""
    return (v[1], v[0], -v[2])


enu_to_ned = ned_to_enu


def frd_to_flu(v):
    """A body vector FRD -> FLU (and back)."""
    return (v[0], -v[1], -v[2])


flu_to_frd = frd_to_flu


def rot_ned_to_enu(r_ned: np.ndarray) -> np.ndarray:
    """Body-to-world rotation in NED/FRD -> in ENU/FLU (and back: the map is an involution)."""
    return A @ r_ned @ B


rot_enu_to_ned = rot_ned_to_enu


def euler_zyx(r: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw of R = Rz(ψ)·Ry(θ)·Rx(φ), as nalgebra's ``euler_angles`` gives them."""
    s = r[2, 0]
    if abs(s) < 1.0:
        pitch = -math.asin(s)
        c = math.cos(pitch)
        roll = math.atan2(r[2, 1] / c, r[2, 2] / c)
        yaw = math.atan2(r[1, 0] / c, r[0, 0] / c)
        return roll, pitch, yaw
    if s <= -1.0:
        return math.atan2(r[0, 1], r[0, 2]), math.pi / 2, 0.0
    return -math.atan2(-r[0, 1], -r[0, 2]), -math.pi / 2, 0.0


def rot_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw)·Ry(pitch)·Rx(roll), body to world."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rot_from_euler_arrays(roll, pitch, yaw) -> np.ndarray:
    """Rotation matrices (N, 3, 3) for arrays of ZYX Euler angles."""
    roll, pitch, yaw = (np.asarray(a, dtype=float) for a in (roll, pitch, yaw))
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    r = np.empty(roll.shape + (3, 3))
    r[..., 0, 0] = cy * cp
    r[..., 0, 1] = cy * sp * sr - sy * cr
    r[..., 0, 2] = cy * sp * cr + sy * sr
    r[..., 1, 0] = sy * cp
    r[..., 1, 1] = sy * sp * sr + cy * cr
    r[..., 1, 2] = sy * sp * cr - cy * sr
    r[..., 2, 0] = -sp
    r[..., 2, 1] = cp * sr
    r[..., 2, 2] = cp * cr
    return r


def attitude_error_rad(ra: np.ndarray, rb: np.ndarray) -> np.ndarray:
    """Angle of the rotation between two attitudes (N, 3, 3) each, rad, in [0, π].

    Computed as 2·asin(‖Ra − Rb‖_F / √8), which is exact and well conditioned for small angles
    (unlike arccos of the trace)."""
    d = np.linalg.norm((ra - rb).reshape(ra.shape[:-2] + (9,)), axis=-1)
    return 2.0 * np.arcsin(np.clip(d / math.sqrt(8.0), 0.0, 1.0))


def wrap_pi(a):
    """Wraps angles to (−π, π] (the same rule as ``control::wrap_pi``); works on arrays."""
    w = np.mod(np.asarray(a, dtype=float) + math.pi, 2.0 * math.pi) - math.pi
    return np.where(w <= -math.pi, w + 2.0 * math.pi, w)
