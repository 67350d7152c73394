"""Proof that :mod:`validation.control` is a faithful port of svquad's controller.

svquad's own trace (written at the step rate, so that every controller update is seen) is
replayed through the Python runner and controller: at every step the port reads the state
svquad's controller read (trace row k) and its outputs are compared with what svquad
commanded over that step (trace row k+1: with no motor lag the actual thrusts t1..t4 are the
commands; the attitude and plate setpoints and the plate forces are logged as flown). The
port's integrators run on their own through the whole scenario, so a wrong gain, sign, limit,
integrator rule, event time or reset shows up as a growing error.

The trace is read with twelve decimals and carries the plate velocities (which the plate
PID's D term needs), so the port reads the state to within 5e-13 of what svquad's controller
read, and what is left of the differences is the rounding of two implementations of the same
arithmetic, amplified by the gains.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scenario import SVQUAD_COLUMNS, Scenario, Trace, simulate


class ReplayPlant:
    """A "plant" that replays a recorded svquad trace (a row at every step)."""

    def __init__(self, trace: Trace):
        self.k = 0
        self.plate_vel = [trace["ep1_vel_mps"], trace["ep2_vel_mps"]]
        self._rows = np.stack(
            [
                trace[c]
                # The state columns, n_m … ep2_m.
                for c in SVQUAD_COLUMNS[1:15]
            ],
            axis=1,
        )

    def place(self, pos_ned, yaw):
        pass

    def set_plates(self, r):
        pass

    def measured_tuple(self):
        x = self._rows[self.k]
        return (
            tuple(x[0:3]),
            tuple(x[3:6]),
            tuple(x[6:9]),
            tuple(x[9:12]),
            tuple(x[12:14]),
            (self.plate_vel[0][self.k], self.plate_vel[1][self.k]),
        )

    def step(self, thrust_cmd, plate_force):
        self.k += 1


@dataclass
class Fidelity:
    """Largest differences between the port's outputs and svquad's, over a whole run."""

    thrust_n: float
    attitude_sp_rad: float
    plate_sp_m: float
    plate_force_n: float
    open_loop_mismatches: int
    nan_mismatches: int
    rows: int

    def __str__(self) -> str:
        return (
            f"thrust {self.thrust_n:.1e} N, attitude sp {self.attitude_sp_rad:.1e} rad, plate sp "
            f"{self.plate_sp_m:.1e} m, plate force {self.plate_force_n:.1e} N over {self.rows} steps"
        )


def replay(scenario: Scenario, params: dict, sv: Trace) -> Fidelity:
    """Replays svquad's trace ``sv`` (a row at every step) through the controller port."""
    rate = float(int(params["SIM_RATE_HZ"]))
    if len(sv) < 3 or abs((sv.t[1] - sv.t[0]) * rate - 1.0) > 1e-6:
        raise ValueError(
            "the fidelity check needs the trace at the step rate (output_rate_hz = SIM_RATE_HZ)"
        )
    if float(params.get("SIM_MOT_TAU", 0.0)) != 0.0:
        raise ValueError("with motor lag the trace's thrusts are not the commands")
    port = simulate(scenario, params, ReplayPlant(sv))
    if len(port) != len(sv):
        raise AssertionError(f"the port took {len(port) - 1} steps, svquad {len(sv) - 1}")
    # Row 0 shows what the first step will fly, computed on a copy: compare from row 1 on.
    s = slice(1, None)

    def maxdiff(cols):
        worst = 0.0
        nan_bad = 0
        for c in cols:
            a, b = port[c][s], sv[c][s]
            both_nan = np.isnan(a) & np.isnan(b)
            nan_bad += int(np.count_nonzero(np.isnan(a) != np.isnan(b)))
            d = np.abs(a - b)[~both_nan & ~np.isnan(a) & ~np.isnan(b)]
            if d.size:
                worst = max(worst, float(d.max()))
        return worst, nan_bad

    thrust, n1 = maxdiff(["t1_n", "t2_n", "t3_n", "t4_n"])
    att, n2 = maxdiff(["roll_sp_rad", "pitch_sp_rad", "yaw_sp_rad"])
    psp, n3 = maxdiff(["ep1_sp_m", "ep2_sp_m"])
    force, n4 = maxdiff(["ep1_force_n", "ep2_force_n"])
    open_bad = int(np.count_nonzero(port["open_loop"][s] != sv["open_loop"][s]))
    return Fidelity(thrust, att, psp, force, open_bad, n1 + n2 + n3 + n4, len(sv))
