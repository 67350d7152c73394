"""Flies a sweep on a real two-node Ray cluster and writes its table (a helper of
test_sweeps.py, run inside a network namespace of its own).

    python ray_cluster_sweep.py SPEC OUT_DIR TEMP_DIR [--vector-env]

Starts a Ray head and a second node (``ray start``, one CPU each, token authentication on),
joins them as a driver, runs ``svquad.sweep(SPEC, ray=ADDRESS, out=OUT_DIR)``, writes the
cluster's node addresses to OUT_DIR/nodes.txt and the sweep's wall time to
OUT_DIR/sweep_wall_s.txt; with --vector-env, also steps the Ray vector environment against a
local one (OUT_DIR/vector_env.txt); and stops both nodes.
"""

import os
import secrets
import socket
import subprocess
import sys
import time
from pathlib import Path


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def vector_env_check():
    """Steps svquad/Hover-v0 on two Ray actors (one per node: each has one CPU) and locally,
    and says whether every observation, reward and ending agreed."""
    import numpy as np

    from svquad.envs import HoverVectorEnv, RayVectorEnv

    remote = RayVectorEnv("svquad/Hover-v0", num_envs=8, num_workers=2)
    local = [HoverVectorEnv(num_envs=4), HoverVectorEnv(num_envs=4)]
    got = remote.reset(seed=7)[0]
    want = np.concatenate([env.reset(seed=7 + k)[0] for k, env in enumerate(local)])
    same = np.array_equal(got, want)
    rng = np.random.default_rng(0)
    for _ in range(600):  # past the 500-step truncation: the autoresets too
        actions = rng.uniform(-0.2, 0.2, size=(8, 5)).astype(np.float32)
        r = remote.step(actions)
        parts = [env.step(actions[4 * k : 4 * k + 4]) for k, env in enumerate(local)]
        for j in range(4):
            same &= np.array_equal(r[j], np.concatenate([p[j] for p in parts]))
    remote.close()
    return f"equal {bool(same)}\n"


def main():
    spec, out, temp = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
    ray_cli = str(Path(sys.executable).with_name("ray"))
    token = temp / "auth_token"
    token.write_text(secrets.token_hex(32))
    # For the `ray start` commands and for this driver alike.
    os.environ.update(RAY_USAGE_STATS_ENABLED="0", RAY_AUTH_TOKEN_PATH=str(token))
    port = free_port()
    address = f"127.0.0.1:{port}"
    common = ["--num-cpus=1", "--disable-usage-stats", "--node-ip-address=127.0.0.1"]
    subprocess.run(
        [ray_cli, "start", "--head", f"--port={port}", "--include-dashboard=false", f"--temp-dir={temp}", *common],
        check=True,
        capture_output=True,
    )
    try:
        subprocess.run([ray_cli, "start", f"--address={address}", *common], check=True, capture_output=True)
        import ray

        import svquad

        ray.init(address=address, log_to_driver=False)
        nodes = [n["NodeManagerAddress"] for n in ray.nodes() if n["Alive"]]
        (out / "nodes.txt").parent.mkdir(parents=True, exist_ok=True)
        (out / "nodes.txt").write_text("\n".join(nodes) + "\n")
        started = time.perf_counter()
        svquad.sweep(spec, out=out, ray=address)
        (out / "sweep_wall_s.txt").write_text(f"{time.perf_counter() - started}\n")
        if "--vector-env" in sys.argv:
            (out / "vector_env.txt").write_text(vector_env_check())
        ray.shutdown()
    finally:
        subprocess.run([ray_cli, "stop", "--force"], capture_output=True)


if __name__ == "__main__":
    main()
