"""Gymnasium environments of the structure-varying quadrotor, stepped in Rust.

Two tasks, each a single environment (``gymnasium.make``) and a vector environment backed by
one :class:`svquad.Batch` (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``),
or by several on Ray actors (:class:`RayVectorEnv`):

``svquad/Hover-v0``
    Hold a point 10 m up under gusts (``SIM_GUST_STD`` 2 m/s acting through a linear drag
    ``SIM_DRAG_LIN`` of 0.3 /s, a new gust seed each episode),
    starting up to 1 m away from it. Reward per step: ``-(|e| + 0.1 |v| + 0.01 |a|²)``, ``e`` the
    position error, m, ``v`` the velocity, m/s, ``a`` the action. Terminates on a tilt beyond
    1.2 rad, an error beyond 10 m, an altitude under 0.5 m, or diverged physics; truncates after
    10 s (500 steps).
``svquad/Reposition-v0``
    The paper's fast reposition: from a hover at 10 m, reach a target 20 to 60 m away (east,
    north or between) and stop there, soonest; moving the plates to tilt further is allowed.
    Reward per step: the distance gained, m, minus 0.02; +10 on arrival (within 1 m at under
    1 m/s, which terminates the episode); -10 on a crash (the same limits as Hover, error beyond
    100 m). Truncates after 30 s (1,500 steps).

Both act at 50 Hz (``control_hz``), 20 physics steps of 1 ms per action.

Both fly on the plant's truth, as the paper assumes, unless made with ``sensors=True``: then
each vehicle has PX4 SITL's simulated IMU, barometer, magnetometer and GPS and flies on its
EKF's estimate (``EKF2_EN`` 1), and the observation is that estimate, noisy as an onboard
policy would see it; rewards and ends are still judged on the truth.

Action, ``Box(-1, 1, (5,))``: roll and pitch setpoints (times ``max_tilt_rad``, 0.35 rad
Hover, 0.6 rad Reposition), climb rate (times 2 m/s), EP1 and EP2 setpoints (times the travel,
``SV_PLATE_TRAVEL``, 0.15 m); yaw is held at 0.

Observation, ``Box((14,), float32)``, each value clipped to its bounds (1 km, 100 m/s, π rad,
50 rad/s, the travel): position error to the target, north, east,
down, m; velocity north, east, down, m/s; roll, pitch, yaw, rad; body rates p, q, r, rad/s;
EP1, EP2 positions, m.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Optional

import numpy as np
import numpy.typing as npt

import gymnasium as gym
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from ._core import Batch
from . import COLUMNS

if TYPE_CHECKING:
    from ._core import _Model

# States (one row per vehicle, float64) and rewards; observations and actions (float32);
# which vehicles terminated or truncated; which vehicles, by index.
Floats = npt.NDArray[np.float64]
Observations = npt.NDArray[np.float32]
Actions = npt.NDArray[np.float32]
Flags = npt.NDArray[np.bool_]
Indices = npt.NDArray[np.integer[Any]]

_C = {name: i for i, name in enumerate(COLUMNS)}
_POS = [_C["n_m"], _C["e_m"], _C["d_m"]]
_VEL = [_C["vn_mps"], _C["ve_mps"], _C["vd_mps"]]
_ATT = [_C["roll_rad"], _C["pitch_rad"], _C["yaw_rad"]]
_RATES = [_C["p_radps"], _C["q_radps"], _C["r_radps"]]
_PLATES = [_C["ep1_m"], _C["ep2_m"]]

ALTITUDE_M = 10.0
OBS_SIZE = 14
ACT_SIZE = 5


class _Task:
    """One task over ``n`` vehicles: targets, actions, observations, rewards, ends."""

    name = ""
    max_tilt_rad = 0.35
    max_steps = 500
    max_error_m = 10.0
    gusts_mps = 0.0
    drag_lin = 0.0

    def __init__(
        self,
        n: int,
        control_hz: float = 50.0,
        model: _Model = "paper",
        threads: Optional[int] = None,
        sensors: bool = False,
    ) -> None:
        self.batch = Batch(
            n,
            model=model,
            params={
                "SIM_GUST_STD": self.gusts_mps,
                "SIM_DRAG_LIN": self.drag_lin,
                "EKF2_EN": 1 if sensors else 0,
            },
            start={"altitude_m": ALTITUDE_M},
            threads=threads,
        )
        self.sensors = sensors
        self.n = n
        rate_hz = self.batch.param("SIM_RATE_HZ")
        self.steps_per_action = max(1, round(rate_hz / control_hz))
        self.dt_s = self.steps_per_action / rate_hz
        self.travel_m = self.batch.param("SV_PLATE_TRAVEL")
        self.scale = np.array(
            [self.max_tilt_rad, self.max_tilt_rad, 2.0, self.travel_m, self.travel_m]
        )
        self.target: Floats = np.zeros((n, 3))  # north, east, down
        self.distance: Floats = np.zeros(n)
        self.elapsed = np.zeros(n, dtype=np.int64)
        self.batch.yaw(np.zeros(n))

    def reset(self, idx: Indices, rng: np.random.Generator) -> Floats:
        """Starts the vehicles ``idx`` on new episodes drawn from ``rng``."""
        k = len(idx)
        start, target = self.draw(k, rng)
        seeds = rng.integers(0, 2**31 - 1, size=k)
        self.batch.reset(list(map(int, idx)), positions=start, seeds=list(map(int, seeds)))
        self.target[idx] = np.column_stack([target[:, 0], target[:, 1], -target[:, 2]])
        self.elapsed[idx] = 0
        state = self.batch.state()
        self.distance[idx] = self._distance(state)[idx]
        return state

    def act(self, action: npt.ArrayLike) -> Floats:
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(self.n, ACT_SIZE), -1.0, 1.0)
        u = a * self.scale
        self.batch.attitude(u[:, 0:2])
        self.batch.climb_rate(u[:, 2])
        self.batch.plates(u[:, 3:5])
        self.batch.step(self.steps_per_action)
        self.elapsed += 1
        return a

    def observe(self, state: Floats) -> Observations:
        """The observation of ``state`` (the truth), or with sensors of the estimate."""
        if self.sensors:
            state = self.batch.estimate()
        obs = np.empty((self.n, OBS_SIZE), dtype=np.float32)
        obs[:, 0:3] = state[:, _POS] - self.target
        obs[:, 3:6] = state[:, _VEL]
        obs[:, 6:9] = state[:, _ATT]
        obs[:, 9:12] = state[:, _RATES]
        obs[:, 12:14] = state[:, _PLATES]
        limit = _obs_limit(self)
        return np.clip(np.nan_to_num(obs, nan=0.0), -limit, limit)

    def _distance(self, state: Floats) -> Floats:
        distance: Floats = np.linalg.norm(state[:, _POS] - self.target, axis=1)
        return distance

    def crashed(self, state: Floats) -> Flags:
        roll, pitch = state[:, _ATT[0]], state[:, _ATT[1]]
        tilt = np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))
        bad = ~np.all(np.isfinite(state[:, _POS + _VEL]), axis=1)
        altitude = -state[:, _POS[2]]
        crashed: Flags = (
            bad
            | np.asarray(self.batch.diverged())
            | (tilt > 1.2)
            | (altitude < 0.5)
            | (self._distance(state) > self.max_error_m)
        )
        return crashed

    def draw(self, k: int, rng: np.random.Generator) -> tuple[Floats, Floats]:
        """``k`` episodes' starts and targets, rows of north, east and altitude, m."""
        raise NotImplementedError

    def outcome(self, state: Floats, action: Floats) -> tuple[Floats, Flags, Flags]:
        """Rewards, terminations and truncations after a step."""
        raise NotImplementedError


