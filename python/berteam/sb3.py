"""A stable-baselines3 `VecEnv` view of Marine CTF (needs `pip install ./python[sb3]`).

`SharedPolicyVecEnv(num_games, learners, fixed)` steps `num_games` games in Rust; every
learning seat of every game is one slot of the `VecEnv` (game-major: slot `g·L + i` is game
`g`'s `i`-th learner), so `PPO("MlpPolicy", venv)` trains one policy shared by all of them,
as SuperSuit's `pettingzoo_env_to_vec_env` would. The other seats play fixed agents in Rust.
A game that ends resets at once; each of its slots reports `done`, its last observation in
`infos[slot]["terminal_observation"]` and `infos[slot]["TimeLimit.truncated"]` when the time
limit ended it, as SB3 expects.
"""

from __future__ import annotations

from typing import Any, List, Mapping, Optional, Sequence

import numpy as np
from gymnasium import spaces

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as e:  # pragma: no cover - exercised only without SB3
    raise ImportError("berteam.sb3 needs stable-baselines3: pip install ./python[sb3]") from e

from berteam import _core
from berteam.config import config_json
from berteam.training import _learner_games


class SharedPolicyVecEnv(VecEnv):
    """`num_games` games in which the seats `learners` learn (default: every seat not in
    `fixed`) and each seat of `fixed` (seat → fixed agent 0-6) plays its fixed agent."""

    def __init__(
        self,
        num_games: int,
        learners: Optional[Sequence[int]] = None,
        fixed: Optional[Mapping[int, int]] = None,
        config: Optional[Mapping[str, Any]] = None,
        reward: str = "custom_rew2",
        seed: int = 0,
    ):
        probe = _core.Game(config_json(config), reward)
        fixed = dict(fixed or {})
        if learners is None:
            learners = [s for s in range(probe.num_players) if s not in fixed]
        self._learners = list(learners)
        self._games = _learner_games(num_games, self._learners, fixed, config, reward, seed, "same_step")
        self._num_games = int(num_games)
        self._actions: Optional[np.ndarray] = None
        obs_space = spaces.Box(-1.0, 1.0, (probe.obs_len,), np.float32)
        self.render_mode = None
        super().__init__(self._num_games * len(self._learners), obs_space, spaces.Discrete(_core.NUM_ACTIONS))

    def reset(self) -> np.ndarray:
        return self._games.reset().reshape(self.num_envs, -1)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self._num_games, len(self._learners))

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        actions, self._actions = self._actions, None
        if not np.issubdtype(actions.dtype, np.integer):
            # Whole-valued floats (some wrappers hand Discrete actions as floats) are taken;
            # anything else is refused rather than truncated.
            whole = np.rint(actions)
            if not np.array_equal(whole, actions):
                raise ValueError(f"actions must be whole numbers in 0..{_core.NUM_ACTIONS - 1}, got {actions}")
            actions = whole.astype(np.int64)
        obs, rewards, terminated, truncated, final = self._games.step(np.ascontiguousarray(actions, dtype=np.int64))
        width = len(self._learners)
        done = terminated | truncated
        ended = np.repeat(done, width)
        infos: List[dict] = [{} for _ in range(self.num_envs)]
        # A game ends once in its 420 steps: most steps have no final observation to hand out.
        if done.any():
            time_limit = np.repeat(truncated & ~terminated, width)
            final = final.reshape(self.num_envs, -1)
            for slot in np.flatnonzero(ended):
                infos[slot] = {"terminal_observation": final[slot], "TimeLimit.truncated": bool(time_limit[slot])}
        return obs.reshape(self.num_envs, -1), rewards.reshape(-1).astype(np.float32), ended, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> List[Any]:
        return [getattr(self, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> List[Any]:
        raise AttributeError(f"the games have no Python method {method_name!r}")

    def env_is_wrapped(self, wrapper_class, indices=None) -> List[bool]:
        return [False] * len(self._get_indices(indices))
