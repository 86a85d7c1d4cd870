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


def test_a_game_of_other_team_sizes_reaches_every_experiment():
    three = {"team_size": 3, "max_time": 20}
    coevolve = sw.settings_for("coevolve", {"config": {"game": three}}, seed=0)["config"]
    assert coevolve["ppo"]["net"]["obs_len"] == 21 + 8 * 5
    compare = sw.settings_for("compare", {"game": three}, seed=0)["configs"]
    assert {(c["ppo"]["net"]["obs_len"], c["dqn"]["obs_len"]) for c in compare} == {(61, 61)}
    named = sw.settings_for("coevolve", {"config": {"game": three, "ppo": {"net": {"obs_len": 45}}}}, 0)
    with pytest.raises(ValueError, match="45"):
        sw.run("coevolve", named)  # a length named by hand is kept, and refused
    table = sw.run("fixed", sw.settings_for("fixed", {"games": 25, "truth_samples": 1, "min_outcome": 0.25, "game": three}, 0))
    assert len(table["teams"]) == 84 and all(len(t["team"]) == 3 for t in table["teams"])
    model = {"num_agents": 4, "d_model": 16, "n_heads": 2, "encoder_layers": 1, "decoder_layers": 1, "d_ff": 32}
    tiny = {"ppo_agents": 4, "model": model, "generations": 1, "game": three, "snapshot_every": 0, "probe_every": 0}
    small = {"trials": 1, "fixed_samples": 1}
    analysis = sw.run("coevolve", sw.settings_for("coevolve", {"config": tiny, "analysis": small}, 0))
    assert len(analysis["fixed_teams"]) == 84


def test_berteam_follows_the_population_unless_its_size_is_named():
    small = {"d_model": 16, "n_heads": 2, "encoder_layers": 1, "decoder_layers": 1, "d_ff": 32}
    grown = {"ppo_agents": 4, "dqn_agents": 2, "fixed": [2], "model": small}
    s = sw.settings_for("coevolve", {"config": {**grown, "generations": 1, "snapshot_every": 0}}, 0)
    assert s["config"]["model"]["num_agents"] == 7
    assert sw.defaults("coevolve")["config"]["model"]["num_agents"] == 50
    s["analysis"].update(trials=1, fixed_samples=1)
    assert len(sw.run("coevolve", s)["agents"]) == 7, "the CLI's sizing, so the run starts"
    named = {"ppo_agents": 6, "model": {"num_agents": 7}}
    assert sw.settings_for("coevolve", {"config": named}, 0)["config"]["model"]["num_agents"] == 7