class _Hover(_Task):
    name = "Hover"
    gusts_mps = 2.0
    # The air's hold on the body (SIM_DRAG_LIN, 1/s): without drag the gusts push nothing.
    drag_lin = 0.3

    def draw(self, k: int, rng: np.random.Generator) -> tuple[Floats, Floats]:
        target = np.tile([0.0, 0.0, ALTITUDE_M], (k, 1))
        start = target + rng.uniform(-1.0, 1.0, size=(k, 3))
        return start, target

    def outcome(self, state: Floats, action: Floats) -> tuple[Floats, Flags, Flags]:
        e = self._distance(state)
        v = np.linalg.norm(state[:, _VEL], axis=1)
        reward = -(e + 0.1 * v + 0.01 * np.sum(action**2, axis=1))
        terminated = self.crashed(state)
        truncated = (self.elapsed >= self.max_steps) & ~terminated
        return np.nan_to_num(reward, nan=-10.0), terminated, truncated


class _Reposition(_Task):
    name = "Reposition"
    max_tilt_rad = 0.6
    max_steps = 1500
    max_error_m = 100.0

    def draw(self, k: int, rng: np.random.Generator) -> tuple[Floats, Floats]:
        start = np.tile([0.0, 0.0, ALTITUDE_M], (k, 1))
        bearing = rng.uniform(0.0, np.pi / 2, size=k)
        dist = rng.uniform(20.0, 60.0, size=k)
        target = start + np.column_stack(
            [dist * np.cos(bearing), dist * np.sin(bearing), np.zeros(k)]
        )
        return start, target

    def outcome(self, state: Floats, action: Floats) -> tuple[Floats, Flags, Flags]:
        d = self._distance(state)
        v = np.linalg.norm(state[:, _VEL], axis=1)
        reward = (self.distance - d) - 0.02
        self.distance = d
        arrived = (d < 1.0) & (v < 1.0)
        crashed = self.crashed(state)
        reward = reward + 10.0 * arrived - 10.0 * crashed
        terminated = arrived | crashed
        truncated = (self.elapsed >= self.max_steps) & ~terminated
        return np.nan_to_num(reward, nan=-10.0), terminated, truncated


