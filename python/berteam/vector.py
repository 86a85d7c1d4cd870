"""Many Marine CTF games stepped together in Rust, spread over the cores, with numpy arrays in
and out and automatic reset."""

from __future__ import annotations

from typing import Any, Mapping, Optional, Tuple

import numpy as np

from berteam import _core
from berteam.config import config_json


class VectorEnv:
    """`num_envs` games of `config`, rewarded by `reward`.

    `reset()` returns observations `(num_envs, agents, obs_len)` float32. `step(actions)` takes
    `(num_envs, agents)` integers and returns observations, rewards `(num_envs, agents)`,
    terminated and truncated `(num_envs,)`, and infos: a game that ended is reset at once, its
    returned observations are the new game's and `infos["final_observation"]` (zeros for the
    games that did not end) holds the last ones. Every game is the same as stepping a single
    `MarineCTF` with the same actions.
    """

    def __init__(self, num_envs: int, config: Optional[Mapping[str, Any]] = None, reward: str = "custom_rew2"):
        if not isinstance(num_envs, (int, np.integer)) or isinstance(num_envs, bool):
            raise TypeError(f"num_envs must be an integer, not {type(num_envs).__name__}")
        probe = _core.Game(config_json(config), reward)
        seats = list(range(probe.num_players))
        self._games = _core.LearnerGames(int(num_envs), seats, [], config_json(config), reward, 0, "same_step")
        self.num_envs = int(num_envs)
        self.num_agents = probe.num_players
        self.obs_len = probe.obs_len
        self.num_actions = _core.NUM_ACTIONS

    def reset(self, seed: Optional[int] = None) -> Tuple[np.ndarray, dict]:
        """Resets every game (the start is deterministic; `seed` is accepted for API
        compatibility)."""
        return self._games.reset(), {}

    def step(self, actions) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        arr = np.asarray(actions)
        if arr.shape != (self.num_envs, self.num_agents):
            raise ValueError(f"actions of shape {arr.shape}, expected {(self.num_envs, self.num_agents)}")
        if not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(f"actions must be integers, not {arr.dtype}")
        obs, rewards, terminated, truncated, final = self._games.step(np.ascontiguousarray(arr, dtype=np.int64))
        done = terminated | truncated
        return obs, rewards, terminated, truncated & ~terminated, {"final_observation": final, "_final_observation": done}

    def close(self):
        pass
