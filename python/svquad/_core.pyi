"""Types of ``svquad._core``, the Rust core (python/src/lib.rs), for type checkers.

Checked against the built module by ``python -m mypy.stubtest svquad._core``
(tests/python/test_typing.py): a name, parameter or default that differs from the module's
fails the suite. The names beginning with ``_`` are the stub's own, not the module's.
"""

import os
from collections.abc import Sequence
from typing import Any, Final, Literal, TypedDict, final

import numpy as np
import numpy.typing as npt
from typing_extensions import TypeAlias

_Model: TypeAlias = Literal["paper", "multibody"]
_PlateMode: TypeAlias = Literal["manual", "assist", "locked"]
# A parameter's value: an int stays an integer parameter, a float a real (a bool is refused).
_Params: TypeAlias = dict[str, float]
_Path: TypeAlias = str | os.PathLike[str]
# What a list of numbers may also be given as: a numpy array.
_Reals: TypeAlias = Sequence[float] | npt.NDArray[np.floating[Any] | np.integer[Any]]
_Integers: TypeAlias = Sequence[int] | npt.NDArray[np.integer[Any]]
# One run's result: (run, metrics, simulated seconds, status).
_ResultRow: TypeAlias = tuple[int, list[float], float, str]
_ResultRowIn: TypeAlias = tuple[int, Sequence[float], float, str]

__all__ = [
    "Sim",
    "Batch",
    "SweepPlan",
    "columns",
    "run_scenario",
    "sweep_texts",
    "DivergedError",
    "STATE_COLUMNS",
]

class _Start(TypedDict, total=False):
    """Where a vehicle starts (each value 0 when not given)."""

    north_m: float
    east_m: float
    altitude_m: float
    yaw_rad: float
    ep1_m: float
    ep2_m: float

#: The number of a state's values: ``len(columns())``.
STATE_COLUMNS: Final[int]

class DivergedError(RuntimeError):
    """The vehicle's physics diverged: its state is no longer a flight (reset it)."""

def columns() -> list[str]:
    """The names of a state's values: the trace's columns but ``open_loop``, in its order."""

def run_scenario(
    path: _Path, params_file: _Path | None = None
) -> dict[str, npt.NDArray[np.float64] | npt.NDArray[np.bool_]]:
    """A scenario file's trace: column name to a float array, ``open_loop`` to a bool array."""

def sweep_texts(path: _Path) -> tuple[str, str, str, str]:
    """(text, origin, scenario text, scenario origin) of a sweep file, as ``SweepPlan`` takes."""

@final
class Sim:
    """One vehicle flown from Python."""

    def __new__(
        cls,
        model: _Model | None = "paper",
        params: _Params | None = None,
        seed: int | None = None,
        start: _Start | None = None,
    ) -> Sim: ...
    def reset(self, seed: int | None = None, start: _Start | None = None) -> None: ...
    def step(self, n: int = 1) -> None: ...
    def run_for(self, seconds: float) -> None: ...
    @property
    def time_s(self) -> float: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def steps(self) -> int: ...
    def state(self) -> npt.NDArray[np.float64]: ...
    def estimate(self) -> npt.NDArray[np.float64]: ...
    def state_dict(self) -> dict[str, float]: ...
    def position(
        self,
        north_m: float | None = None,
        east_m: float | None = None,
        altitude_m: float | None = None,
    ) -> None: ...
    def velocity(
        self, north_mps: float, east_mps: float, climb_rate_mps: float | None = None
    ) -> None: ...
    def attitude(self, roll_rad: float, pitch_rad: float) -> None: ...
    def rates(self, roll_radps: float, pitch_radps: float) -> None: ...
    def altitude(self, altitude_m: float) -> None: ...
    def climb_rate(self, climb_rate_mps: float) -> None: ...
    def collective(self, thrust_n: float) -> None: ...
    def yaw(self, yaw_rad: float) -> None: ...
    def yaw_rate(self, yaw_rate_radps: float) -> None: ...
    def thrusts(self, thrust_n: _Reals) -> None:
        """Four motor thrusts, N (1 front, 2 right, 3 rear, 4 left)."""
    def closed_loop(self) -> None: ...
    def plates(self, ep1_m: float | None = None, ep2_m: float | None = None) -> None: ...
    def plate_mode(self, mode: _PlateMode) -> None: ...
    def param(self, name: str) -> float: ...
    def set_param(self, name: str, value: float) -> float: ...
    def changed_params(self) -> dict[str, float]: ...

@final
class Batch:
    """``n`` vehicles stepped together in Rust on every core."""

    def __new__(
        cls,
        n: int,
        model: _Model | None = "paper",
        params: _Params | None = None,
        seed: int | None = None,
        start: _Start | None = None,
        threads: int | None = None,
    ) -> Batch: ...
    def __len__(self) -> int: ...
    def step(self, n: int = 1) -> None: ...
    def state(self) -> npt.NDArray[np.float64]:
        """An (n, STATE_COLUMNS) array."""
    def estimate(self) -> npt.NDArray[np.float64]:
        """An (n, STATE_COLUMNS) array of what each vehicle knows."""
    def diverged(self) -> list[bool]: ...
    def reset(
        self,
        indices: _Integers | None = None,
        start: _Start | None = None,
        positions: npt.ArrayLike | None = None,
        seeds: _Integers | None = None,
    ) -> None: ...
    def position(self, targets: npt.ArrayLike) -> None:
        """An (n, 2) array of north and east, m, or (n, 3) with the altitude."""
    def velocity(self, v: npt.ArrayLike) -> None:
        """An (n, 2) array of north and east, m/s."""
    def attitude(self, a: npt.ArrayLike) -> None:
        """An (n, 2) array of roll and pitch, rad."""
    def rates(self, a: npt.ArrayLike) -> None:
        """An (n, 2) array of roll and pitch rates, rad/s."""
    def altitude(self, a: npt.ArrayLike) -> None:
        """An (n,) array, m."""
    def climb_rate(self, a: npt.ArrayLike) -> None:
        """An (n,) array, m/s up."""
    def collective(self, a: npt.ArrayLike) -> None:
        """An (n,) array, N."""
    def yaw(self, a: npt.ArrayLike) -> None:
        """An (n,) array, rad."""
    def yaw_rate(self, a: npt.ArrayLike) -> None:
        """An (n,) array, rad/s."""
    def plates(self, a: npt.ArrayLike) -> None:
        """An (n, 2) array of EP1 and EP2, m."""
    def thrusts(self, a: npt.ArrayLike) -> None:
        """An (n, 4) array, N."""
    def closed_loop(self) -> None: ...
    def plate_mode(self, mode: _PlateMode) -> None: ...
    def param(self, name: str) -> float: ...
    def set_param(self, name: str, value: float) -> float: ...

@final
class SweepPlan:
    """A sweep, read from its texts so that any machine can fly its runs."""

    def __new__(
        cls, text: str, origin: str, scenario_text: str, scenario_origin: str
    ) -> SweepPlan: ...
    def texts(self) -> tuple[str, str, str, str]: ...
    def __len__(self) -> int: ...
    def header(self) -> list[str]: ...
    def describe(self, run: int) -> str: ...
    def run_chunk(self, start: int, stop: int, jobs: int | None = None) -> list[_ResultRow]: ...
    def table_csv(self, results: Sequence[_ResultRowIn]) -> str: ...
    def write(self, results: Sequence[_ResultRowIn], out_dir: _Path) -> list[str]: ...
