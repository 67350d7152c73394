"""Per-channel agreement between two traces of the same scenario.

The svquad trace (any output rate) is compared with the MuJoCo trace (a row at every step)
at svquad's row times. Channels:

* ``pos``: distance between the shell-centre positions, m; ``n``, ``e``, ``d`` per axis;
* ``roll``, ``pitch``, ``yaw``: ZYX Euler angles, differences wrapped to (−π, π], rad;
* ``att``: the angle of the rotation between the two attitudes, rad (free of Euler
  singularities and wrapping; svquad's attitude is rebuilt from its Euler angles);
* ``vel``: distance between the velocities, m/s;
* ``ep1``, ``ep2``: plate positions, m; ``com``: COM in the body frame (x, y), m.

Each channel gives its largest and its RMS error over the run.

The suite reads svquad's trace with twelve decimals (:data:`validation.svquad.DECIMALS`), so
two identical trajectories differ by up to 5e-13 in every column: that is the floor of every
figure here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frames import attitude_error_rad, rot_from_euler_arrays, wrap_pi
from .scenario import Trace

CHANNELS = ("pos", "n", "e", "d", "vel", "roll", "pitch", "yaw", "att", "ep1", "ep2", "com")


@dataclass
class Stat:
    max: float
    rms: float

    def __str__(self) -> str:
        return f"{self.max:.2e} / {self.rms:.2e}"


def errors(sv: Trace, mj: Trace, rate_hz: float) -> dict[str, np.ndarray]:
    """Per-row error series of every channel (svquad's rows; MuJoCo at the same times)."""
    m = mj.rows_at(sv.t, rate_hz)
    dpos = np.stack([sv[c] - m[c] for c in ("n_m", "e_m", "d_m")], axis=1)
    dvel = np.stack([sv[c] - m[c] for c in ("vn_mps", "ve_mps", "vd_mps")], axis=1)
    ra = rot_from_euler_arrays(sv["roll_rad"], sv["pitch_rad"], sv["yaw_rad"])
    rb = rot_from_euler_arrays(m["roll_rad"], m["pitch_rad"], m["yaw_rad"])
    dcom = np.stack([sv[c] - m[c] for c in ("com_x_m", "com_y_m")], axis=1)
    return {
        "t": sv.t,
        "pos": np.linalg.norm(dpos, axis=1),
        "n": np.abs(dpos[:, 0]),
        "e": np.abs(dpos[:, 1]),
        "d": np.abs(dpos[:, 2]),
        "vel": np.linalg.norm(dvel, axis=1),
        "roll": np.abs(wrap_pi(sv["roll_rad"] - m["roll_rad"])),
        "pitch": np.abs(wrap_pi(sv["pitch_rad"] - m["pitch_rad"])),
        "yaw": np.abs(wrap_pi(sv["yaw_rad"] - m["yaw_rad"])),
        "att": attitude_error_rad(ra, rb),
        "ep1": np.abs(sv["ep1_m"] - m["ep1_m"]),
        "ep2": np.abs(sv["ep2_m"] - m["ep2_m"]),
        "com": np.linalg.norm(dcom, axis=1),
    }


def agreement(sv: Trace, mj: Trace, rate_hz: float, t_max: float | None = None) -> dict[str, Stat]:
    """Max and RMS error per channel (optionally only up to ``t_max``)."""
    e = errors(sv, mj, rate_hz)
    keep = np.ones_like(e["t"], dtype=bool) if t_max is None else e["t"] <= t_max + 1e-9
    return {
        c: Stat(float(np.max(e[c][keep])), float(np.sqrt(np.mean(e[c][keep] ** 2))))
        for c in CHANNELS
    }
