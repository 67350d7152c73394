"""The Python package built from the Rust core (issue 24): ``svquad.Sim``, ``svquad.Batch``,
``svquad.run_scenario`` and their errors, checked against the real binary's scenario runner.

The package under test is the wheel scripts/test builds with maturin and installs into the
virtual environment, imported from site-packages (not from the source tree).
"""

import csv
import subprocess
import threading
import time

import numpy as np
import pytest

import svquad
from conftest import REPO, binary_path

EP1_STEP = REPO / "scenarios" / "paper" / "ep1_step_15cm.toml"


def test_the_package_is_the_installed_wheel_not_the_source_tree():
    assert "site-packages" in svquad.__file__, svquad.__file__
    assert svquad.COLUMNS[:4] == ("t_s", "n_m", "e_m", "d_m")
    assert len(svquad.COLUMNS) == 40


def cli_trace(tmp_path, scenario):
    out = tmp_path / "out"
    subprocess.run([str(binary_path()), "scenario", str(scenario), "--out", str(out)], check=True, capture_output=True)
    with open(out / "trace.csv") as f:
        rows = list(csv.DictReader(f))
    return rows


def test_a_sim_flies_the_paper_ep1_step_as_the_scenario_runner_does(tmp_path):
    sim = svquad.Sim(model="paper", start={"altitude_m": 10})
    sim.attitude(0.0, 0.0)
    sim.run_for(1.0)
    sim.plates(ep1_m=0.15)
    sim.run_for(4.0)
    state = sim.state()
    assert state.shape == (40,) and state.dtype == np.float64
    s = sim.state_dict()
    assert s["t_s"] == pytest.approx(5.0, abs=1e-9)
    # The paper's steady roll for a 15 cm step.
    assert s["roll_rad"] == pytest.approx(0.160, rel=0.02)
    # The very same flight as `svquad scenario` (its trace is written with 6 decimals).
    row = next(r for r in cli_trace(tmp_path, EP1_STEP) if abs(float(r["t_s"]) - 5.0) < 1e-9)
    for name in ("roll_rad", "e_m", "ep1_m", "t1_n", "com_y_m"):
        assert float(row[name]) == pytest.approx(s[name], abs=2e-6), name
    # And run_scenario gives it as arrays, every column of the trace.
    trace = svquad.run_scenario(str(EP1_STEP))
    assert list(trace) == list(svquad.COLUMNS) + ["open_loop"]
    i = int(np.argmin(abs(trace["t_s"] - 5.0)))
    assert trace["roll_rad"][i] == s["roll_rad"]
    assert trace["open_loop"].dtype == np.bool_


