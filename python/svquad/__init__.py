"""svquad from Python.

- :class:`Sim`: one vehicle flown by setpoints, stepped in Rust; :class:`Batch`: ``n`` vehicles
  stepped together on every core, actions in and states out as ``(n, k)`` numpy arrays.
  States are arrays named by :data:`COLUMNS` (the trace's columns and units).
- :func:`run_scenario`: a scenario file run to a dict of numpy arrays (pandas-friendly).
- :func:`sweep`: a sweep file (as ``svquad sweep``) on every core, or on a Ray cluster.
- ``svquad.envs``: Gymnasium environments (``gymnasium.make("svquad/Hover-v0")`` once
  ``svquad`` is imported).
- ``svquad.mavlink``: the svquad MAVLink dialect for pymavlink; ``svquad.mavproxy``: the
  MAVProxy module (``module load svquad`` calls :func:`init`).

The reference is docs/python.md.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ._core import Batch, DivergedError, Sim, columns, run_scenario
from .sweeping import sweep

if TYPE_CHECKING:
    from .mavproxy import SvquadModule

#: The names of a state's values, in order (``Sim.state()``, the columns of ``Batch.state()``).
COLUMNS: tuple[str, ...] = tuple(columns())

__all__ = ["COLUMNS", "Batch", "DivergedError", "Sim", "run_scenario", "sweep"]


def init(mpstate: Any) -> SvquadModule:
    """MAVProxy's entry point (``module load svquad``): the plates module."""
    from .mavproxy import SvquadModule

    return SvquadModule(mpstate)


def _register_envs() -> None:
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # gymnasium is an optional dependency (pip install svquad[gym])
        return
    for name in ("Hover-v0", "Reposition-v0"):
        env_id = f"svquad/{name}"
        task = name.split("-")[0]
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=f"svquad.envs:{task}Env",
                vector_entry_point=f"svquad.envs:{task}VectorEnv",
            )


_register_envs()
