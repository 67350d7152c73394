"""MuJoCo's time per RK4 step for the same vehicle, on this machine: the yardstick the speed
target of `cargo bench --bench step` is set against (the spec quotes about 7 µs).

    .venv/bin/python benches/mujoco_step.py [--steps N]

Builds the vehicle of validation/mjplant.py (shell on a free joint, two plates on slide
joints, six actuators, RK4 at 1 kHz) from params/default.params, and times `mj_step` alone in a
loop at hover thrust with the plates moving, which is the least a step of it costs: no
controller, no Python between the steps beyond the loop. A benchmark: it prints, it asserts
nothing.
"""

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import mujoco  # noqa: E402

from validation.mjplant import MujocoPlant  # noqa: E402
from validation.params import load_params  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200_000)
    args = ap.parse_args()
    plant = MujocoPlant(load_params())
    plant.place((0.0, 0.0, -1.0e6), 0.0)
    model, data = plant.model, plant.data
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4, model.opt.integrator
    data.ctrl[0:4] = plant.thrust
    data.ctrl[4:6] = (0.02, -0.02)
    best = float("inf")
    for _ in range(5):
        started = time.perf_counter()
        for _ in range(args.steps // 5):
            mujoco.mj_step(model, data)
        best = min(best, (time.perf_counter() - started) / (args.steps // 5))
    print(f"MuJoCo {mujoco.__version__}, RK4 at {1 / model.opt.timestep:.0f} Hz: "
          f"{best * 1e6:.2f} µs per mj_step (best of 5 runs of {args.steps // 5})")


if __name__ == "__main__":
    main()
