"""Sweeps (issue 24): ``svquad sweep`` and ``svquad.sweep`` give one table, the same for any
number of workers, here and on a real Ray cluster; the shipped sweeps map the paper's plate
experiments.
"""

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import svquad
from conftest import REPO, binary_path

PLATES = REPO / "sweeps" / "paper_plates.toml"
REPOSITION = REPO / "sweeps" / "paper_reposition.toml"


def cli_sweep(spec, out, *args):
    run = subprocess.run(
        [str(binary_path()), "sweep", str(spec), "--out", str(out), *args], capture_output=True, text=True
    )
    return run


def table(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_the_paper_plate_sweep_maps_roll_and_drift_against_ep1(tmp_path):
    run = cli_sweep(PLATES, tmp_path / "o")
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("7 runs (0 diverged), 70.0 s simulated"), run.stdout
    rows = table(tmp_path / "o" / "summary.csv")
    ep1 = [float(r["event.1.plates.ep1_m"]) for r in rows]
    assert ep1 == [0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.15]
    roll = np.array([float(r["roll_at_5s_rad"]) for r in rows])
    drift = np.array([float(r["drift_east_at_10s_m"]) for r in rows])
    # The paper's 0.160 rad at 15 cm, the same figure as the ep1_step_15cm scenario.
    assert roll[-1] == pytest.approx(0.160, rel=0.02)
    # Roll about proportional to the displacement, drift growing with it.
    assert roll[0] == 0.0 and np.all(np.diff(roll) > 0)
    assert np.allclose(roll[1:] / np.array(ep1[1:]), roll[-1] / 0.15, rtol=0.05)
    assert np.all(np.diff(drift) > 0)
    for svg in ("steady_roll_rad_vs_ep1_m.svg", "drift_east_at_10s_m_vs_ep1_m.svg"):
        text = (tmp_path / "o" / svg).read_text()
        assert text.startswith("<svg") and svg.split("_vs_")[0] in text


def test_the_reposition_sweep_arrives_sooner_with_assist(tmp_path):
    run = cli_sweep(REPOSITION, tmp_path / "o", "--jobs", "2")
    assert run.returncode == 0, run.stderr
    rows = table(tmp_path / "o" / "summary.csv")
    by = {(r["event.0.plate_mode"], float(r["event.1.position.east_m"])): r for r in rows}
    for dist in (25, 50, 100, 200, 300):
        assist, locked = by[("assist", dist)], by[("locked", dist)]
        assert float(assist["arrival_s"]) < float(locked["arrival_s"]), dist
        # Assist tilts past the 0.6 rad setpoint limit; locked plates keep to it.
        assert float(assist["max_tilt_rad"]) > 0.7 > float(locked["max_tilt_rad"]) > 0.55
    # 300 m: about 1.6 s sooner (the scenario file's comment).
    gain = float(by[("locked", 300)]["arrival_s"]) - float(by[("assist", 300)]["arrival_s"])
    assert 1.0 < gain < 2.5, gain


def test_the_table_is_the_same_for_any_number_of_workers(tmp_path):
    spec = tmp_path / "gusts.toml"
    spec.write_text(
        f'scenario = "{(REPO / "scenarios" / "paper" / "ep1_step_05cm.toml").as_posix()}"\n'
        # Air drag for the gusts to act through (none by default).
        '[grid]\n"event.1.plates.ep1_m" = [0.0, 0.05, 0.1]\nSIM_DRAG_LIN = [0.3]\n'
        "[random]\ncount = 3\nseed = 11\nSIM_GUST_STD = { uniform = [0.5, 3.0] }\n"
        "SIM_SEED = { int = [1, 100000] }\n"
        '[metrics]\ndrift = { kind = "at", column = "e_m", t_s = 10 }\n'
        'energy = { kind = "energy" }\ntilt = { kind = "max_tilt" }\n'
    )
    texts = {}
    for jobs in ("1", "2"):
        run = cli_sweep(spec, tmp_path / jobs, "--jobs", jobs)
        assert run.returncode == 0, run.stderr
        texts[jobs] = (tmp_path / jobs / "summary.csv").read_text()
    assert texts["1"] == texts["2"]
    lines = texts["1"].splitlines()
    assert len(lines) == 10 and lines[0] == "run,params.SIM_DRAG_LIN,event.1.plates.ep1_m,params.SIM_GUST_STD,params.SIM_SEED,drift,energy,tilt,sim_s,status"
    # Gusts differ from run to run: no two drifts alike.
    assert len({l.split(",")[5] for l in lines[1:]}) == 9
    # svquad.sweep from Python: the same table, on one thread or every core.
    for jobs in (1, None):
        out = tmp_path / f"py{jobs}"
        result = svquad.sweep(spec, out=out, jobs=jobs)
        assert (out / "summary.csv").read_text() == texts["1"]
    assert list(result["run"]) == list(range(9))
    assert result["status"] == ["ok"] * 9
    assert result["drift"].dtype == np.float64


def test_a_bad_sweep_is_refused_with_where_and_why(tmp_path):
    cases = {
        'scenario = "../nope.toml"\n[metrics]\nx = { kind = "max_tilt" }\n': "cannot read",
        f'scenario = "{PLATES.parent.as_posix()}/../scenarios/paper/ep1_step_15cm.toml"\n[grid]\n'
        '"event.1.plates.ep1_m" = [0.1, 0.2]\n[metrics]\nx = { kind = "max_tilt" }\n': (
            "run 1 (event.1.plates.ep1_m = 0.2): plate position 0.2 m is beyond the travel of ±0.15 m"
        ),
        f'scenario = "{PLATES.parent.as_posix()}/../scenarios/paper/ep1_step_15cm.toml"\n'
        '[metrics]\nx = { kind = "mean" }\n': "metrics.x: mean needs a column",
        f'scenario = "{PLATES.parent.as_posix()}/../scenarios/paper/ep1_step_15cm.toml"\n'
        'metric = 3\n': "bad.toml:2:1: unknown field `metric`",
    }
    for text, expected in cases.items():
        spec = tmp_path / "bad.toml"
        spec.write_text(text)
        out = tmp_path / "never"
        run = cli_sweep(spec, out)
        assert run.returncode == 1 and expected in run.stderr, (text, run.stderr)
        assert not out.exists()
        with pytest.raises(ValueError) as e:
            svquad.sweep(spec)
        assert expected in str(e.value)


@pytest.mark.timeout(240)
def test_a_sweep_and_a_vector_env_on_a_ray_cluster_give_the_local_results(tmp_path):
    """A real Ray cluster, a head and a second node started here, inside a network namespace
    of their own (``unshare``, as root): its only interface is the loopback, so every socket of
    the cluster is on 127.0.0.1, and leaving the namespace ends every process started in it."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        pytest.fail("the Ray test needs unshare and ip (util-linux, iproute2)")
    local = tmp_path / "local"
    svquad.sweep(REPOSITION, out=local)
    out, temp = tmp_path / "ray", Path(os.environ.get("RAY_TEST_TMP", "/tmp")) / f"svq-ray-{os.getpid()}"
    temp.mkdir(parents=True, exist_ok=True)
    helper = Path(__file__).with_name("ray_cluster_sweep.py")
    script = f'ip link set lo up && exec "{sys.executable}" "{helper}" "{REPOSITION}" "{out}" "{temp}" --vector-env'
    try:
        run = subprocess.run(
            ["unshare", "--net", "--pid", "--fork", "--mount-proc", "sh", "-c", script],
            capture_output=True,
            text=True,
            timeout=200,
        )
    finally:
        shutil.rmtree(temp, ignore_errors=True)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert (out / "nodes.txt").read_text().split() == ["127.0.0.1", "127.0.0.1"]
    assert (out / "summary.csv").read_text() == (local / "summary.csv").read_text()
    assert len(table(out / "summary.csv")) == 12
    # The vector env's workers on the cluster step the same episodes as local vector envs.
    assert (out / "vector_env.txt").read_text() == "equal True\n"
