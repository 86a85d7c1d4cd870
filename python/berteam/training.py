"""Training adapters: many Marine CTF games stepped in Rust (the GIL released, spread over the
cores), seen through the vector APIs that trainers consume.

* `LearnerVectorEnv` is a Gymnasium 1.x `gymnasium.vector.VectorEnv` in which one seat learns
  and every other seat is a fixed agent played in Rust: the single-agent recipe of
  `docs/python.md`, vectorised. Batched spaces, both autoreset modes.
* `SharedPolicyVecEnv` (in `berteam.sb3`, which needs stable-baselines3) is a `VecEnv` with
  every learning seat of every game as one slot, so `PPO("MlpPolicy", venv)` trains one shared
  policy for all of them (parameter sharing, as SuperSuit's `pettingzoo_env_to_vec_env` does).

A game here is the same game as `MarineCTF` stepped with the same actions (the fixed agents
0-5 are deterministic; the random agent 6 draws from each game's own generator, seeded from
`seed`).
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from berteam import _core
from berteam.config import config_json, index


def _learner_games(num_envs, learners: Sequence[int], fixed: Mapping[int, int], config, reward, seed, autoreset):
    if not isinstance(num_envs, (int, np.integer)) or isinstance(num_envs, bool):
        raise TypeError(f"num_envs must be an integer, not {type(num_envs).__name__}")
    pairs = [(index("a seat", seat), index("a fixed agent", agent)) for seat, agent in fixed.items()]
    seats = [index("a learning seat", s) for s in learners]
    return _core.LearnerGames(index("num_envs", num_envs), seats, pairs, config_json(config), reward, index("seed", seed), autoreset)


class LearnerVectorEnv(VectorEnv):
    """`num_envs` games in which seat `learner` learns and each seat of `fixed` (seat → fixed
    agent 0-6) plays its fixed agent; every seat must be one or the other.

    Observations `(num_envs, obs_len)` float32, actions `(num_envs,)` in 0..16, rewards
    `(num_envs,)` (the learner's, `reward` as in `MarineCTF`), terminations and truncations
    `(num_envs,)`. `autoreset_mode`: `AutoresetMode.NEXT_STEP` (Gymnasium's default: the step
    after an episode's last resets that game, ignoring its action, and returns its first
    observation with reward 0) or `AutoresetMode.SAME_STEP` (the game resets at once; its last
    observation is in `infos["final_obs"]`, masked by `infos["_final_obs"]`, and
    `infos["final_info"]` holds its empty info).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        fixed: Mapping[int, int],
        learner: int = 0,
        config: Optional[Mapping[str, Any]] = None,
        reward: str = "custom_rew2",
        seed: int = 0,
        autoreset_mode: AutoresetMode = AutoresetMode.NEXT_STEP,
    ):
        if autoreset_mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode {autoreset_mode!r}: expected NEXT_STEP or SAME_STEP")
        mode = "next_step" if autoreset_mode == AutoresetMode.NEXT_STEP else "same_step"
        self._games = _learner_games(num_envs, [learner], fixed, config, reward, seed, mode)
        self.metadata = {"autoreset_mode": autoreset_mode}
        self.num_envs = int(num_envs)
        obs_len = _core.Game(config_json(config), reward).obs_len
        self.single_observation_space = spaces.Box(-1.0, 1.0, (obs_len,), np.float32)
        self.single_action_space = spaces.Discrete(_core.NUM_ACTIONS)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._same_step = autoreset_mode == AutoresetMode.SAME_STEP

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        """Starts every game (the start is deterministic, as in Pyquaticus 847b; `seed` seeds
        the action space's `sample()`)."""
        if seed is not None:
            self.action_space.seed(seed)
        return self._games.reset()[:, 0, :], {}

    def step(self, actions):
        arr = np.asarray(actions)
        if arr.shape != (self.num_envs,):
            raise ValueError(f"actions of shape {arr.shape}, expected ({self.num_envs},)")
        if not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(f"actions must be integers, not {arr.dtype}")
        obs, rewards, terminated, truncated, final = self._games.step(
            np.ascontiguousarray(arr.reshape(self.num_envs, 1), dtype=np.int64)
        )
        truncated = truncated & ~terminated
        infos: dict = {}
        if self._same_step:
            ended = terminated | truncated
            if ended.any():
                final_obs = np.full(self.num_envs, None, dtype=object)
                for i in np.flatnonzero(ended):
                    final_obs[i] = final[i, 0]
                infos = {"final_obs": final_obs, "_final_obs": ended, "final_info": {}, "_final_info": ended}
        return obs[:, 0, :], rewards[:, 0].astype(np.float64), terminated, truncated, infos

    def close_extras(self, **kwargs):
        pass
