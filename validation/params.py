"""svquad's parameters, read from ``params/default.params`` and a scenario's overrides.

The validation never hard-codes a vehicle constant: the MuJoCo model, the controller port
and the expected values all come from the same parameter file that svquad's declaration
generates (``svquad params`` prints it; the tests check that the two agree).
"""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEFAULT_PARAMS = REPO / "params" / "default.params"

# The parameters the MuJoCo model cannot represent (all off by default, as in the paper):
# the validation refuses to run with them switched on rather than compare different models.
# (Linear drag and the wind it does represent, gusts included when it is given the wind
# svquad blew: see validation.mjplant.)
UNMODELLED = ("SIM_ROTOR_J",)


def parse_params_text(text: str) -> dict[str, float]:
    """``NAME VALUE`` lines, ``#`` starts a comment."""
    out: dict[str, float] = {}
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) != 2:
            raise ValueError(f"parameter file line {lineno}: expected NAME VALUE, got {raw!r}")
        name, value = parts
        out[name] = float(value)
    return out


def load_params(path: Path | str = DEFAULT_PARAMS) -> dict[str, float]:
    """The parameter file at ``path`` as a name -> value mapping."""
    return parse_params_text(Path(path).read_text())


def resolve(
    base: dict[str, float], overrides: dict[str, float] | None, model: str | None
) -> dict[str, float]:
    """``base`` with a scenario's ``[params]`` (applied in name order, as svquad does) and its
    ``model`` key applied."""
    p = dict(base)
    for name in sorted(overrides or {}):
        if name not in p:
            raise KeyError(f"unknown parameter {name!r}")
        p[name] = float(overrides[name])
    if model is not None:
        p["SIM_MODEL"] = {"paper": 0.0, "multibody": 1.0}[model]
    return p


class Airframe:
    """The vehicle constants in SI units, FRD body frame (as ``src/model/airframe.rs``)."""

    def __init__(self, p: dict[str, float]):
        self.g = p["SV_GRAVITY"]
        self.m_shell = p["SV_MASS_SHELL"]
        self.m_plate = (p["SV_MASS_EP1"], p["SV_MASS_EP2"])
        self.i_shell = (p["SV_IS_XX"], p["SV_IS_YY"], p["SV_IS_ZZ"])
        self.i_plate = (
            (p["SV_IEP1_XX"], p["SV_IEP1_YY"], p["SV_IEP1_ZZ"]),
            (p["SV_IEP2_XX"], p["SV_IEP2_YY"], p["SV_IEP2_ZZ"]),
        )
        arm = p["SV_ARM_LEN"]
        self.arm = arm
        # Motors 1 front, 2 right, 3 rear, 4 left (FRD); 1 and 3 clockwise seen from above.
        self.motor_pos_frd = ((arm, 0.0, 0.0), (0.0, arm, 0.0), (-arm, 0.0, 0.0), (0.0, -arm, 0.0))
        self.motor_spin = (1.0, -1.0, 1.0, -1.0)
        self.yaw_per_thrust = p["SV_DRAG_FACTOR"] / p["SV_THR_FACTOR"]
        self.thrust_min = p["SV_THR_MIN"]
        self.thrust_max = max(p["SV_THR_MAX"], p["SV_THR_MIN"])
        self.travel = p["SV_PLATE_TRAVEL"]
        self.motor_tau = p["SIM_MOT_TAU"]
        self.rate_hz = int(p["SIM_RATE_HZ"])
        self.drag_lin = p["SIM_DRAG_LIN"]
        self.wind_ned = (p["SIM_WIND_N"], p["SIM_WIND_E"], p["SIM_WIND_D"])

    @property
    def mass(self) -> float:
        return self.m_shell + self.m_plate[0] + self.m_plate[1]

    @property
    def hover_thrust(self) -> float:
        return self.mass * self.g / 4.0

    def com_frd(self, r1: float, r2: float) -> tuple[float, float, float]:
        """The spec's COM formula c = (w2·r2, w1·r1, 0)/m (checked against MuJoCo's own)."""
        w1, w2 = self.m_plate
        return (w2 * r2 / self.mass, w1 * r1 / self.mass, 0.0)


def check_modelled(p: dict[str, float]) -> None:
    """Raises if ``p`` switches on a plant option the MuJoCo model does not have."""
    on = [name for name in UNMODELLED if p.get(name, 0.0) != 0.0]
    if on:
        raise ValueError(f"the MuJoCo model has no counterpart for {', '.join(on)} (set them to 0)")
