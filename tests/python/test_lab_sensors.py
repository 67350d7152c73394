"""Sensors and the estimator in the Python API (issue 35): ``Sim`` and ``Batch`` fly on the
truth unless ``EKF2_EN`` is 1, then on their EKF's estimate, which ``estimate()`` returns
beside the true ``state()``; the environments take ``sensors=True`` and observe the estimate.
"""

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import svquad

C = {name: i for i, name in enumerate(svquad.COLUMNS)}
POS = [C["n_m"], C["e_m"], C["d_m"]]
VEL = [C["vn_mps"], C["ve_mps"], C["vd_mps"]]
ATT = [C["roll_rad"], C["pitch_rad"]]
HOVER = {"altitude_m": 10}


def hover_errors(sim, seconds):
    """The estimate's RMS errors against the truth over ``seconds`` of a hover: position, m,
    velocity, m/s, tilt, rad."""
    pos, vel, att = [], [], []
    for _ in range(int(seconds * 50)):
        sim.step(20)
        t, e = sim.state(), sim.estimate()
        pos.append(np.linalg.norm(e[POS] - t[POS]))
        vel.append(np.linalg.norm(e[VEL] - t[VEL]))
        att.append(np.linalg.norm(e[ATT] - t[ATT]))
    rms = lambda x: float(np.sqrt(np.mean(np.square(x))))  # noqa: E731
    return rms(pos), rms(vel), rms(att)


def test_a_sim_flies_on_the_truth_unless_the_estimator_is_asked_for():
    truth = svquad.Sim(start=HOVER)
    assert truth.param("EKF2_EN") == 0
    truth.run_for(2.0)
    assert np.array_equal(truth.state(), truth.estimate(), equal_nan=True)

    sim = svquad.Sim(params={"EKF2_EN": 1}, start=HOVER)
    pos, vel, att = hover_errors(sim, 20.0)
    print(f"hover on the estimate, 20 s: position {pos:.3f} m, velocity {vel:.3f} m/s, tilt {np.degrees(att):.3f} deg RMS")
    # The estimate is an estimate: never the truth, and within EKF2's figures of it.
    assert 0.0 < pos < 0.5 and 0.0 < vel < 0.2 and 0.0 < np.degrees(att) < 0.5
    # Flying on it, the vehicle holds its hover.
    s = sim.state()
    assert abs(-s[C["d_m"]] - 10.0) < 0.5 and np.hypot(s[C["n_m"]], s[C["e_m"]]) < 0.5


def test_with_the_estimator_the_same_seed_gives_the_same_flight_and_another_seed_another():
    def flight(seed):
        sim = svquad.Sim(params={"EKF2_EN": 1}, seed=seed, start=HOVER)
        sim.position(north_m=5.0)
        sim.run_for(5.0)
        return sim.state(), sim.estimate()

    a, b, c = flight(3), flight(3), flight(4)
    assert np.array_equal(a[0], b[0], equal_nan=True) and np.array_equal(a[1], b[1], equal_nan=True)
    assert not np.array_equal(a[1], c[1], equal_nan=True)


def test_a_batch_on_its_estimators_is_the_same_on_one_core_as_on_two_and_each_vehicle_a_sim():
    results = []
    for threads in (1, 2):
        b = svquad.Batch(16, params={"EKF2_EN": 1}, seed=5, start=HOVER, threads=threads)
        b.position(np.column_stack([np.linspace(-3, 3, 16), np.zeros(16)]))
        b.step(3000)
        results.append((b.state(), b.estimate()))
    for k in (0, 1):
        assert np.array_equal(results[0][k], results[1][k], equal_nan=True)
    truth, estimate = results[0]
    assert not np.array_equal(truth[:, POS], estimate[:, POS])
    # Vehicle i is the Sim with seed 5 + i.
    sim = svquad.Sim(params={"EKF2_EN": 1}, seed=5 + 9, start=HOVER)
    sim.position(north_m=-3 + 6 * 9 / 15, east_m=0.0)
    sim.step(3000)
    assert np.array_equal(truth[9], sim.state(), equal_nan=True)
    assert np.array_equal(estimate[9], sim.estimate(), equal_nan=True)


def test_an_environment_with_sensors_observes_the_noisy_estimate():
    plain = gym.make("svquad/Hover-v0")
    noisy = gym.make("svquad/Hover-v0", sensors=True)
    check_env(noisy.unwrapped, skip_render_check=True)
    obs_plain, _ = plain.reset(seed=1)
    obs_noisy, _ = noisy.reset(seed=1)
    zero = np.zeros(5, np.float32)
    gaps = []
    for _ in range(100):
        obs_plain, *_ = plain.step(zero)
        obs_noisy, *_ = noisy.step(zero)
        task = noisy.unwrapped.task
        truth = task.batch.state()
        seen_truth = truth[0, POS] - task.target[0]
        gaps.append(np.linalg.norm(obs_noisy[0:3] - seen_truth))
    # What it sees is the estimate: off the truth by the estimator's error, no more.
    assert 0.0 < np.mean(gaps) < 1.0, np.mean(gaps)
    # The vector environment takes the option too.
    vec = gym.make_vec("svquad/Hover-v0", num_envs=4, vectorization_mode="vector_entry_point", sensors=True)
    obs, _ = vec.reset(seed=2)
    assert obs.shape == (4, 14) and vec.unwrapped.task.batch.param("EKF2_EN") == 1
