"""`python -m berteam.bench`: environment steps per second of the PettingZoo `ParallelEnv`
(dict API, one game) and of the `VectorEnv` (numpy, all cores), with uniformly random actions,
resets included."""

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


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seconds", type=float, default=3.0, help="seconds per measurement")
    p.add_argument("--num-envs", type=int, default=256, help="games in the VectorEnv")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    figures = {
        "parallel_env_steps_per_s": parallel_env_steps_per_s(args.seconds),
        "vector_env_steps_per_s": vector_env_steps_per_s(args.num_envs, args.seconds),
        "rust_steps_per_s_1core": _core.rust_steps_per_s(args.seconds),
        "num_envs": args.num_envs,
        "cpus": os.cpu_count(),
    }
    if args.json:
        print(json.dumps(figures))
        return
    print(f"ParallelEnv (dict API, one game):      {figures['parallel_env_steps_per_s']:>12,.0f} env steps/s")
    print(f"VectorEnv ({args.num_envs} games, numpy, all cores): {figures['vector_env_steps_per_s']:>12,.0f} env steps/s")
    print(f"the simulator alone in Rust (1 core):  {figures['rust_steps_per_s_1core']:>12,.0f} env steps/s")
    print("Pyquaticus 847b (the research's simulator): about 113 env steps/s")


if __name__ == "__main__":
    main()
