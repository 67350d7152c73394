"""Trains a PPO policy briefly on svquad/Reposition-v0 (or Hover-v0) with stable-baselines3, then flies it.

    pip install "./python[gym]" stable-baselines3
    python examples/train_sb3.py [--steps 200000] [--envs 16] [--task Hover]

An example, not a test: it shows the environments plugged into a standard trainer. The
vector environment steps all its episodes on one svquad.Batch in Rust; stable-baselines3 sees
a Gymnasium vector environment through its own wrapper for one.
"""

import argparse

import gymnasium as gym

import svquad  # noqa: F401  (registers svquad/Hover-v0 and svquad/Reposition-v0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=200_000, help="environment steps to train for")
    ap.add_argument("--envs", type=int, default=16, help="episodes stepped together")
    ap.add_argument("--task", choices=["Hover", "Reposition"], default="Reposition")
    args = ap.parse_args()

    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    env_id = f"svquad/{args.task}-v0"
    # One process, n environments: SB3's DummyVecEnv over single svquad environments. (For
    # thousands of environments, svquad's own vector env, gym.make_vec(env_id, num_envs=N,
    # vectorization_mode="vector_entry_point"), steps them all in one call to Rust.)
    venv = make_vec_env(env_id, n_envs=args.envs, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=1024, verbose=1, seed=0)
    model.learn(total_timesteps=args.steps)

    env = gym.make(env_id)
    obs, _ = env.reset(seed=123)
    total, steps = 0.0, 0
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps += 1
        if terminated or truncated:
            break
    print(f"{env_id}: return {total:.1f} in {steps} steps, {info['distance_m']:.2f} m from the target at the end")


if __name__ == "__main__":
    main()