def _obs_limit(task: _Task) -> Observations:
    """What an observation is clipped to: beyond any flight the task lets go on."""
    t = task.travel_m
    return np.array(
        [1e3, 1e3, 1e3, 100, 100, 100, np.pi, np.pi, np.pi, 50, 50, 50, t, t], dtype=np.float32
    )


def _spaces(task: _Task) -> tuple[spaces.Box[np.float32], spaces.Box[np.float32]]:
    limit = _obs_limit(task)
    obs = spaces.Box(-limit, limit, dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, shape=(ACT_SIZE,), dtype=np.float32)
    return obs, act


class _SingleEnv(gym.Env[Observations, Actions]):
    metadata: dict[str, Any] = {"render_modes": []}
    _task_class: type[_Task] = _Task

    def __init__(
        self, control_hz: float = 50.0, model: _Model = "paper", sensors: bool = False
    ) -> None:
        self.task = self._task_class(1, control_hz=control_hz, model=model, sensors=sensors)
        self.observation_space, self.action_space = _spaces(self.task)

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[dict[str, Any]] = None
    ) -> tuple[Observations, dict[str, Any]]:
        super().reset(seed=seed)
        state = self.task.reset(np.array([0]), self.np_random)
        return self.task.observe(state)[0], {}

    def step(
        self, action: npt.ArrayLike
    ) -> tuple[Observations, float, bool, bool, dict[str, Any]]:
        a = self.task.act(action)
        state = self.task.batch.state()
        reward, terminated, truncated = self.task.outcome(state, a)
        obs = self.task.observe(state)[0]
        info = {"distance_m": float(self.task._distance(state)[0])}
        return obs, float(reward[0]), bool(terminated[0]), bool(truncated[0]), info


class _BatchVectorEnv(VectorEnv[Observations, Actions, npt.NDArray[Any]]):
    """``num_envs`` episodes on one :class:`svquad.Batch`, stepped together in Rust; an
    episode that ends is reset at the next step (Gymnasium's next-step autoreset)."""

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
    _task_class: type[_Task] = _Task

    def __init__(
        self,
        num_envs: int = 16,
        control_hz: float = 50.0,
        model: _Model = "paper",
        threads: Optional[int] = None,
        sensors: bool = False,
        **kwargs: Any,
    ) -> None:
        self.num_envs = num_envs
        self.task = self._task_class(
            num_envs, control_hz=control_hz, model=model, threads=threads, sensors=sensors
        )
        self.single_observation_space, self.single_action_space = _spaces(self.task)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self._autoreset = np.zeros(num_envs, dtype=bool)

    def reset(
        self,
        *,
        seed: Optional[int] = None,
        options: Optional[dict[str, Any]] = None,
    ) -> tuple[Observations, dict[str, Any]]:
        super().reset(seed=seed)
        state = self.task.reset(np.arange(self.num_envs), self.np_random)
        self._autoreset[:] = False
        return self.task.observe(state), {}

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[Observations, Floats, Flags, Flags, dict[str, Any]]:
        a = self.task.act(actions)
        state = self.task.batch.state()
        reward, terminated, truncated = self.task.outcome(state, a)
        again = np.flatnonzero(self._autoreset)
        if again.size:
            # These ended at the last step: this step starts their next episode.
            state = self.task.reset(again, self.np_random)
            reward[again] = 0.0
            terminated[again] = False
            truncated[again] = False
        self._autoreset = terminated | truncated
        return self.task.observe(state), reward, terminated, truncated, {}


class HoverEnv(_SingleEnv):
    """``svquad/Hover-v0`` (see the module's description)."""

    _task_class = _Hover


