"""The PettingZoo environment: PettingZoo's own API and seed tests, other configurations, and
bad input raising Python exceptions."""

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import berteam
from berteam import FixedAgent, parallel_env

SHORT = {"max_time": 30.0}


def test_pettingzoo_api():
    parallel_api_test(parallel_env(SHORT), num_cycles=400)


def test_pettingzoo_api_3v3_sparse():
    parallel_api_test(parallel_env({"team_size": 3, "max_time": 20.0}, reward="sparse"), num_cycles=100)


def test_pettingzoo_seed():
    parallel_seed_test(lambda: parallel_env(SHORT))


def test_spaces_and_ids_are_pyquaticus():
    env = parallel_env()
    obs, infos = env.reset(seed=3)
    assert env.possible_agents == [0, 1, 2, 3]
    assert env.action_space(0).n == 17
    assert env.observation_space(0).shape == (45,)
    assert obs[0].dtype == np.float32 and set(infos) == {0, 1, 2, 3}
    env3 = parallel_env({"team_size": 3})
    o3, _ = env3.reset()
    assert len(o3) == 6 and o3[0].shape == (21 + 8 * 5,)


def test_a_recorded_game_is_reproduced():
    # The first recorded Pyquaticus 847b episode (the CLI's `berteam play --blue 2,5 --red 2,2`):
    # blue [2, 5] beats red [2, 2] after 258 steps.
    env = parallel_env(reward="sparse")
    obs, _ = env.reset()
    players = [FixedAgent(a, p) for p, a in enumerate([2, 5, 2, 2])]
    steps = 0
    while env.agents:
        obs, rewards, term, trunc, _ = env.step({a: players[a].act(obs[a]) for a in env.agents})
        steps += 1
    assert steps == 258
    assert term[0] and not trunc[0]
    score = env.score()
    assert score["blue_captures"] == 1 and score["red_captures"] == 0


def test_rgb_array_and_svg():
    env = parallel_env(SHORT, render_mode="rgb_array")
    env.reset()
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (400, 800, 3)
    assert frame.std() > 0
    assert env.svg().startswith("<svg")
    assert parallel_env().render() is None
    # A vast field is drawn at fewer pixels a metre, never more than 4,096 a side.
    vast = parallel_env({"world_size": [20000.0, 10000.0]}, render_mode="rgb_array")
    vast.reset()
    assert vast.render().shape == (2048, 4096, 3)


@pytest.mark.parametrize(
    "config, needle",
    [
        ({"no_such_key": 1}, "no_such_key"),
        ({"team_size": 0}, "team_size"),
        ({"max_time": "long"}, "max_time"),
        ({"max_time": float("nan")}, "JSON"),
    ],
)
def test_bad_configs_raise(config, needle):
    with pytest.raises(ValueError, match=needle):
        parallel_env(config)


def test_bad_actions_raise():
    env = parallel_env(SHORT)
    env.reset()
    with pytest.raises(ValueError, match="outside"):
        env.step({0: 17, 1: 0, 2: 0, 3: 0})
    with pytest.raises(ValueError, match="outside"):
        env.step({0: -1, 1: 0, 2: 0, 3: 0})
    with pytest.raises(ValueError, match="no action"):
        env.step({0: 1})
    with pytest.raises(ValueError, match="unknown agents"):
        env.step({0: 1, 1: 0, 2: 0, 3: 0, 9: 0})
    for bad in ("left", "3", 3.7, 3.0, True):
        with pytest.raises(ValueError, match="integers"):
            env.step({0: bad, 1: 0, 2: 0, 3: 0})
    env.step({0: np.int64(3), 1: np.array(2), 2: 0, 3: 0})
    with pytest.raises(ValueError, match="render_mode"):
        parallel_env(render_mode="human")
    with pytest.raises(ValueError, match="reward"):
        parallel_env(reward="dense")
    with pytest.raises(ValueError, match="reset"):
        parallel_env().step({})


def test_fixed_agents_check_their_input():
    with pytest.raises(ValueError, match="fixed agent"):
        FixedAgent(7, 0)
    with pytest.raises(ValueError, match="does not exist"):
        FixedAgent(2, 4)
    for agent, player, seed in ((True, 0, 0), (2, -1, 0), (2, 0, -1), (2, 1.5, 0)):
        with pytest.raises(ValueError, match="fixed agent|player|seed"):
            FixedAgent(agent, player, seed=seed)
    agent = FixedAgent(2, 0)
    with pytest.raises(ValueError, match="45"):
        agent.act(np.zeros(10, np.float32))
    with pytest.raises(ValueError, match="1-D"):
        agent.act(np.zeros((3, 15), np.float32))
    env = parallel_env()
    obs, _ = env.reset()
    batch = np.stack([obs[0], obs[0]])
    assert list(agent.act_batch(batch)) == [agent.act(obs[0])] * 2
    assert berteam.NUM_ACTIONS == 17


def _cli():
    import os
    import pathlib

    path = pathlib.Path(os.environ.get("BERTEAM_BIN", pathlib.Path(__file__).parents[2] / "target" / "release" / "berteam"))
    return path if path.exists() else None


@pytest.mark.parametrize("blue, red", [([2, 5], [1, 3]), ([0, 4], [2, 2]), ([5, 5], [2, 3]), ([1, 2], [0, 5])])
def test_games_equal_the_rust_clis(blue, red):
    # `berteam play --json` (built by `cargo test --release`) against the same game through
    # the Python API: the same steps and score.
    import json
    import subprocess

    cli = _cli()
    if cli is None:
        pytest.skip("the berteam binary is not built")
    text = subprocess.run(
        [str(cli), "play", "--blue", ",".join(map(str, blue)), "--red", ",".join(map(str, red)), "--json"],
        check=True, capture_output=True, text=True,
    ).stdout
    expected = json.loads(text)
    env = parallel_env(reward="sparse")
    obs, _ = env.reset()
    players = [FixedAgent(a, p) for p, a in enumerate(blue + red)]
    steps = 0
    while env.agents:
        obs, *_ = env.step({a: players[a].act(obs[a]) for a in env.agents})
        steps += 1
    assert steps == expected["steps"]
    assert env.score() == expected["score"]


def test_aec_env_passes_pettingzoo_api_test():
    api_test(berteam.env.env(SHORT), num_cycles=200)
    api_test(berteam.env.env({"team_size": 3, "max_time": 20.0}), num_cycles=60)


def test_metadata_has_render_fps():
    assert parallel_env().metadata["render_fps"] == 30
    assert berteam.env.env().metadata["render_fps"] == 30
