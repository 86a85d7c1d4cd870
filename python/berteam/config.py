"""Game settings: a dict of `mctf::CtfConfig` keys, checked by the Rust side."""

from __future__ import annotations

import json
from typing import Any, Mapping, Optional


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