class RepositionEnv(_SingleEnv):
    """``svquad/Reposition-v0`` (see the module's description)."""

    _task_class = _Reposition


class HoverVectorEnv(_BatchVectorEnv):
    """``svquad/Hover-v0`` as a vector environment on one Batch."""

    _task_class = _Hover


class RepositionVectorEnv(_BatchVectorEnv):
    """``svquad/Reposition-v0`` as a vector environment on one Batch."""

    _task_class = _Reposition


# The vector environments by their ids, as a Ray actor makes them.
_VECTOR_ENVS: dict[str, type[_BatchVectorEnv]] = {
    "svquad/Hover-v0": HoverVectorEnv,
    "svquad/Reposition-v0": RepositionVectorEnv,
}


class RayVectorEnv(VectorEnv[Observations, Actions, npt.NDArray[Any]]):
    """A vector environment whose episodes are stepped by Ray actors, each holding a vector
    environment of its own on one :class:`svquad.Batch` (``num_envs`` shared among
    ``num_workers``). Each step scatters the actions and gathers the results in one round trip
    per worker; the episodes of worker ``k`` are those of a local vector environment of its
    size reset with ``seed + k``.

    ``ray.init`` must have been called (or ``address`` given: ``"auto"`` for the running
    cluster). Needs svquad installed on every node.
    """

    metadata: dict[str, Any] = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        env_id: str = "svquad/Hover-v0",
        num_envs: int = 64,
        num_workers: int = 2,
        address: Optional[str] = None,
        **kwargs: Any,
    ) -> None:
        import ray

        if not ray.is_initialized():
            ray.init(address=address, log_to_driver=False)
        local_class = _VECTOR_ENVS.get(env_id)
        if local_class is None:
            raise ValueError(f"{env_id} is not an svquad environment (svquad/Hover-v0, svquad/Reposition-v0)")
        if not 1 <= num_workers <= num_envs:
            raise ValueError(f"num_workers = {num_workers}: give 1 to num_envs ({num_envs}) workers")
        self.num_envs = num_envs
        sizes = [num_envs * (k + 1) // num_workers - num_envs * k // num_workers for k in range(num_workers)]
        self._cuts = np.cumsum([0] + sizes)
        worker = ray.remote(num_cpus=1)(_RayEnvWorker)
        # Ray's types know an actor's methods only when declared with ray.method; these are
        # plain methods of _RayEnvWorker, so the handles stay untyped.
        self._workers: list[Any] = [worker.remote(env_id, n, kwargs) for n in sizes]
        self._ray = ray
        local = local_class(num_envs=1)
        self.single_observation_space = local.single_observation_space
        self.single_action_space = local.single_action_space
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)

    def reset(
        self,
        *,
        seed: Optional[int] = None,
        options: Optional[dict[str, Any]] = None,
    ) -> tuple[Observations, dict[str, Any]]:
        super().reset(seed=seed)
        seeds = [None if seed is None else seed + k for k in range(len(self._workers))]
        parts: list[Observations] = self._ray.get([w.reset.remote(s) for w, s in zip(self._workers, seeds)])
        return np.concatenate(parts), {}

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[Observations, Floats, Flags, Flags, dict[str, Any]]:
        a = np.asarray(actions)
        parts: list[tuple[Observations, Floats, Flags, Flags]] = self._ray.get(
            [w.step.remote(a[start:stop]) for w, start, stop in zip(self._workers, self._cuts[:-1], self._cuts[1:])]
        )
        obs = np.concatenate([p[0] for p in parts])
        reward = np.concatenate([p[1] for p in parts])
        terminated = np.concatenate([p[2] for p in parts])
        truncated = np.concatenate([p[3] for p in parts])
        return obs, reward, terminated, truncated, {}

    def close_extras(self, **kwargs: Any) -> None:
        for w in self._workers:
            self._ray.kill(w)


class _RayEnvWorker:
    """One Ray actor of :class:`RayVectorEnv`: a local vector environment on one Batch."""

    def __init__(self, env_id: str, n: int, kwargs: dict[str, Any]) -> None:
        # One core per actor: Ray places as many actors on a node as it has CPUs.
        self.env = _VECTOR_ENVS[env_id](num_envs=n, threads=1, **kwargs)

    def reset(self, seed: Optional[int]) -> Observations:
        return self.env.reset(seed=seed)[0]

    def step(self, actions: Actions) -> tuple[Observations, Floats, Flags, Flags]:
        obs, reward, terminated, truncated, _ = self.env.step(actions)
        return obs, reward, terminated, truncated
