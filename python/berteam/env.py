"""Marine CTF as a PettingZoo `ParallelEnv` (`parallel_env()`) and, through PettingZoo's
converter, an AEC env (`env()`), with Pyquaticus 847b's agent ids: the integers 0 .. 2n-1,
blue first (not strings, as Pyquaticus has them; PettingZoo's API tests accept both), action
space `Discrete(17)` and normalised observations `Box(-1, 1, (obs_len,))` (values are not
clipped, as in Pyquaticus)."""

from __future__ import annotations

import functools
from typing import Any, Dict, Mapping, Optional

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from berteam import _core
from berteam.config import config_json, integer
from berteam.render import rgb_frame


class MarineCTF(ParallelEnv):
    """Marine Capture-the-Flag, one game at a time.

    `config`: a dict of `CtfConfig` keys (team size, field, time limit, keepout, ...; unknown
    keys raise `ValueError`); `reward`: "custom_rew2" (the research's), "sparse" (Pyquaticus's)
    or "none"; `render_mode`: None or "rgb_array" (frames as `(H, W, 3)` uint8; `svg()` gives a
    vector picture in any mode). Rendering does not change the dynamics.
    """

    # `render_fps` is Pyquaticus 847b's (30). A frame here is one env step, 1 s of game time at
    # the defaults, so a video at that rate plays 30 times faster than the game.
    metadata = {"render_modes": ["rgb_array"], "name": "marine_ctf_v0", "is_parallelizable": True, "render_fps": 30}

    def __init__(
        self,
        config: Optional[Mapping[str, Any]] = None,
        render_mode: Optional[str] = None,
        reward: str = "custom_rew2",
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: expected None or 'rgb_array'")
        self.render_mode = render_mode
        self._game = _core.Game(config_json(config), reward)
        self.possible_agents = list(range(self._game.num_players))
        self.agents = []
        self._obs_len = self._game.obs_len

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return spaces.Box(-1.0, 1.0, (self._obs_len,), np.float32)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return spaces.Discrete(_core.NUM_ACTIONS)

    def _obs_dict(self, obs: np.ndarray) -> Dict[int, np.ndarray]:
        return {a: obs[a] for a in self.agents}

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        """Starts a game. The start is deterministic (as in Pyquaticus 847b); `seed` seeds the
        action spaces' `sample()`."""
        if seed is not None:
            for i, a in enumerate(self.possible_agents):
                self.action_space(a).seed(seed + i)
        self._game.reset()
        self.agents = list(self.possible_agents)
        obs = self._game.observations()
        return self._obs_dict(obs), {a: {} for a in self.agents}

    def step(self, actions: Mapping[int, int]):
        """One step: an action for every live agent. Returns observations, rewards,
        terminations, truncations and infos, keyed by agent; after the last step `agents` is
        empty."""
        if not self.agents:
            raise ValueError("the game is over (or not started): call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for agents {missing}")
        extra = [a for a in actions if a not in self.agents]
        if extra:
            raise ValueError(f"actions for unknown agents {extra}")
        try:
            arr = np.array([integer(actions[a]) for a in self.agents], dtype=np.int64)
        except (TypeError, ValueError, OverflowError) as e:
            raise ValueError(f"actions must be integers in 0..{_core.NUM_ACTIONS - 1}: {e}") from None
        obs, rewards, terminated, truncated = self._game.step(arr)
        agents = self.agents
        out = (
            {a: obs[a] for a in agents},
            {a: float(rewards[a]) for a in agents},
            {a: bool(terminated) for a in agents},
            {a: bool(truncated and not terminated) for a in agents},
            {a: {} for a in agents},
        )
        if terminated or truncated:
            self.agents = []
        return out

    def render(self):
        """An `(H, W, 3)` uint8 frame (render_mode "rgb_array"), else None."""
        if self.render_mode != "rgb_array":
            return None
        return rgb_frame(self._game)

    def svg(self) -> str:
        """The current state as an SVG picture."""
        return self._game.svg()

    def score(self) -> dict:
        """The game's score counters (captures, grabs, tags per team)."""
        import json

        return json.loads(self._game.score_json())

    def state(self) -> np.ndarray:
        """Every agent's observation, concatenated."""
        return self._game.observations().reshape(-1)

    def close(self):
        pass


def parallel_env(
    config: Optional[Mapping[str, Any]] = None,
    render_mode: Optional[str] = None,
    reward: str = "custom_rew2",
) -> MarineCTF:
    """A Marine CTF `ParallelEnv` (see `MarineCTF`)."""
    return MarineCTF(config=config, render_mode=render_mode, reward=reward)


def env(
    config: Optional[Mapping[str, Any]] = None,
    render_mode: Optional[str] = None,
    reward: str = "custom_rew2",
) -> AECEnv:
    """Marine CTF as a PettingZoo AEC env: `parallel_env()` through PettingZoo's
    `parallel_to_aec` (agents act in turn; the game steps once all have acted)."""
    return parallel_to_aec(parallel_env(config=config, render_mode=render_mode, reward=reward))
