"""The experiments' defaults come from the library, coevolve's from its presets (no Ray needed)."""

import pytest

from berteam import sweep as sw


def test_coevolve_defaults_come_from_the_presets():
    capture = sw.defaults("coevolve")["config"]
    recorded = sw.defaults("coevolve", preset="recorded")["config"]
    assert capture == sw.defaults("coevolve", preset="capture")["config"]
    assert (capture["game"]["flag_keepout"], recorded["game"]["flag_keepout"]) == (5.0, 15.0)
    assert capture["ppo"]["potential_shaping"] == 1.0 and recorded["ppo"]["potential_shaping"] == 0.0
    s = sw.settings_for("coevolve", {"config": {"generations": 3}}, seed=2, preset="recorded")
    assert s["config"]["generations"] == 3 and s["config"]["seed"] == 2
    assert s["config"]["game"]["untag_radius_patch"] is True
    with pytest.raises(ValueError, match="unknown preset"):
        sw.defaults("coevolve", preset="nope")
    with pytest.raises(ValueError, match="presets are coevolve's"):
        sw.defaults("fixed", preset="recorded")
