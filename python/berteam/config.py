"""Game settings: a dict of `mctf::CtfConfig` keys, checked by the Rust side; and the checks of
the integers Python hands to Rust."""

from __future__ import annotations

import json
import operator
from typing import Any, Mapping, Optional

import numpy as np


def integer(value) -> int:
    """`value` as an int if it is an integer (Python's or numpy's, not a bool); floats and
    strings are refused (`TypeError`) rather than truncated or parsed."""
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{value!r} is a bool, not an integer")
    return operator.index(value)


def index(name: str, value) -> int:
    """`value` as a non-negative int (a seat, agent, count or seed), or a `ValueError` naming
    `name` (instead of the extension's `OverflowError`)."""
    try:
        v = integer(value)
    except TypeError:
        raise ValueError(f"{name} must be a non-negative integer, not {value!r}") from None
    if v < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {v}")
    return v


def config_json(config: Optional[Mapping[str, Any]]) -> Optional[str]:
    """The JSON the Rust side takes; `None` is the research configuration (2v2, 200 x 100 m,
    420 s). Unknown keys and bad values raise `ValueError` there."""
    if config is None:
        return None
    if not isinstance(config, Mapping):
        raise TypeError(f"config must be a dict of CtfConfig keys, not {type(config).__name__}")
    try:
        return json.dumps(dict(config), allow_nan=False)
    except (TypeError, ValueError) as e:
        raise ValueError(f"config is not representable as JSON: {e}") from None
