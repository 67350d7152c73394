"""The svquad MAVLink dialect for pymavlink, generated from svquad.xml (common.xml plus the plate
messages and commands) by scripts/gen-pymavlink, so that no user has to run mavgen.

    from svquad.mavlink import svquad        # the module: svquad.MAVLink, svquad.PLATE_MODE_ASSIST…
    from svquad.mavlink import use; use()    # and pymavlink's mavutil speaks it:
    conn = mavutil.mavlink_connection("udpin:127.0.0.1:14550", dialect="svquad")

``use()`` makes the module importable as ``pymavlink.dialects.v20.svquad`` by adding this
folder to that package's search path (nothing is written to site-packages), and selects it in
mavutil, so that every route by name (``dialect="svquad"``, ``set_dialect``) finds it.
"""

import importlib
import os
import types
from pathlib import Path

from . import svquad

__all__ = ["svquad", "use"]

HERE = Path(__file__).resolve().parent


def use() -> types.ModuleType:
    """Selects the svquad dialect (MAVLink 2) in pymavlink's mavutil; returns the module."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil
    from pymavlink.dialects import v20

    if str(HERE) not in v20.__path__:
        v20.__path__.append(str(HERE))
    importlib.invalidate_caches()
    module = importlib.import_module("pymavlink.dialects.v20.svquad")
    mavutil.set_dialect("svquad")
    return module
