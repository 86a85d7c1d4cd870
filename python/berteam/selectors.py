"""Team selectors usable with any game: BERTeam and MCAA's mainland.

Both offer `sample(count, k, captain=None)` → a list of `(members, first, log_prob)`,
`record(team, outcome, weight=1.0)` (outcome in [0, 1]; BERTeam keeps winners, MCAA counts the
islands of winners), `update()` → the mean loss or None, `distribution(k)` → the exact
probability of every ordered team as an `(N,) * k` array, and `save()` / `load(bytes)`.
"""

from __future__ import annotations

from typing import List, Optional, Sequence, Tuple

import numpy as np

from berteam import _core

Team = Tuple[List[int], int, float]


class _Selector:
    _inner: object

    @property
    def num_agents(self) -> int:
        return self._inner.num_agents

    def sample(self, count: int, k: int, captain: Optional[int] = None) -> List[Team]:
        return self._inner.sample(count, k, captain)

    def record(self, team: Sequence[int], outcome: float, weight: float = 1.0) -> bool:
        return self._inner.record(list(team), float(outcome), float(weight))

    def distribution(self, k: int) -> np.ndarray:
        n = self.num_agents
        return self._inner.distribution(k).reshape((n,) * k)

    def save(self) -> bytes:
        return self._inner.save()


class BERTeam(_Selector):
    """BERTeam over `num_agents` agents (the paper's network by default: d_model 128, 4 heads,
    3 + 3 layers, dropout 0.1; Adam 1e-3; a buffer of 5000 winning teams)."""

    def __init__(self, num_agents: int, d_model: int = 128, n_heads: int = 4, layers: int = 3,
                 dropout: float = 0.1, learning_rate: float = 1e-3, capacity: int = 5000, seed: int = 0):
        self._inner = _core.Berteam(num_agents, d_model, n_heads, layers, dropout, learning_rate, capacity, seed)

    def update(self, batch: int = 512, minibatch: int = 64) -> Optional[float]:
        return self._inner.update(batch, minibatch)

    @classmethod
    def load(cls, data: bytes) -> "BERTeam":
        self = cls.__new__(cls)
        self._inner = _core.Berteam.load(data)
        return self


class MCAA(_Selector):
    """MCAA's mainland: each position draws an island from learnt proportions, then an agent
    uniformly within it. `island_of[agent]` numbers the islands from 0."""

    def __init__(self, island_of: Sequence[int], update_rate: Optional[float] = None, seed: int = 0):
        self._inner = _core.Mcaa(list(island_of), update_rate, seed)

    def island_probs(self) -> List[float]:
        return self._inner.island_probs()

    def update(self) -> Optional[float]:
        return self._inner.update()

    @classmethod
    def load(cls, data: bytes) -> "MCAA":
        self = cls.__new__(cls)
        self._inner = _core.Mcaa.load(data)
        return self
