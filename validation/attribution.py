"""Experiments that take the paper model's discrepancies apart, one simplification at a time.

Each experiment changes one thing (a parameter override of svquad's paper run, or what
MuJoCo's controller is shown) and measures how much of the paper-vs-MuJoCo error goes away:

* :func:`plate_law` -- the paper drives a plate by r'' = U/w, independent of the shell. In
  the multibody world the actuator pushes plate and shell apart, so the plate's motion
  relative to the shell has the reduced mass w(m-w)/m: the paper run with the plate gains
  scaled by m/(m-w) (the same response for its own law) follows MuJoCo's plate.
* :func:`recoil` -- with no reaction on the shell, the paper's "shell-centre" position moves
  like the vehicle's COM: while the plate travels the shell recoils by w/m·Δr in MuJoCo; the
  paper position compared with MuJoCo's COM (less its start offset) loses that error.
* :func:`inertia_about_com` -- with EP1 held still at its stop the vehicle is a rigid body
  whose COM is c off the shell centre; the paper model rotates it with the inertia about the
  shell centre (too large by m·c² about x and z) and calls the COM's position the shell's.
  With SV_IS_XX/ZZ reduced by m·c² and MuJoCo's controller shown the COM's position, the two
  agree to the trace's rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cases import BY_NAME, mujoco_trace, params_for, rate_of, svquad_trace
from .compare import agreement
from .params import Airframe
from .scenario import simulate
from .svquad import run_scenario_text, with_top_keys


def _with_params(path, overrides: dict[str, float]) -> str:
    """The scenario text of ``path`` for the paper model at the step rate, with ``overrides``
    added to its ``[params]`` table (created if missing)."""
    lines = with_top_keys(path.read_text(), model="paper", output_rate_hz=1000.0).splitlines()
    extra = [f"{k} = {v!r}" for k, v in overrides.items()]
    for name in overrides:
        if any(ln.split("=")[0].strip() == name for ln in lines):
            raise ValueError(f"{path} already sets {name}")
    if "[params]" in (ln.strip() for ln in lines):
        i = [ln.strip() for ln in lines].index("[params]") + 1
        lines[i:i] = extra
    else:
        i = next(j for j, ln in enumerate(lines) if ln.lstrip().startswith("["))
        lines[i:i] = ["[params]", *extra, ""]
    return "\n".join(lines) + "\n"


@dataclass
class Row:
    """One channel of one experiment: the paper-vs-MuJoCo error, then after each change."""

    experiment: str
    case: str
    channel: str
    steps: list  # [(what was compared, largest error)], the first being the plain comparison
    note: str

    @property
    def before(self) -> float:
        return self.steps[0][1]

    @property
    def after(self) -> float:
        return self.steps[-1][1]


def plate_law(case_name: str = "ep1_step_10cm") -> list[Row]:
    case = BY_NAME[case_name]
    p = params_for(case, "paper")
    af = Airframe(p)
    w, m = af.m_plate[0], af.mass
    k = m / (m - w)
    mj = mujoco_trace(case_name)
    rate = rate_of(case)
    base = agreement(svquad_trace(case_name, "paper"), mj, rate)
    scaled = run_scenario_text(
        _with_params(case.path, {"SV_EP_P": p["SV_EP_P"] * k, "SV_EP_D": p["SV_EP_D"] * k})
    )
    after = agreement(scaled, mj, rate)
    note = f"paper run with SV_EP_P and SV_EP_D x m/(m-w) = {k:.4f}"
    return [
        Row(
            "plate law r'' = U/w: no reaction on the shell, so not the reduced mass w(m-w)/m",
            case_name,
            c,
            [("paper", base[c].max), ("paper, plate gains x m/(m-w)", after[c].max)],
            note,
        )
        for c in ("ep1", "ep2", "roll", "pitch")
        if base[c].max > 1e-6
    ]


def _com_world(tr) -> np.ndarray:
    from .frames import rot_from_euler_arrays

    r = rot_from_euler_arrays(tr["roll_rad"], tr["pitch_rad"], tr["yaw_rad"])
    c = np.stack([tr["com_x_m"], tr["com_y_m"], tr["com_z_m"]], axis=1)
    pos = np.stack([tr["n_m"], tr["e_m"], tr["d_m"]], axis=1)
    return pos + np.einsum("nij,nj->ni", r, c)


def recoil(case_name: str = "ep1_step_10cm", t_end: float = 2.0) -> list[Row]:
    """Position error of the paper model while the plate travels (up to ``t_end``), against
    MuJoCo's shell centre and against MuJoCo's COM."""
    case = BY_NAME[case_name]
    rate = rate_of(case)
    sv, mj = svquad_trace(case_name, "paper"), mujoco_trace(case_name)
    m = mj.rows_at(sv.t, rate)
    keep = sv.t <= t_end + 1e-9
    pos_sv = np.stack([sv["n_m"], sv["e_m"], sv["d_m"]], axis=1)[keep]
    shell = np.stack([m["n_m"], m["e_m"], m["d_m"]], axis=1)[keep]
    com = _com_world(m)[keep]
    com = com - (com[0] - shell[0])
    before = float(np.linalg.norm(pos_sv - shell, axis=1).max())
    after = float(np.linalg.norm(pos_sv - com, axis=1).max())
    af = Airframe(params_for(case, "paper"))
    dr = float(np.max(np.abs(sv["ep1_m"][keep])) + np.max(np.abs(sv["ep2_m"][keep])))
    note = (
        f"while the plate travels (t <= {t_end} s); the recoil w/m·Δr is "
        f"{af.m_plate[0] / af.mass * dr:.4f} m"
    )
    return [
        Row(
            "no reaction on the shell: the paper's position moves like the COM (shell recoil)",
            case_name,
            "pos",
            [("vs MuJoCo shell centre", before), ("vs MuJoCo COM", after)],
            note,
        )
    ]


def inertia_about_com(case_name: str = "cl_ep1_at_stop_roll_steps") -> list[Row]:
    from .mjplant import MujocoPlant

    case = BY_NAME[case_name]
    p = params_for(case, "paper")
    af = Airframe(p)
    r1 = case.scenario.start["plates_m"][0]
    mc2 = (af.m_plate[0] * r1) ** 2 / af.mass
    rate = rate_of(case)
    pm = params_for(case, "multibody")
    mj_com = simulate(case.scenario, pm, MujocoPlant(pm, measure="com"))
    # Its trace's position is the COM's, which starts c off the shell centre where the
    # paper's position starts: compare the two from the same start.
    st = case.scenario.start
    start = (st["north_m"], st["east_m"], -st["altitude_m"])
    for i, col in enumerate(("n_m", "e_m", "d_m")):
        mj_com.columns[col] = mj_com[col] - (mj_com[col][0] - start[i])
    mj_com_shifted = mj_com
    paper = svquad_trace(case_name, "paper")
    fixed = run_scenario_text(
        _with_params(case.path, {"SV_IS_XX": p["SV_IS_XX"] - mc2, "SV_IS_ZZ": p["SV_IS_ZZ"] - mc2})
    )
    a0 = agreement(paper, mujoco_trace(case_name), rate)
    a1 = agreement(paper, mj_com_shifted, rate)
    a2 = agreement(fixed, mj_com_shifted, rate)
    note = (
        f"EP1 held at its stop; MuJoCo's controller reads the COM's position; the paper run has "
        f"SV_IS_XX/ZZ reduced by m.c^2 = {mc2:.3e} kg.m^2 (its inertia then is the one about the COM)"
    )
    return [
        Row(
            "inertia about the shell centre, and the position of the COM",
            case_name,
            c,
            [
                ("paper", a0[c].max),
                ("MuJoCo flown on its COM", a1[c].max),
                ("and paper with the inertia about the COM", a2[c].max),
            ],
            note,
        )
        for c in ("roll", "vel", "pos")
    ]


def all_rows() -> list[Row]:
    return plate_law() + recoil() + inertia_about_com()
