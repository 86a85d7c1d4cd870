"""RLlib PPO on Marine CTF through PettingZoo: the four seats share one policy (self-play).

Run (needs `pip install ./python "ray[rllib]" torch`):

    python python/examples/rllib_ppo.py --iterations 5

Prints, per training iteration, the env steps sampled so far, the steps per second and the
mean episode return of the shared policy. Not part of the test suite (RLlib and PyTorch are
heavy); docs/python.md records a run.
"""

from __future__ import annotations

import argparse
import time

from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
from ray.tune.registry import register_env

from berteam import parallel_env


def make_env(_config=None):
    # Agent ids stay Pyquaticus's integers 0..3 (blue 0, 1; red 2, 3).
    return ParallelPettingZooEnv(parallel_env())


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--runners", type=int, default=1, help="env runners (processes)")
    args = parser.parse_args()

    register_env("marine_ctf", make_env)
    config = (
        PPOConfig()
        .environment("marine_ctf")
        .framework("torch")
        .env_runners(num_env_runners=args.runners)
        .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, *a, **k: "shared")
        .training(train_batch_size=4000)
    )
    algo = config.build_algo()
    start = time.time()
    for i in range(args.iterations):
        result = algo.train()
        runners = result.get("env_runners", {})
        steps = result.get("num_env_steps_sampled_lifetime", runners.get("num_env_steps_sampled_lifetime"))
        ret = runners.get("episode_return_mean")
        elapsed = time.time() - start
        print(f"iteration {i + 1}: {steps} env steps, {steps / elapsed:,.0f} steps/s, "
              f"mean episode return (all seats) {ret}")
    algo.stop()


if __name__ == "__main__":
    main()
