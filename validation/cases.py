"""The validation cases, how they are run, and the agreement each must reach.

Every case is a scenario file flown three times with the same inputs: by svquad with
``model = "paper"`` and with ``model = "multibody"`` (its scenario runner, trace at the step
rate) and by MuJoCo's plant under the Python port of the controller and runner
(:func:`validation.scenario.simulate`). The open-loop cases drive the motors directly from
t = 0 (the plate PIDs still fly the plates, each engine on its own state); the closed-loop
cases are the paper's experiments (``scenarios/paper/``) and two more.

Tolerances (largest error over the run, per channel of :mod:`validation.compare`):

* multibody, everywhere: ``TIGHT`` = 5e-10, ten times the largest figure measured (4.9e-11)
  and a thousand times the rounding of the trace, which the suite reads with twelve decimals
  (:data:`validation.svquad.DECIMALS`). Except where a plate meets its stop: MuJoCo's stop is
  a stiff joint limit, which lets the plate 0.1 mm into the stop for a few milliseconds where
  svquad projects it onto the stop with a momentum-conserving impact, so ``STOP`` bounds those
  cases; and a plate held pressed on its stop, which the limit lets in by 3e-8 m, has
  ``PRESSED``.
* paper, where its simplifications vanish (plates retracted and still: every thrust-only
  case, and the position step with the plates locked): ``TIGHT`` as well.
* paper, where the plates move or are extended: bounds twice the figures measured when this
  suite was written, per case; what causes each error is explained in the README's Validation section
  and checked by the attribution experiments (:mod:`validation.attribution`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .params import REPO, load_params
from .scenario import Scenario, Trace, load_scenario, simulate

VALIDATION_SCENARIOS = Path(__file__).resolve().parent / "scenarios"
PAPER_SCENARIOS = REPO / "scenarios" / "paper"
VARIANTS = ("multibody", "paper")

ALL_CHANNELS = ("pos", "vel", "roll", "pitch", "yaw", "att", "ep1", "ep2", "com")


def _uniform(x: float, **over) -> dict[str, float]:
    d = {c: x for c in ALL_CHANNELS}
    d.update(over)
    return d


TIGHT = _uniform(5e-10)
# A plate striking its stop (see the module doc): the soft limit's penetration (≤ 0.12 mm)
# and its ~10 ms to stop the plate move the attitude by ≤ 7e-4 rad and leave a small
# velocity difference that integrates into position.
STOP = _uniform(2e-3, pos=1e-3, vel=3e-2, ep1=3e-4, ep2=3e-4, com=5e-5)
# EP1 pressed on its stop by the centrifugal force through roll steps: the soft limit yields
# by 3.2e-8 m, which moves the COM and, over 5 s, the position by 3.3e-7 m (twice these).
PRESSED = _uniform(4e-8, pos=7e-7, vel=2e-7, yaw=TIGHT["yaw"], ep1=7e-8, com=1e-8)


@dataclass(frozen=True)
class Case:
    name: str
    path: Path
    kind: str  # "open" or "closed"
    title: str
    tol: dict = field(default_factory=dict)  # variant -> channel -> bound
    why: str = ""  # what limits the paper variant here

    @property
    def scenario(self) -> Scenario:
        return load_scenario(self.path)


def _paper(name: str) -> Path:
    return PAPER_SCENARIOS / f"{name}.toml"


def _val(name: str) -> Path:
    return VALIDATION_SCENARIOS / f"{name}.toml"


RETRACTED = "plates retracted and still: the paper model is exact"
PLATES = (
    "plates moving: plate law r'' = U/w (no reaction on the shell: MuJoCo's plate and shell "
    "part with the reduced mass w(m-w)/m, and the plate feels the body's rotation), position "
    "of the COM rather than the shell centre (recoil w/m.r), inertia about the shell centre"
)


def _loose(pos, vel, att, plate, com, yaw=None):
    return _uniform(
        att, pos=pos, vel=vel, yaw=att if yaw is None else yaw, ep1=plate, ep2=plate, com=com
    )


CASES: tuple[Case, ...] = (
    # --- open loop -------------------------------------------------------------------------
    Case(
        "ol_thrust_above_hover",
        _val("ol_thrust_above_hover"),
        "open",
        "Equal constant thrust 5.0 N (above hover)",
        {"multibody": TIGHT, "paper": TIGHT},
        RETRACTED,
    ),
    Case(
        "ol_thrust_below_hover",
        _val("ol_thrust_below_hover"),
        "open",
        "Equal constant thrust 4.3 N (below hover)",
        {"multibody": TIGHT, "paper": TIGHT},
        RETRACTED,
    ),
    Case(
        "ol_thrust_oscillating",
        _val("ol_thrust_oscillating"),
        "open",
        "All motors 0-15 N at 1 Hz",
        {"multibody": TIGHT, "paper": TIGHT},
        RETRACTED,
    ),
    Case(
        "ol_sine_motors_1_2",
        _val("ol_sine_motors_1_2"),
        "open",
        "Sine on motors 1 and 2",
        {"multibody": TIGHT, "paper": TIGHT},
        RETRACTED,
    ),
    Case(
        "ol_sines_3d",
        _val("ol_sines_3d"),
        "open",
        "A different sine on every motor (roll, pitch and yaw)",
        {"multibody": TIGHT, "paper": TIGHT},
        RETRACTED,
    ),
    Case(
        "ol_drag_updraft",
        _val("ol_drag_updraft"),
        "open",
        "Hover thrust in a 2 m/s updraft, linear drag",
        {"multibody": TIGHT, "paper": TIGHT},
        RETRACTED,
    ),
    Case(
        "ol_plates_ep1_05cm",
        _val("ol_plates_ep1_05cm"),
        "open",
        "Hover thrust, EP1 step to 5 cm",
        {"multibody": TIGHT, "paper": _loose(0.02, 0.16, 0.05, 0.014, 2e-3)},
        PLATES,
    ),
    Case(
        "ol_plates_ep2_05cm",
        _val("ol_plates_ep2_05cm"),
        "open",
        "Hover thrust, EP2 step to 5 cm",
        {"multibody": TIGHT, "paper": _loose(0.02, 0.16, 0.05, 0.014, 2e-3)},
        PLATES,
    ),
    Case(
        "ol_plates_both_05cm",
        _val("ol_plates_both_05cm"),
        "open",
        "Hover thrust, EP1 and EP2 steps to 5 cm",
        {"multibody": TIGHT, "paper": _loose(0.02, 0.22, 0.08, 0.006, 1.2e-3)},
        PLATES,
    ),
    Case(
        "ol_plates_ep1_15cm_stop",
        _val("ol_plates_ep1_15cm_stop"),
        "open",
        "Hover thrust, EP1 onto its 15 cm stop",
        {"multibody": STOP, "paper": _loose(0.07, 0.3, 0.17, 0.013, 2e-3)},
        PLATES,
    ),
    # --- closed loop: the paper's experiments --------------------------------------------
    *(
        Case(
            f"ep{k}_step_{cm:02d}cm",
            _paper(f"ep{k}_step_{cm:02d}cm"),
            "closed",
            f"EP{k} step to {cm} cm, attitude held at zero",
            {"multibody": STOP if cm == 15 else TIGHT, "paper": _loose(pos, vel, att, plate, com)},
            PLATES,
        )
        for k in (1, 2)
        for cm, pos, vel, att, plate, com in (
            (1, 3e-3, 0.011, 3e-4, 5e-4, 7e-5),
            (5, 0.016, 0.055, 1.3e-3, 2.4e-3, 3.5e-4),
            (10, 0.052, 0.11, 2.2e-3, 4.8e-3, 7e-4),
            (15, 0.088, 0.17, 3.4e-3, 7.2e-3, 1e-3),
        )
    ),
    Case(
        "both_plates_10cm",
        _paper("both_plates_10cm"),
        "closed",
        "EP1 and EP2 steps to 10 cm",
        {"multibody": TIGHT, "paper": _loose(0.066, 0.16, 3e-3, 4.8e-3, 1e-3)},
        PLATES,
    ),
    Case(
        "roll_06_ep1_plus14",
        _paper("roll_06_ep1_plus14"),
        "closed",
        "Roll 0.6 rad, EP1 to +14 cm (toward the turn)",
        {"multibody": TIGHT, "paper": _loose(0.045, 0.17, 2e-3, 6.7e-3, 1e-3)},
        PLATES,
    ),
    Case(
        "roll_06_ep1_minus14",
        _paper("roll_06_ep1_minus14"),
        "closed",
        "Roll 0.6 rad, EP1 to -14 cm (away from the turn)",
        {"multibody": TIGHT, "paper": _loose(0.2, 0.17, 5.4e-3, 6.7e-3, 1e-3)},
        PLATES,
    ),
    Case(
        "open_loop_above_hover",
        _paper("open_loop_above_hover"),
        "closed",
        "Paper: hover, then equal thrust 5.0 N",
        {"multibody": TIGHT, "paper": TIGHT},
        RETRACTED,
    ),
    Case(
        "open_loop_below_hover",
        _paper("open_loop_below_hover"),
        "closed",
        "Paper: hover, then equal thrust 4.3 N",
        {"multibody": TIGHT, "paper": TIGHT},
        RETRACTED,
    ),
    Case(
        "open_loop_oscillating",
        _paper("open_loop_oscillating"),
        "closed",
        "Paper: hover, then 0-15 N at 1 Hz",
        {"multibody": TIGHT, "paper": TIGHT},
        RETRACTED,
    ),
    Case(
        "open_loop_sine_motors_1_2",
        _paper("open_loop_sine_motors_1_2"),
        "closed",
        "Paper: hover, then a sine on motors 1 and 2",
        {"multibody": TIGHT, "paper": TIGHT},
        RETRACTED,
    ),
    Case(
        "position_step_no_assist",
        _paper("position_step_no_assist"),
        "closed",
        "300 m step east, plates locked",
        {"multibody": TIGHT, "paper": TIGHT},
        "plates locked at zero: the paper model is exact",
    ),
    Case(
        "position_step_assist",
        _paper("position_step_assist"),
        "closed",
        "300 m step east with plate assist",
        {"multibody": TIGHT, "paper": _loose(6.5, 5.0, 1.6, 0.28, 0.04, yaw=TIGHT["yaw"])},
        PLATES + "; 80 s of large, ringing manoeuvres with the plates swinging ±13 cm turn "
        "these into phase differences of the swings",
    ),
    # --- closed loop: the validation's own ---------------------------------------------------
    Case(
        "cl_modes",
        _val("cl_modes"),
        "closed",
        "Every setpoint kind in turn (speed-limited profile)",
        {"multibody": TIGHT, "paper": _loose(0.12, 0.34, 0.11, 0.11, 0.018)},
        PLATES,
    ),
    Case(
        "cl_ep1_at_stop_roll_steps",
        _val("cl_ep1_at_stop_roll_steps"),
        "closed",
        "EP1 held at its stop, roll steps",
        {"multibody": PRESSED, "paper": _loose(0.19, 0.06, 3.1e-3, 7e-8, 1e-8)},
        "plates still but EP1 extended: inertia about the shell centre instead of the COM, "
        "and the position of the COM instead of the shell centre",
    ),
    Case(
        "cl_drag_wind",
        _val("cl_drag_wind"),
        "closed",
        "Position held and flown in a 6 m/s wind, linear drag",
        {"multibody": TIGHT, "paper": _loose(2.2, 1.6, 0.48, 0.12, 0.022)},
        "plates sagging: leaning into the wind, the multibody plates sag along their travel "
        "under gravity by w.g.sin(tilt)/SV_EP_P (2 cm here), which the paper's plate law "
        "r'' = U/w does not feel; the COM they move tilts the vehicle",
    ),
    Case(
        "cl_drag_gusts",
        _val("cl_drag_gusts"),
        "closed",
        "The same in gusts of 1.5 m/s, MuJoCo given the wind svquad blew",
        {"multibody": TIGHT, "paper": _loose(3.5, 3.0, 1.2, 0.14, 0.023)},
        "plates sagging, as in cl_drag_wind",
    ),
)

BY_NAME = {c.name: c for c in CASES}


@functools.cache
def base_params() -> tuple:
    return tuple(sorted(load_params().items()))


def params_for(case: Case, variant: str | None = None) -> dict:
    s = case.scenario
    if variant is not None:
        s.model = variant
    return s.resolved_params(dict(base_params()))


@functools.cache
def mujoco_trace(name: str) -> Trace:
    """MuJoCo's run of a case (the plant does not depend on svquad's variant)."""
    from .mjplant import MujocoPlant

    case = BY_NAME[name]
    p = params_for(case, "multibody")
    return simulate(case.scenario, p, MujocoPlant(p, winds=winds_of(name)))


def winds_of(name: str):
    """The wind svquad blew at each step of a case with gusts (None without): the trace's
    wind columns from its second row on, row k + 1 holding the wind of step k. The gusts
    do not depend on the variant (seeded, drawn once a step)."""
    if params_for(BY_NAME[name]).get("SIM_GUST_STD", 0.0) == 0.0:
        return None
    sv = svquad_trace(name, "multibody")
    return np.column_stack([sv[f"wind_{a}_mps"][1:] for a in "ned"])


@functools.cache
def svquad_trace(name: str, variant: str) -> Trace:
    from .svquad import run_scenario

    return run_scenario(BY_NAME[name].path, model=variant, output_rate_hz=1000.0)


def rate_of(case: Case) -> float:
    return float(int(params_for(case)["SIM_RATE_HZ"]))


def agreement_of(name: str, variant: str):
    from .compare import agreement

    case = BY_NAME[name]
    return agreement(svquad_trace(name, variant), mujoco_trace(name), rate_of(case))


def violations(name: str, variant: str, stats=None) -> list[str]:
    """The channels of a case whose largest error exceeds its bound, described."""
    case = BY_NAME[name]
    stats = stats if stats is not None else agreement_of(name, variant)
    tol = case.tol[variant]
    return [
        f"{name} [{variant}] {c}: max error {stats[c].max:.3e} > {tol[c]:.1e}"
        for c in ALL_CHANNELS
        if not stats[c].max <= tol[c]
    ]
