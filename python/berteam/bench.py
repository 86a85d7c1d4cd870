"""`python -m berteam.bench`: environment steps per second of the PettingZoo `ParallelEnv`
(dict API, one game), of the `VectorEnv` (numpy, all cores) and of the training adapters
(`LearnerVectorEnv`, and `SharedPolicyVecEnv` when stable-baselines3 is installed), at 64 and
256 games, with uniformly random actions for the learning seats, resets included. The
adapters' other seats are fixed agents deciding in Rust (1 learner and 3 fixed agents; 2 and
2)."""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from berteam import VectorEnv, _core, parallel_env


def parallel_env_steps_per_s(seconds: float) -> float:
    env = parallel_env()
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        actions = rng.integers(0, 17, size=(1000, 4))
        for row in actions:
            if not env.agents:
                env.reset()
            env.step({0: row[0], 1: row[1], 2: row[2], 3: row[3]})
            steps += 1
    return steps / (time.perf_counter() - start)


def vector_env_steps_per_s(num_envs: int, seconds: float) -> float:
    env = VectorEnv(num_envs)
    rng = np.random.default_rng(1)
    env.reset()
    actions = rng.integers(0, 17, size=(64, num_envs, 4))
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for a in actions:
            env.step(a)
            steps += num_envs
    return steps / (time.perf_counter() - start)


def adapter_steps_per_s(make, shape, seconds: float) -> float:
    """Env steps (games × steps) per second of a training adapter."""
    env, games = make()
    rng = np.random.default_rng(2)
    env.reset()
    actions = rng.integers(0, 17, size=(64,) + shape)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for a in actions:
            if hasattr(env, "step_async"):
                env.step_async(a)
                env.step_wait()
            else:
                env.step(a)
            steps += games
    return steps / (time.perf_counter() - start)


def adapter_figures(num_envs: int, seconds: float) -> dict:
    from berteam.training import LearnerVectorEnv

    fixed = {1: 5, 2: 0, 3: 3}
    figures = {
        f"learner_vector_env_steps_per_s_{num_envs}": adapter_steps_per_s(
            lambda: (LearnerVectorEnv(num_envs, fixed), num_envs), (num_envs,), seconds
        )
    }
    try:
        from berteam.sb3 import SharedPolicyVecEnv
    except ImportError:
        return figures
    figures[f"sb3_vec_env_steps_per_s_{num_envs}"] = adapter_steps_per_s(
        lambda: (SharedPolicyVecEnv(num_envs, fixed={2: 0, 3: 3}), num_envs), (2 * num_envs,), seconds
    )
    return figures


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seconds", type=float, default=3.0, help="seconds per measurement")
    p.add_argument("--num-envs", type=int, nargs="+", default=[64, 256], help="games in the vectorised environments")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    figures = {"parallel_env_steps_per_s": parallel_env_steps_per_s(args.seconds)}
    for n in args.num_envs:
        figures[f"vector_env_steps_per_s_{n}"] = vector_env_steps_per_s(n, args.seconds)
        figures.update(adapter_figures(n, args.seconds))
    figures["rust_steps_per_s_1core"] = _core.rust_steps_per_s(args.seconds)
    figures["cpus"] = os.cpu_count()
    if args.json:
        print(json.dumps(figures))
        return
    for key, value in figures.items():
        if key.endswith("steps_per_s") or "_steps_per_s_" in key:
            print(f"{key:<40} {value:>12,.0f} env steps/s")
    print("(the simulator alone: rust_steps_per_s_1core; Pyquaticus 847b, the research's simulator: about 113 env steps/s)")


if __name__ == "__main__":
    main()
