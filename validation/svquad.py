"""Runs svquad's headless scenario runner and reads its trace.

``svquad scenario FILE --out DIR`` is spawned from the binary at ``$SVQUAD_BIN`` (default
``target/release/svquad``). A scenario is run for a chosen plant variant, output rate and
number of decimals by rewriting its top-level ``model``, ``output_rate_hz`` and
``output_decimals`` keys; nothing else is changed.
"""

from __future__ import annotations

import os
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .params import REPO
from .scenario import Trace

_TOP_KEY = re.compile(r"^\s*(model|output_rate_hz|output_decimals)\s*=")

# The places the suite asks svquad's trace for: its rounding (5e-13) then lies far below
# every agreement the suite measures, and 10^12 times the largest value a case reaches
# stays well within what the trace's fixed format writes exactly.
DECIMALS = 12


def binary() -> Path:
    return Path(os.environ.get("SVQUAD_BIN", REPO / "target" / "release" / "svquad"))


def with_top_keys(
    text: str,
    model: str | None = None,
    output_rate_hz: float | None = None,
    output_decimals: int | None = DECIMALS,
) -> str:
    """``text`` with its top-level ``model`` / ``output_rate_hz`` / ``output_decimals``
    replaced by the given ones (the keys left alone when None). Top-level keys are those
    before the first table."""
    lines = text.splitlines()
    first_table = next((i for i, ln in enumerate(lines) if ln.lstrip().startswith("[")), len(lines))
    head, tail = lines[:first_table], lines[first_table:]
    drop = set()
    if model is not None:
        drop.add("model")
    if output_rate_hz is not None:
        drop.add("output_rate_hz")
    if output_decimals is not None:
        drop.add("output_decimals")
    kept = [ln for ln in head if not ((mt := _TOP_KEY.match(ln)) and mt.group(1) in drop)]
    new = []
    if model is not None:
        new.append(f'model = "{model}"')
    if output_rate_hz is not None:
        new.append(f"output_rate_hz = {output_rate_hz!r}")
    if output_decimals is not None:
        new.append(f"output_decimals = {int(output_decimals)}")
    return "\n".join(new + kept + tail) + "\n"


def load_trace_csv(path: Path | str) -> Trace:
    path = Path(path)
    with path.open() as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return Trace({name: data[:, i] for i, name in enumerate(header)})


def run_scenario_text(
    text: str, out_dir: Path | str | None = None, name: str = "scenario"
) -> Trace:
    """Runs the scenario ``text`` with svquad; the trace it writes, read back."""
    with tempfile.TemporaryDirectory(prefix="svquad-validation-") as tmp:
        out = Path(out_dir) if out_dir is not None else Path(tmp) / "out"
        src = Path(tmp) / f"{name}.toml"
        src.write_text(text)
        proc = subprocess.run(
            [str(binary()), "scenario", str(src), "--out", str(out)],
            check=False,
            cwd=REPO,
            stdin=subprocess.DEVNULL,
            capture_output=True,
            text=True,
            timeout=300,
        )
        if proc.returncode != 0:
            raise RuntimeError(f"svquad scenario {name} failed ({proc.returncode}):\n{proc.stderr}")
        return load_trace_csv(out / "trace.csv")


def run_scenario(
    path: Path | str,
    model: str | None = None,
    output_rate_hz: float | None = 1000.0,
    out_dir: Path | str | None = None,
) -> Trace:
    """Runs the scenario file at ``path`` for ``model`` at ``output_rate_hz``."""
    path = Path(path)
    text = with_top_keys(path.read_text(), model=model, output_rate_hz=output_rate_hz)
    return run_scenario_text(text, out_dir, path.stem)


def default_params_text() -> str:
    """``svquad params``: the parameter file the binary's declaration generates."""
    proc = subprocess.run(
        [str(binary()), "params"], capture_output=True, text=True, timeout=60, check=True
    )
    return proc.stdout
