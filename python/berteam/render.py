"""A small raster renderer for `render_mode="rgb_array"`: the field, the two halves, the flags
and the players as discs of the config's `agent_radius` (tagged players hollow, flag carriers
ringed). Four pixels a metre, fewer for fields wider than 1,024 m, so that a frame is at most
4,096 pixels a side (and at least one)."""

from __future__ import annotations

import functools
import json

import numpy as np

_BLUE = np.array([40, 90, 220], np.uint8)
_RED = np.array([220, 50, 50], np.uint8)
_SCALE = 4.0  # pixels per metre
_MAX_SIDE = 4096  # pixels


def _disc(frame: np.ndarray, scale: float, x: float, y: float, r: float, colour, hollow: bool = False):
    h, w, _ = frame.shape
    cx, cy = x * scale, h - 1 - y * scale
    rr = max(r * scale, 1.0)
    x0, x1 = max(int(cx - rr), 0), min(int(cx + rr) + 1, w)
    y0, y1 = max(int(cy - rr), 0), min(int(cy + rr) + 1, h)
    if x0 >= x1 or y0 >= y1:
        return
    yy, xx = np.mgrid[y0:y1, x0:x1]
    d2 = (xx - cx) ** 2 + (yy - cy) ** 2
    mask = d2 <= rr * rr
    if hollow:
        mask &= d2 >= (rr - 1.5) ** 2
    frame[y0:y1, x0:x1][mask] = colour


@functools.lru_cache(maxsize=8)
def _agent_radius(config_json: str) -> float:
    """The config's `agent_radius` (parsed once per config, not once per frame)."""
    return json.loads(config_json)["agent_radius"]


def rgb_frame(game) -> np.ndarray:
    """The game's current state as an `(H, W, 3)` uint8 image."""
    w_m, h_m = game.world_size
    scale = min(_SCALE, _MAX_SIDE / max(w_m, h_m))
    w, h = max(int(w_m * scale), 1), max(int(h_m * scale), 1)
    radius = _agent_radius(game.config_json())
    frame = np.full((h, w, 3), 255, np.uint8)
    # Blue's flag and half are on the right (x > W/2), red's on the left.
    frame[:, : w // 2] = (250, 235, 235)
    frame[:, w // 2 :] = (235, 235, 250)
    frame[:, w // 2 - 1 : w // 2 + 1] = 0
    for i, (x, y, taken) in enumerate(game.flags()):
        _disc(frame, scale, x, y, 2.0, (_BLUE if i == 0 else _RED) // 2 + 100, hollow=taken)
    for x, y, _heading, team, tagged, has_flag in game.players():
        colour = _BLUE if team == 0 else _RED
        _disc(frame, scale, x, y, radius, colour, hollow=tagged)
        if has_flag:
            _disc(frame, scale, x, y, 1.6 * radius, (0, 0, 0), hollow=True)
    return frame
