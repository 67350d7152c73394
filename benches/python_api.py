"""What svquad's Python package costs and how fast it goes, with the installed wheel.

    .venv/bin/python benches/python_api.py [--quick] [--ray]

Prints:

* ``svquad.Batch`` of 1,000 and 10,000 flying paper-model vehicles stepped from Python, on one
  thread and on every core: vehicle-steps per wall second;
* the Python call overhead at n = 1,000: an RL-style loop (attitude setpoints in as an (n, 2)
  array, one step, the (n, 40) state out) against the same steps taken in one call, per
  vehicle-step;
* one Gymnasium step of ``svquad/Hover-v0`` (a 20 ms action, 20 physics steps) and, when
  RotorPy is importable (``pip install rotorpy==1.2.0``: its Gymnasium environment is a plain
  ``gymnasium.Env`` there; from 2.0 on it needs PyTorch and stable-baselines3), one step of
  RotorPy's ``Quadrotor-v0`` (motor speeds commanded, its defaults: 100 Hz, aerodynamics on),
  measured side by side in this run;
* sweep throughput, simulated seconds per wall second: ``sweeps/paper_reposition.toml`` with
  20 gust seeds per point (240 runs of 80 s) on this machine, and with ``--ray`` on a local Ray cluster of two one-CPU nodes started for it
  in a network namespace of its own (as the tests do; needs root for ``unshare``).

A benchmark, not a test: it asserts nothing about speed; CI runs it with --quick only to see
that it runs.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import svquad

REPO = Path(__file__).resolve().parents[1]


def flying_batch(n, threads):
    b = svquad.Batch(n, start={"altitude_m": 10}, threads=threads)
    k = np.arange(n)
    b.position(np.column_stack([10 * np.sin(1 + 0.01 * k), 10 * np.cos(1 + 0.01 * k)]))
    b.plates(np.tile([0.1, -0.05], (n, 1)))
    return b


def batch_rate(n, threads, seconds):
    b = flying_batch(n, threads)
    steps = int(seconds * 1000)
    t = time.perf_counter()
    b.step(steps)
    wall = time.perf_counter() - t
    moved = np.hypot(b.state()[:, 1], b.state()[:, 2])
    assert np.all(moved > 1.0) or seconds < 1.0, "the vehicles did not fly"
    return n * steps / wall


def overhead(n, calls):
    b = flying_batch(n, None)
    t = time.perf_counter()
    b.step(calls)
    one_call = (time.perf_counter() - t) / (n * calls)
    b = flying_batch(n, None)
    att = np.zeros((n, 2))
    t = time.perf_counter()
    for _ in range(calls):
        b.attitude(att)
        b.step(1)
        b.state()
    looped = (time.perf_counter() - t) / (n * calls)
    return one_call, looped


def gym_step(env, steps, options=None):
    env.reset(seed=1, options=options)
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    t = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset(options=options)
    return (time.perf_counter() - t) / steps


def rotorpy_env():
    try:
        import gymnasium as gym
        from rotorpy.learning.quadrotor_environments import QuadrotorEnv  # noqa: F401
        from rotorpy.vehicles.crazyflie_params import quad_params
    except ImportError:
        return None
    return gym.make("Quadrotor-v0", control_mode="cmd_motor_speeds", quad_params=quad_params)


def big_sweep(runs_per_point):
    """The paper's reposition sweep, each of its 12 points flown with `runs_per_point` gust
    seeds (gusts through drag), as a file next to it."""
    text = (REPO / "sweeps" / "paper_reposition.toml").read_text()
    text = text.replace('scenario = "../', f'scenario = "{REPO.as_posix()}/')
    text += f"\n[random]\ncount = {runs_per_point}\nseed = 1\nSIM_SEED = {{ int = [1, 1000000] }}\n"
    text = text.replace("[grid]\n", "[grid]\nSIM_DRAG_LIN = [0.2]\nSIM_GUST_STD = [1.5]\n")
    path = Path(tempfile.mkdtemp()) / "reposition_gusts.toml"
    path.write_text(text)
    return path


def ray_sweep(spec):
    out = Path(tempfile.mkdtemp())
    temp = Path(tempfile.mkdtemp(prefix="svq-ray-"))
    helper = REPO / "tests" / "python" / "ray_cluster_sweep.py"
    script = f'ip link set lo up && exec "{sys.executable}" "{helper}" "{spec}" "{out}" "{temp}"'
    try:
        subprocess.run(["unshare", "--net", "--pid", "--fork", "--mount-proc", "sh", "-c", script], check=True)
        return float((out / "sweep_wall_s.txt").read_text())
    finally:
        shutil.rmtree(out, ignore_errors=True)
        shutil.rmtree(temp, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny runs: only see that it works")
    ap.add_argument("--ray", action="store_true", help="also the sweep on a local Ray cluster")
    args = ap.parse_args()
    seconds = 0.05 if args.quick else 5.0
    cores = os.cpu_count() or 1
    for n in (1000, 10000):
        one = batch_rate(n, 1, seconds)
        print(f"Batch({n}) flying, 1 thread      {one:12.0f} vehicle-steps/s ({1e9 / one:.0f} ns each)")
        if cores > 1:
            all_ = batch_rate(n, None, seconds)
            print(
                f"Batch({n}) flying, {cores} threads     {all_:12.0f} vehicle-steps/s ({1e9 / all_:.0f} ns each), "
                f"{all_ / one:.2f}x one thread, {all_ / 1000 / n:.2f}x real time"
            )
    calls = 20 if args.quick else 2000
    one_call, looped = overhead(1000, calls)
    print(
        f"Python call overhead at n = 1000: {1e6 * (looped - one_call):.4f} µs per vehicle-step "
        f"(attitude in, step(1), state out: {1e9 * looped:.1f} ns; step({calls}) in one call: {1e9 * one_call:.1f} ns)"
    )
    import gymnasium as gym

    steps = 50 if args.quick else 5000
    ours = gym_step(gym.make("svquad/Hover-v0"), steps)
    print(f"Gymnasium step, svquad/Hover-v0 (20 ms of flight):   {1e6 * ours:9.1f} µs")
    theirs = rotorpy_env()
    if theirs is None:
        print("Gymnasium step, RotorPy Quadrotor-v0: RotorPy is not installed (pip install rotorpy==1.2.0)")
    else:
        # RotorPy 1.2's reset reads its options (an empty dict: its defaults).
        r = gym_step(theirs, max(10, steps // 10), options={})
        dt = theirs.unwrapped.t_step if hasattr(theirs.unwrapped, "t_step") else float("nan")
        print(f"Gymnasium step, RotorPy Quadrotor-v0 ({1e3 * dt:.0f} ms of flight): {1e6 * r:9.1f} µs")
    spec = big_sweep(1 if args.quick else 20)
    try:
        t = time.perf_counter()
        table = svquad.sweep(spec)
        wall = time.perf_counter() - t
        sim = float(np.nansum(table["sim_s"]))
        print(f"sweep {spec.name} here: {len(table['run'])} runs, {sim / wall:.0f} simulated s per wall s")
        if args.ray:
            wall = ray_sweep(spec)
            print(f"sweep {spec.name} on a local Ray cluster (2 nodes, 1 CPU each): {sim / wall:.0f} simulated s per wall s")
    finally:
        shutil.rmtree(spec.parent, ignore_errors=True)


if __name__ == "__main__":
    main()
