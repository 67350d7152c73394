"""The package's types (issue 31): the stub of the Rust core, ``svquad/_core.pyi``, matches the
module the wheel installs (mypy's stubtest), the package passes mypy in strict mode (its
configuration: ``[tool.mypy]`` in python/pyproject.toml), and a client's type checker sees
through the stub, catching what the core would refuse.

Everything runs against the installed wheel, from a folder outside the source tree, so that the
stub and ``py.typed`` checked are those the wheel ships.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import svquad
from conftest import REPO

CONFIG = REPO / "python" / "pyproject.toml"
INSTALLED = Path(svquad.__file__).resolve().parent
# mypy's first run reads numpy's, gymnasium's and Ray's types: longer than a simulator test.
pytestmark = pytest.mark.timeout(600)


@pytest.fixture(scope="module")
def mypy_cache(tmp_path_factory):
    """One mypy cache for the module's runs, so that only the first reads the dependencies."""
    return tmp_path_factory.mktemp("mypy-cache")


def run_python(args, cwd, extra_path=None):
    """``python ARGS`` in ``cwd``, importing svquad from site-packages (or ``extra_path``)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MYPYPATH")}
    if extra_path is not None:
        env["PYTHONPATH"] = str(extra_path)
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True)


def stubtest(cwd, extra_path=None):
    return run_python(
        ["-m", "mypy.stubtest", "svquad._core", "--mypy-config-file", str(CONFIG)], cwd, extra_path
    )


def mypy(args, cwd, cache):
    return run_python(
        ["-m", "mypy", "--config-file", str(CONFIG), "--cache-dir", str(cache), *args], cwd
    )


def test_the_wheel_ships_the_stub_and_the_typed_marker():
    assert "site-packages" in str(INSTALLED), INSTALLED
    assert (INSTALLED / "_core.pyi").is_file()
    assert (INSTALLED / "py.typed").is_file()


def test_the_stub_matches_the_installed_core(tmp_path):
    run = stubtest(tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr


# Stubs gone wrong, each as (what the installed stub says, what the wrong one says, the name
# stubtest must report).
WRONG_STUBS = [
    # A method the core has and the stub forgets.
    ("    def diverged(self) -> list[bool]: ...\n", "", "svquad._core.Batch.diverged"),
    # A default stated differently from the core's.
    (
        "def step(self, n: int = 1) -> None: ...\n    def run_for",
        "def step(self, n: int = 2) -> None: ...\n    def run_for",
        "svquad._core.Sim.step",
    ),
    # A parameter named differently from the core's.
    ("def describe(self, run: int)", "def describe(self, index: int)", "svquad._core.SweepPlan.describe"),
    # A function the core does not have.
    ("def columns() -> list[str]:", "def no_such_function() -> None: ...\ndef columns() -> list[str]:", "svquad._core.no_such_function"),
]


def test_stubtest_finds_each_way_a_stub_can_differ_from_the_core(tmp_path):
    # A copy of the installed package, its compiled core included, with a stub gone wrong.
    package = tmp_path / "site" / "svquad"
    shutil.copytree(INSTALLED, package, ignore=shutil.ignore_patterns("__pycache__"))
    stub = package / "_core.pyi"
    text = stub.read_text()
    for right, wrong, _ in WRONG_STUBS:
        assert text.count(right) == 1, right
        text = text.replace(right, wrong)
    stub.write_text(text)
    run = stubtest(tmp_path, extra_path=package.parent)
    assert run.returncode == 1, run.stdout + run.stderr
    reported = {line.split()[1] for line in run.stdout.splitlines() if line.startswith("error: ")}
    assert reported == {name for _, _, name in WRONG_STUBS}, run.stdout


def test_the_installed_package_passes_mypy_strict(tmp_path, mypy_cache):
    run = mypy(["-p", "svquad"], tmp_path, mypy_cache)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "no issues found" in run.stdout, run.stdout


CLIENT = '''
import numpy as np
import svquad

sim = svquad.Sim(model="multibody", params={"SIM_GUST_STD": 1.0}, start={"altitude_m": 10})
sim.plate_mode("assist")
sim.run_for(1.0)
reveal_type(sim.state())
reveal_type(sim.time_s)
batch = svquad.Batch(4, start={"altitude_m": 10}, threads=1)
batch.position(np.zeros((4, 2)))
reveal_type(batch.diverged())
reveal_type(svquad.sweep("sweeps/paper_plates.toml"))
'''

MISUSE = '''
import svquad

sim = svquad.Sim(start={"alt_m": 10})
sim.plate_mode("manul")
sim.step("10")
svquad.Batch()
'''


def test_a_clients_type_checker_sees_the_cores_types(tmp_path, mypy_cache):
    (tmp_path / "client.py").write_text(CLIENT)
    run = mypy(["client.py"], tmp_path, mypy_cache)
    assert run.returncode == 0, run.stdout + run.stderr
    revealed = [line.split("Revealed type is ", 1)[1] for line in run.stdout.splitlines() if "Revealed" in line]
    assert len(revealed) == 4, run.stdout
    assert revealed[0].startswith('"numpy.ndarray[') and "numpy.dtype[numpy.float64]" in revealed[0], revealed
    assert revealed[1] == '"float"', revealed
    assert revealed[2] == '"list[bool]"', revealed
    assert revealed[3].startswith('"dict[str, ') and "list[str]" in revealed[3], revealed


def test_a_clients_type_checker_catches_what_the_core_would_refuse(tmp_path, mypy_cache):
    (tmp_path / "misuse.py").write_text(MISUSE)
    run = mypy(["misuse.py"], tmp_path, mypy_cache)
    assert run.returncode == 1, run.stdout + run.stderr
    errors = [line for line in run.stdout.splitlines() if ": error:" in line]
    lines = sorted({int(line.split(":")[1]) for line in errors})
    # The unknown start key, the plate mode's spelling, a step count as text, a Batch of no size.
    assert lines == [4, 5, 6, 7], run.stdout
    assert 'expected "_Start | None"' in run.stdout and "Literal['manul']" in run.stdout, run.stdout
