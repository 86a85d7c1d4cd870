"""`python -m berteam.bench`: environment steps per second of the PettingZoo `ParallelEnv`
(dict API, one game), of the `VectorEnv` (numpy, all cores) and of the training adapters
(`LearnerVectorEnv`, and `SharedPolicyVecEnv` when stable-baselines3 is installed), at 64 and
256 games, with uniformly random actions for the learning seats, resets included. The
adapters' other seats are fixed agents deciding in Rust (1 learner and 3 fixed agents; 2 and
2).

Each figure is measured `--repeats` times (in turns with the others) for `--seconds` each; the
best is reported, with the median beside it (`_median` in `--json`): on a shared host the best
is the machine's speed and the median what another tenant left of it (`timeit`'s advice)."""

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


def adapter_measures(num_envs: int, seconds: float) -> dict:
    """The training adapters' measurements at `num_envs` games, by figure name (the SB3 one only
    when stable-baselines3 is installed)."""
    from berteam.training import LearnerVectorEnv

    fixed = {1: 5, 2: 0, 3: 3}
    measures = {
        f"learner_vector_env_steps_per_s_{num_envs}": lambda: adapter_steps_per_s(
            lambda: (LearnerVectorEnv(num_envs, fixed), num_envs), (num_envs,), seconds
        )
    }
    try:
        from berteam.sb3 import SharedPolicyVecEnv
    except ImportError:
        return measures
    measures[f"sb3_vec_env_steps_per_s_{num_envs}"] = lambda: adapter_steps_per_s(
        lambda: (SharedPolicyVecEnv(num_envs, fixed={2: 0, 3: 3}), num_envs), (2 * num_envs,), seconds
    )
    return measures


def best_and_median(measures: dict, repeats: int) -> dict:
    """Each measure's best and median (`<name>_median`) of `repeats` calls, the calls taken in
    turns (all measures once, then again) so that a noisy minute does not fall on one figure."""
    values = {key: [] for key in measures}
    for _ in range(repeats):
        for key, measure in measures.items():
            values[key].append(measure())
    figures = {}
    for key, vs in values.items():
        vs.sort()
        figures[key], figures[f"{key}_median"] = vs[-1], vs[len(vs) // 2]
    return figures


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--seconds", type=float, default=1.0, help="seconds per measurement")
    p.add_argument("--repeats", type=int, default=3, help="measurements per figure (the best is reported)")
    p.add_argument("--num-envs", type=int, nargs="+", default=[64, 256], help="games in the vectorised environments")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    if args.seconds <= 0 or args.repeats < 1 or any(n < 1 for n in args.num_envs):
        p.error("--seconds must be positive, --repeats and --num-envs at least 1")
    seconds = args.seconds
    measures = {"parallel_env_steps_per_s": lambda: parallel_env_steps_per_s(seconds)}
    for n in args.num_envs:
        measures[f"vector_env_steps_per_s_{n}"] = lambda n=n: vector_env_steps_per_s(n, seconds)
        measures.update(adapter_measures(n, seconds))
    measures["rust_steps_per_s_1core"] = lambda: _core.rust_steps_per_s(seconds)
    figures = best_and_median(measures, args.repeats)
    figures["repeats"] = args.repeats
    figures["cpus"] = os.cpu_count()
    if args.json:
        print(json.dumps(figures))
        return
    print(f"{'env steps/s':<40} {'best':>12} {'median':>12}   (of {args.repeats} runs of {seconds:g} s)")
    for key in measures:
        print(f"{key:<40} {figures[key]:>12,.0f} {figures[key + '_median']:>12,.0f}")
    print("(the simulator alone: rust_steps_per_s_1core; Pyquaticus 847b, the research's simulator: about 113 env steps/s)")


if __name__ == "__main__":
    main()
