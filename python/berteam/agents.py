"""The fixed-policy agents of Pyquaticus 847b, as the Rust simulator plays them."""

from __future__ import annotations

from typing import Any, Mapping, Optional

import numpy as np

from berteam import _core
from berteam.config import config_json, index

#: Agent indices: 0-2 attackers easy/medium/hard, 3-5 defenders easy/medium/hard, 6 random.
FIXED_AGENTS = {
    0: "attacker easy",
    1: "attacker medium",
    2: "attacker hard",
    3: "defender easy",
    4: "defender medium",
    5: "defender hard",
    6: "random",
}


class FixedAgent:
    """Fixed agent `agent` (see `FIXED_AGENTS`) playing env slot `player` of games of `config`;
    `seed` seeds the random agent. Defenders take the game's keepout and catch radius.

    `act(obs)` takes one normalised observation (what `MarineCTF` returns for that agent) and
    returns an action; `act_batch(obs)` takes `(batch, obs_len)` and returns `(batch,)`. A
    heuristic's action depends only on its observation; the random agent draws from its own
    generator.
    """

    def __init__(self, agent: int, player: int, config: Optional[Mapping[str, Any]] = None, seed: int = 0):
        if isinstance(agent, (bool, np.bool_)) or agent not in FIXED_AGENTS:
            raise ValueError(f"agent {agent!r} is not a fixed agent (0-6)")
        self.agent, self.player = int(agent), index("player", player)
        self._inner = _core.FixedPlayer(agent, self.player, config_json(config), index("seed", seed))

    def act(self, obs) -> int:
        arr = np.ascontiguousarray(obs, dtype=np.float32)
        if arr.ndim != 1:
            raise ValueError(f"act takes one observation (1-D), got shape {arr.shape}; act_batch takes a batch")
        return int(self._inner.act(arr))

    def act_batch(self, obs) -> np.ndarray:
        arr = np.ascontiguousarray(obs, dtype=np.float32)
        if arr.ndim != 2:
            raise ValueError(f"a batch of observations has shape (batch, obs_len), not {arr.shape}")
        return self._inner.act_batch(arr)

    def __repr__(self):
        return f"FixedAgent({self.agent}: {FIXED_AGENTS[self.agent]}, player {self.player})"
