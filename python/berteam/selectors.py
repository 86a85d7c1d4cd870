"""Team selectors usable with any game: BERTeam and MCAA's mainland.

Both offer `sample(count, k, captain=None)` → a list of `(members, first, log_prob)`,
`record(team, outcome, weight=1.0)` (outcome in [0, 1]; BERTeam keeps winners, MCAA counts the
islands of winners), `update()` → the mean loss or None, `distribution(k)` → the exact
probability of every ordered team as an `(N,) * k` array, and `save()` / `load(bytes)`.
"""

from __future__ import annotations

import json
from typing import List, Optional, Sequence, Tuple

import numpy as np

from berteam import _core
from berteam.config import index

#: BERTeam's defaults, read from the Rust library's configs (one source for both languages).
BERTEAM_DEFAULTS = json.loads(_core.selector_defaults())["berteam"]

Team = Tuple[List[int], int, float]


class _Selector:
    _inner: object

    @property
    def num_agents(self) -> int:
        return self._inner.num_agents

    def sample(self, count: int, k: int, captain: Optional[int] = None) -> List[Team]:
        captain = None if captain is None else index("captain", captain)
        return self._inner.sample(index("count", count), index("k", k), captain)

    def record(self, team: Sequence[int], outcome: float, weight: float = 1.0) -> bool:
        members = [index("a team member", m) for m in team]
        return self._inner.record(members, float(outcome), float(weight))

    def distribution(self, k: int) -> np.ndarray:
        n = self.num_agents
        return self._inner.distribution(k).reshape((n,) * k)

    def save(self) -> bytes:
        return self._inner.save()


class BERTeam(_Selector):
    """BERTeam over `num_agents` agents. Every setting left at None takes the library's
    default (`BERTEAM_DEFAULTS`: the paper's network, d_model 128, 4 heads, 3 + 3 layers,
    dropout 0.1; Adam 1e-3; a buffer of 5000 winning teams; updates of 512 samples in
    minibatches of 64, as in coevolution)."""

    def __init__(self, num_agents: int, d_model: Optional[int] = None, n_heads: Optional[int] = None,
                 layers: Optional[int] = None, dropout: Optional[float] = None,
                 learning_rate: Optional[float] = None, capacity: Optional[int] = None, seed: int = 0):
        self._inner = _core.BERTeam(
            index("num_agents", num_agents), d_model, n_heads, layers, dropout, learning_rate, capacity, index("seed", seed)
        )

    def update(self, batch: Optional[int] = None, minibatch: Optional[int] = None) -> Optional[float]:
        sizes = {k: v for k, v in (("batch", batch), ("minibatch", minibatch)) if v is not None}
        return self._inner.update(**sizes)

    @classmethod
    def load(cls, data: bytes) -> "BERTeam":
        self = cls.__new__(cls)
        self._inner = _core.BERTeam.load(data)
        return self


class MCAA(_Selector):
    """MCAA's mainland: each position draws an island from learnt proportions, then an agent
    uniformly within it. `island_of[agent]` numbers the islands from 0."""

    def __init__(self, island_of: Sequence[int], update_rate: Optional[float] = None, seed: int = 0):
        self._inner = _core.MCAA([index("an island", i) for i in island_of], update_rate, index("seed", seed))

    def island_probs(self) -> List[float]:
        return self._inner.island_probs()

    def update(self) -> Optional[float]:
        return self._inner.update()

    @classmethod
    def load(cls, data: bytes) -> "MCAA":
        self = cls.__new__(cls)
        self._inner = _core.MCAA.load(data)
        return self
