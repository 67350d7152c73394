"""Scenario files, and a port of svquad's scenario runner (``src/scenario/runner.rs``).

:func:`simulate` flies a scenario on any plant with the small interface of
:class:`validation.mjplant.MujocoPlant` (``place``, ``set_plates``, ``measured_tuple``,
``step``), with the controller port of :mod:`validation.control`: the same start, the same
default hold, the same events applied at the same steps, the same open-loop drives (the
controller still runs and flies the plates), the same integrator reset on ``closed_loop``.
The trace it returns has a row at every step, with svquad's row semantics: row k is the
state at t = k·dt with the thrusts, plate forces and setpoints of the step that ended there.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .control import Controller, ControllerConfig, Measured, PlateSetpoint, Setpoint
from .params import load_params, resolve

# svquad's trace columns (the README's "Trace columns"), then the extras only the validation has.
SVQUAD_COLUMNS = [
    "t_s",
    "n_m",
    "e_m",
    "d_m",
    "vn_mps",
    "ve_mps",
    "vd_mps",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
    "p_radps",
    "q_radps",
    "r_radps",
    "ep1_m",
    "ep2_m",
    "t1_n",
    "t2_n",
    "t3_n",
    "t4_n",
    "com_x_m",
    "com_y_m",
    "alt_m",
    "roll_sp_rad",
    "pitch_sp_rad",
    "yaw_sp_rad",
    "ep1_sp_m",
    "ep2_sp_m",
    "ep1_force_n",
    "ep2_force_n",
    "ep1_vel_mps",
    "ep2_vel_mps",
    "open_loop",
]
EXTRA_COLUMNS = ("qw", "qx", "qy", "qz", "com_z_m")
COLUMNS = SVQUAD_COLUMNS + list(EXTRA_COLUMNS)


@dataclass
class Scenario:
    origin: str
    duration_s: float
    output_rate_hz: float
    model: str | None
    params: dict
    start: dict
    events: list = field(default_factory=list)  # (t_s, kind, value)

    def resolved_params(self, base: dict | None = None) -> dict:
        return resolve(base if base is not None else load_params(), self.params, self.model)


ACTIONS = [
    "attitude",
    "position",
    "velocity",
    "altitude_m",
    "climb_rate_mps",
    "yaw_rad",
    "yaw_rate_radps",
    "plates",
    "plate_mode",
    "thrusts_n",
    "thrusts_sine",
    "closed_loop",
]


def parse_scenario(text: str, origin: str = "<scenario>") -> Scenario:
    """A scenario from its TOML text (svquad validates the format; this only reads it)."""
    raw = tomllib.loads(text)
    st = raw.get("start", {})
    if st.get("on_ground", False) or "altitude_m" not in st:
        altitude = 0.0
    else:
        altitude = float(st["altitude_m"])
    start = {
        "altitude_m": altitude,
        "north_m": float(st.get("north_m", 0.0)),
        "east_m": float(st.get("east_m", 0.0)),
        "yaw_rad": float(st.get("yaw_rad", 0.0)),
        "plates_m": [float(st.get("ep1_m", 0.0)), float(st.get("ep2_m", 0.0))],
    }
    events = []
    for ev in raw.get("event", []):
        keys = [k for k in ev if k != "t_s"]
        if len(keys) != 1 or keys[0] not in ACTIONS:
            raise ValueError(f"{origin}: event {ev} must have exactly one action")
        events.append((float(ev["t_s"]), keys[0], ev[keys[0]]))
    return Scenario(
        origin=origin,
        duration_s=float(raw["duration_s"]),
        output_rate_hz=float(raw.get("output_rate_hz", 50.0)),
        model=raw.get("model"),
        params=dict(raw.get("params", {})),
        start=start,
        events=events,
    )


def load_scenario(path: Path | str) -> Scenario:
    path = Path(path)
    return parse_scenario(path.read_text(), str(path))


def step_at_or_after(t_s: float, rate_hz: float) -> int:
    """The first step whose start time k·dt is at or after ``t_s`` (runner.rs)."""
    x = t_s * rate_hz
    nearest = math.floor(abs(x) + 0.5) * (1 if x >= 0 else -1)  # Rust's f64::round
    k = nearest if abs(x - nearest) < 1e-6 else math.ceil(x)
    return int(max(k, 0))


class Trace:
    """Columns of equal length (numpy arrays) by name, one row per step unless sub-sampled."""

    def __init__(self, columns: dict[str, np.ndarray], dt_s: float | None = None):
        self.columns = columns
        self.dt_s = dt_s

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    @property
    def t(self) -> np.ndarray:
        return self.columns["t_s"]

    def __len__(self) -> int:
        return len(self.t)

    def rows_at(self, times: np.ndarray, rate_hz: float) -> Trace:
        """The rows at ``times`` (each a whole step), for a trace that has every step."""
        idx = np.rint(np.asarray(times) * rate_hz).astype(int)
        return Trace({k: v[idx] for k, v in self.columns.items()}, self.dt_s)


def _apply(kind, value, k, sp: Setpoint, target_ne, plates: PlateSetpoint, drive, ctrl):
    if kind == "attitude":
        sp.horizontal = (
            "attitude",
            float(value.get("roll_rad", 0.0)),
            float(value.get("pitch_rad", 0.0)),
        )
    elif kind == "position":
        if "north_m" in value:
            target_ne[0] = float(value["north_m"])
        if "east_m" in value:
            target_ne[1] = float(value["east_m"])
        sp.horizontal = ("position", (target_ne[0], target_ne[1]), (0.0, 0.0))
    elif kind == "velocity":
        sp.horizontal = (
            "velocity",
            (float(value.get("north_mps", 0.0)), float(value.get("east_mps", 0.0))),
            (0.0, 0.0),
        )
    elif kind == "altitude_m":
        sp.vertical = ("altitude", float(value), 0.0)
    elif kind == "climb_rate_mps":
        sp.vertical = ("climb_rate", float(value))
    elif kind == "yaw_rad":
        sp.heading = ("angle", float(value))
    elif kind == "yaw_rate_radps":
        sp.heading = ("rate", float(value))
    elif kind == "plates":
        plates.mode = "manual"
        if "ep1_m" in value:
            plates.pos[0] = float(value["ep1_m"])
        if "ep2_m" in value:
            plates.pos[1] = float(value["ep2_m"])
    elif kind == "plate_mode":
        plates.mode = value
    elif kind == "thrusts_n":
        drive[:] = ["constant", [float(x) for x in value]]
    elif kind == "thrusts_sine":
        drive[:] = [
            "sine",
            k,
            [float(x) for x in value["mean_n"]],
            [float(x) for x in value["amplitude_n"]],
            2.0 * math.pi * float(value["freq_hz"]),
            [float(x) for x in value.get("phase_rad", [0.0] * 4)],
        ]
    elif kind == "closed_loop":
        if drive[0] != "closed":
            ctrl.reset()
        drive[:] = ["closed"]
    else:  # pragma: no cover - parse_scenario rejects it
        raise ValueError(kind)


def simulate(scenario: Scenario, params: dict, plant) -> Trace:
    """Flies ``scenario`` (``params`` already resolved) on ``plant``; a row at every step."""
    rate = float(int(params["SIM_RATE_HZ"]))
    dt = 1.0 / rate
    steps = step_at_or_after(scenario.duration_s, rate)
    st = scenario.start
    start_pos = (st["north_m"], st["east_m"], -st["altitude_m"])
    plant.place(start_pos, st["yaw_rad"])
    if st["plates_m"] != [0.0, 0.0]:
        plant.set_plates(st["plates_m"])

    ctrl = Controller(ControllerConfig.from_params(params))
    sp = Setpoint.hold(start_pos, st["yaw_rad"])
    target_ne = [start_pos[0], start_pos[1]]
    # SV_PLATE_MODE chooses the plate mode at the start (runner.rs, PlateMode::from_index).
    start_mode = {1: "assist", 2: "locked"}.get(int(params["SV_PLATE_MODE"]), "manual")
    plates = PlateSetpoint(start_mode, list(st["plates_m"]))
    # Who drives the motors: ["closed"], ["constant", thrusts] or
    # ["sine", start_step, mean, amplitude, omega, phase] (runner.rs's Drive).
    drive = ["closed"]
    event_steps = [step_at_or_after(t, rate) for t, _, _ in scenario.events]
    next_event = 0

    cols = {name: i for i, name in enumerate(COLUMNS)}
    data = np.full((steps + 1, len(COLUMNS)), np.nan)
    has_snapshot = hasattr(plant, "snapshot")

    def record(k: int, out, open_loop: bool, m: Measured):
        row = data[k]
        row[cols["t_s"]] = k * dt
        if has_snapshot:
            plant.snapshot(row, cols)
        else:
            row[1:4], row[4:7], row[7:10], row[10:13] = m.pos_ned, m.vel_ned, m.euler, m.omega_frd
            row[13:15] = m.plate_pos
        row[cols["alt_m"]] = -row[cols["d_m"]]
        if not open_loop:
            row[22:25] = out.attitude_sp
        row[25:27] = out.plate_sp
        row[27:29] = out.plate_force
        row[cols["open_loop"]] = 1.0 if open_loop else 0.0
        row[cols["t1_n"] : cols["t4_n"] + 1] = (
            plant.thrust if hasattr(plant, "thrust") else out.thrust_cmd
        )

    last = None
    last_open = False
    for k in range(steps):
        while next_event < len(scenario.events) and event_steps[next_event] <= k:
            _, kind, value = scenario.events[next_event]
            _apply(kind, value, k, sp, target_ne, plates, drive, ctrl)
            next_event += 1
        m = Measured(*plant.measured_tuple())
        if k == 0:
            first = ctrl.clone().update(sp, plates, m, dt)
            record(0, first, drive[0] != "closed", m)
        else:
            record(k, last, last_open, m)
        out = ctrl.update(sp, plates, m, dt)
        if drive[0] == "constant":
            out.thrust_cmd = list(drive[1])
        elif drive[0] == "sine":
            _, start_step, mean, amp, w, ph = drive
            tau = (k - start_step) / rate
            out.thrust_cmd = [mean[i] + amp[i] * math.sin(w * tau + ph[i]) for i in range(4)]
        plant.step(out.thrust_cmd, out.plate_force)
        last = out
        last_open = drive[0] != "closed"
    m = Measured(*plant.measured_tuple())
    record(
        steps, last if last is not None else ctrl.clone().update(sp, plates, m, dt), last_open, m
    )
    return Trace({name: data[:, i] for name, i in cols.items()}, dt)
