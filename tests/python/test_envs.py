"""The Gymnasium environments (issue 24): registered ids, Gymnasium's own checker, the vector
environment on one Batch, and tasks that a simple controller solves and doing nothing fails.
"""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import svquad  # noqa: F401  (registers the environments)

IDS = ["svquad/Hover-v0", "svquad/Reposition-v0"]
TILT = {"svquad/Hover-v0": 0.35, "svquad/Reposition-v0": 0.6}


def pd(obs, tilt):
    """A position PD through the attitude: what a policy must at least learn."""
    e, v = obs[..., 0:3], obs[..., 3:6]
    an, ae = -0.6 * e[..., 0] - 1.6 * v[..., 0], -0.6 * e[..., 1] - 1.6 * v[..., 1]
    roll = np.clip(ae / 9.81, -tilt, tilt) / tilt
    pitch = np.clip(-an / 9.81, -tilt, tilt) / tilt
    climb = np.clip(e[..., 2], -2, 2) / 2
    zero = np.zeros_like(roll)
    return np.stack([roll, pitch, climb, zero, zero], axis=-1).astype(np.float32)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasiums_checker_passes(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (14,) and env.action_space.shape == (5,)


def episode(env_id, policy, seed=4):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        total += r
        steps += 1
        if terminated or truncated:
            return total, steps, terminated, info


def test_the_reposition_task_is_reached_by_a_controller_and_not_by_doing_nothing():
    total, steps, arrived, info = episode("svquad/Reposition-v0", lambda o: pd(o, 0.6))
    assert arrived and info["distance_m"] < 1.0 and steps < 1500
    assert total > 20.0
    idle_total, idle_steps, idle_arrived, _ = episode("svquad/Reposition-v0", lambda o: np.zeros(5, np.float32))
    assert not idle_arrived and idle_steps == 1500 and idle_total < 0
    # The same seed, the same episode.
    assert episode("svquad/Reposition-v0", lambda o: pd(o, 0.6)) == (total, steps, arrived, info)


def test_the_hover_task_has_gusts_a_controller_rejects():
    held, steps, crashed, held_info = episode("svquad/Hover-v0", lambda o: pd(o, 0.35))
    drifted, _, _, drift_info = episode("svquad/Hover-v0", lambda o: np.zeros(5, np.float32))
    assert steps == 500 and not crashed
    assert held > drifted / 2  # rewards are negative: holding the point loses under half
    assert drift_info["distance_m"] > 2.0 > held_info["distance_m"]


@pytest.mark.parametrize("env_id", IDS)
def test_the_vector_env_runs_on_one_batch_and_resets_an_ended_episode_at_the_next_step(env_id):
    venv = gym.make_vec(env_id, num_envs=16, vectorization_mode="vector_entry_point")
    assert type(venv).__name__.endswith("VectorEnv") and len(venv.unwrapped.task.batch) == 16
    obs, _ = venv.reset(seed=3)
    again, _ = venv.reset(seed=3)
    assert obs.shape == (16, 14) and np.array_equal(obs, again)
    limit = 500 if "Hover" in env_id else 1500
    ended, restarted = np.zeros(16, dtype=bool), 0
    for _ in range(limit + 2):
        obs, reward, terminated, truncated, _ = venv.step(pd(obs, TILT[env_id]))
        assert reward.shape == (16,) and np.all(np.isfinite(reward))
        if ended.any():
            # The step after an episode ends starts the next one: reward 0, the start's
            # observation (level, at rest).
            assert np.all(reward[ended] == 0) and not np.any((terminated | truncated)[ended])
            assert np.all(obs[ended, 3:9] == 0)
            restarted += ended.sum()
        ended = terminated | truncated
    # Every episode ended within the limit (truncated at it, or arrived before) and restarted.
    assert restarted >= 16
