"""The MAVProxy module of svquad's plates: ``module load svquad``.

Commands:

    plates                    the plates as the vehicle reports them (PLATE_STATUS)
    plates ep1 0.10           EP1's setpoint, m (EP2 and the mode are kept)
    plates ep2 -0.05          EP2's setpoint, m
    plates both 0.1 0.05      both setpoints, m
    plates mode assist        the plate mode: manual, assist or locked

Each sends MAV_CMD_DO_SET_PLATES (NaN for what is kept); the vehicle's COMMAND_ACK is printed,
and a refusal comes with the vehicle's STATUSTEXT, as for any command. The console's status area
shows the plates on a line of its own.

MAVProxy decodes with one dialect for all its links; on loading, this module makes that dialect
svquad's (common.xml plus the plate messages, the module shipped in ``svquad.mavlink``), for
MAVProxy's links as they are and for the links it opens later, so that PLATE_STATUS is read.
"""

from __future__ import annotations

import math
from typing import Any

from MAVProxy.modules.lib import mp_module

from .mavlink import use as use_dialect

MODES = ("manual", "assist", "locked")
USAGE = "usage: plates [ep1 M | ep2 M | both M M | mode manual|assist|locked]"


def speak_svquad(master: Any, dialect: Any) -> None:
    """Replaces a link's parser and encoder with the svquad dialect's, keeping its state."""
    old = master.mav
    new = dialect.MAVLink(master, srcSystem=master.source_system, srcComponent=master.source_component)
    new.robust_parsing = old.robust_parsing
    new.seq = old.seq
    new.signing = old.signing
    for name in ("callback", "callback_args", "callback_kwargs", "send_callback", "send_callback_args", "send_callback_kwargs"):
        setattr(new, name, getattr(old, name))
    master.mav = new
    master.WIRE_PROTOCOL_VERSION = "2.0"


class SvquadModule(mp_module.MPModule):  # type: ignore[misc]  # MAVProxy has no types
    """Plate commands and the plates' status."""

    def __init__(self, mpstate: Any) -> None:
        super().__init__(mpstate, "svquad", "svquad plates", public=True)
        self.dialect = use_dialect()
        for master in mpstate.mav_master:
            speak_svquad(master, self.dialect)
        self.last_status: Any = None
        self.add_command(
            "plates",
            self.cmd_plates,
            "svquad plates",
            ["ep1 (VALUE)", "ep2 (VALUE)", "both (VALUE) (VALUE)", "mode <manual|assist|locked>"],
        )

    def unload(self) -> None:
        self.remove_command("plates")
        super().unload()

    def mavlink_packet(self, m: Any) -> None:
        if m.get_type() == "PLATE_STATUS":
            self.last_status = m
            self.console.set_status("Plates", self.describe(m), row=5)

    def mode_number(self, name: str) -> int:
        """The PLATE_MODE value of ``name`` (manual, assist, locked), from the dialect."""
        number: int = getattr(self.dialect, f"PLATE_MODE_{name.upper()}")
        return number

    def describe(self, m: Any) -> str:
        names = {self.mode_number(n): n for n in MODES}
        mode = names.get(m.mode, str(m.mode))
        return (
            f"Plates: EP1 {m.ep1_pos:+.3f} m (set {m.ep1_setpoint:+.3f}) "
            f"EP2 {m.ep2_pos:+.3f} m (set {m.ep2_setpoint:+.3f}) {mode} "
            f"COM {m.com_x * 100:+.1f} {m.com_y * 100:+.1f} cm"
        )

    def send_plates(self, ep1: float = math.nan, ep2: float = math.nan, mode: float = math.nan) -> None:
        self.master.mav.command_long_send(
            self.target_system,
            self.target_component,
            self.dialect.MAV_CMD_DO_SET_PLATES,
            0,
            ep1,
            ep2,
            mode,
            0,
            0,
            0,
            0,
        )

    def cmd_plates(self, args: list[str]) -> None:
        try:
            if not args:
                print(self.describe(self.last_status) if self.last_status else "Plates: no PLATE_STATUS yet")
            elif args[0] == "ep1" and len(args) == 2:
                self.send_plates(ep1=float(args[1]))
            elif args[0] == "ep2" and len(args) == 2:
                self.send_plates(ep2=float(args[1]))
            elif args[0] == "both" and len(args) == 3:
                self.send_plates(ep1=float(args[1]), ep2=float(args[2]))
            elif args[0] == "mode" and len(args) == 2 and args[1] in MODES:
                self.send_plates(mode=float(self.mode_number(args[1])))
            else:
                print(USAGE)
        except ValueError:
            print(f"plates: not a number in {' '.join(args)!r}; {USAGE}")