def cli_error(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    run = subprocess.run(
        [str(binary_path()), "scenario", str(path), "--out", str(tmp_path / "o")], capture_output=True, text=True
    )
    assert run.returncode == 1
    return run.stderr


def test_errors_are_python_exceptions_with_the_clis_words(tmp_path):
    sim = svquad.Sim(start={"altitude_m": 10})
    with pytest.raises(ValueError) as e:
        sim.plates(ep1_m=0.3)
    message = str(e.value)
    assert message == "plate position 0.3 m is beyond the travel of ±0.15 m (SV_PLATE_TRAVEL)"
    stderr = cli_error(tmp_path, "duration_s = 1\n[[event]]\nt_s = 0\nplates = { ep1_m = 0.3 }\n")
    assert message in stderr, stderr

    with pytest.raises(ValueError) as e:
        svquad.Sim(params={"SV_PLATE_TRAVEL": 9})
    stderr = cli_error(tmp_path, "duration_s = 1\n[params]\nSV_PLATE_TRAVEL = 9\n")
    assert str(e.value) in stderr, (str(e.value), stderr)

    with pytest.raises(ValueError, match="unknown parameter 'NO_SUCH'"):
        sim.set_param("NO_SUCH", 1)
    with pytest.raises(ValueError) as e:
        svquad.Sim(model="toy")
    stderr = cli_error(tmp_path, 'duration_s = 1\nmodel = "toy"\n')
    assert str(e.value) == 'model must be "paper" or "multibody", got "toy"' and str(e.value) in stderr
    with pytest.raises(FileNotFoundError, match="cannot read"):
        svquad.run_scenario(str(tmp_path / "missing.toml"))
    # A refused command changes nothing: the vehicle still holds what it held.
    before = sim.state()
    with pytest.raises(ValueError):
        sim.attitude(float("nan"), 0.0)
    sim.step(10)
    assert abs(sim.state_dict()["roll_rad"]) < 1e-9 and before[0] == 0.0


def test_parameters_by_name_with_their_ranges():
    sim = svquad.Sim(model="multibody", params={"SV_ASSIST_R": 0.1}, seed=42)
    assert sim.param("SIM_MODEL") == 1
    assert sim.param("SV_ASSIST_R") == pytest.approx(0.1)
    assert sim.param("SIM_SEED") == 42
    assert sim.set_param("SV_ASSIST_R", 0.12) == pytest.approx(0.12)
    with pytest.raises(ValueError, match="SV_ASSIST_R: 5 is outside"):
        sim.set_param("SV_ASSIST_R", 5.0)
    assert sim.param("SV_ASSIST_R") == pytest.approx(0.12)
    with pytest.raises(ValueError, match="SIM_MODEL: expected an integer value"):
        sim.set_param("SIM_MODEL", 0.5)
    assert sim.changed_params() == {"SIM_MODEL": 1.0, "SV_ASSIST_R": pytest.approx(0.12), "SIM_SEED": 42.0}


def test_every_kind_of_setpoint_flies():
    def fly(command, seconds=2.0):
        sim = svquad.Sim(start={"altitude_m": 10})
        command(sim)
        sim.run_for(seconds)
        return sim.state_dict()

    assert fly(lambda s: s.position(north_m=3.0))["n_m"] == pytest.approx(3.0, abs=0.5)
    assert fly(lambda s: s.position(altitude_m=12.0), 4.0)["alt_m"] == pytest.approx(12.0, abs=0.3)
    assert fly(lambda s: s.velocity(1.0, 0.0), 4.0)["vn_mps"] == pytest.approx(1.0, abs=0.1)
    assert fly(lambda s: s.attitude(0.1, 0.0), 1.0)["roll_rad"] == pytest.approx(0.1, abs=0.01)
    assert fly(lambda s: s.rates(0.0, 0.1), 1.0)["pitch_rad"] == pytest.approx(0.1, abs=0.02)
    assert fly(lambda s: s.climb_rate(1.0), 3.0)["alt_m"] > 11.5
    assert fly(lambda s: s.yaw(0.5), 3.0)["yaw_rad"] == pytest.approx(0.5, abs=0.02)
    assert fly(lambda s: s.yaw_rate(0.2), 2.0)["yaw_rad"] > 0.3
    assert fly(lambda s: s.collective(0.0), 0.5)["vd_mps"] > 3.0  # motors off: it falls
    assert fly(lambda s: s.thrusts([0.0, 0.0, 0.0, 0.0]), 0.5)["vd_mps"] > 3.0
    s = svquad.Sim(start={"altitude_m": 10})
    s.plate_mode("assist")
    s.attitude(0.3, 0.0)
    s.run_for(2.0)
    assert s.state_dict()["ep1_m"] > 0.05  # assist moves EP1 toward the side it rolls to
    with pytest.raises(ValueError, match='plate_mode must be "manual" or "assist" or "locked", got "sideways"'):
        s.plate_mode("sideways")


def test_a_diverged_vehicle_says_so_and_a_reset_starts_it_again():
    # 6,000 times the paper's yaw drag and a 200 N motor: a yaw command asks about 10⁷ rad/s²,
    # which fixed-step RK4 at 1 kHz cannot follow.
    sim = svquad.Sim(params={"SV_DRAG_FACTOR": 1.0, "SV_THR_MAX": 200.0}, start={"altitude_m": 10})
    sim.yaw_rate(1.0)
    with pytest.raises(svquad.DivergedError, match="diverged"):
        sim.run_for(5.0)
    with pytest.raises(svquad.DivergedError):
        sim.step()
    sim.reset()
    assert sim.steps == 0 and sim.state_dict()["alt_m"] == 10.0
    sim.step(100)


def gusty_batch(n, threads):
    return svquad.Batch(n, params={"SIM_GUST_STD": 2.0}, seed=5, start={"altitude_m": 10}, threads=threads)


def test_a_batch_is_the_same_on_one_core_as_on_two_and_each_vehicle_is_a_sim():
    states = []
    for threads in (1, 2):
        b = gusty_batch(64, threads)
        targets = np.column_stack([np.linspace(-5, 5, 64), np.zeros(64)])
        b.position(targets)
        b.plates(np.tile([0.05, -0.05], (64, 1)))
        b.step(1500)
        states.append(b.state())
    assert states[0].shape == (64, 40)
    assert np.array_equal(states[0], states[1], equal_nan=True)
    # Vehicle i is the Sim with seed 5 + i, flown alone.
    sim = svquad.Sim(params={"SIM_GUST_STD": 2.0}, seed=5 + 7, start={"altitude_m": 10})
    sim.position(north_m=-5 + 10 * 7 / 63, east_m=0.0)
    sim.plates(ep1_m=0.05, ep2_m=-0.05)
    sim.step(1500)
    assert np.array_equal(states[0][7], sim.state(), equal_nan=True)
    # Each flies toward its own target, 5 m south for the first, 5 m north for the last.
    assert states[0][0, 1] < -2.0 and states[0][63, 1] > 2.0


def test_a_batch_refuses_a_bad_action_for_every_vehicle():
    b = svquad.Batch(4, start={"altitude_m": 10})
    before = b.state()
    with pytest.raises(ValueError, match=r"vehicle 2: plate position 0.5 m is beyond the travel"):
        b.plates([[0, 0], [0, 0], [0.5, 0], [0, 0]])
    with pytest.raises(ValueError, match=r"expected an array of shape \(4, 2\)"):
        b.attitude(np.zeros((3, 2)))
    # A position with its altitude is two commands: a bad north refuses the altitudes too.
    with pytest.raises(ValueError, match="vehicle 3: position must be finite numbers, got NaN"):
        b.position([[0, 0, 12], [0, 0, 12], [0, 0, 12], [float("nan"), 0, 12]])
    b.step(100)
    after = b.state()
    assert np.array_equal(after[:, 13:15], before[:, 13:15])  # no plate moved
    assert np.all(after[:, svquad.COLUMNS.index("alt_sp_m")] == 10.0)
    b.reset([1], positions=[[1.0, 2.0, 5.0]], seeds=[9])
    s = b.state()
    assert list(s[1, 1:3]) == [1.0, 2.0] and s[1, 21] == 5.0 and s[1, 0] == 0.0
    assert s[0, 0] == pytest.approx(0.1)
    assert b.diverged() == [False] * 4


def test_the_gil_is_released_while_rust_steps():
    b = svquad.Batch(200, start={"altitude_m": 10})
    counted = 0
    worker = threading.Thread(target=b.step, args=(20000,))
    worker.start()
    while worker.is_alive():
        counted += 1
        time.sleep(0)
    worker.join()
    # Had the step held the GIL, this thread could not have run until it ended.
    assert counted > 100, counted
    assert b.state()[0, 0] == pytest.approx(20.0)
