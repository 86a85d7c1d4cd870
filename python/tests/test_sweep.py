"""Sweeps on a local Ray cluster, and the in-process experiments they run."""

import pytest

from berteam import sweep as sw

TINY_FIXED = {"games": 150, "truth_samples": 1}
TINY_COMPARE = {
    "generations": 2,
    "games_per_generation": 2,
    "islands": [{"agents": 3, "hidden": [16], "kind": "Ppo"}, {"agents": 3, "hidden": [16], "kind": "Dqn"}],
    "model": {"num_agents": 6, "d_model": 16, "n_heads": 2, "encoder_layers": 1, "decoder_layers": 1, "d_ff": 32},
    "team_training": {"train_freq": 1, "batch_size": 16, "minibatch": 8},
    "game": {"max_time": 60},
    "eval": {"games_per_pair": 2, "games_per_fixed": 1, "fixed_samples": 1, "bootstrap": 5},
}


def test_settings_merge_and_refuse_unknown_keys():
    s = sw.settings_for("compare", {"generations": 3, "eval": {"bootstrap": 5}}, seed=4)
    assert [c["generations"] for c in s["configs"]] == [3] * 4
    assert all(c["seed"] == 4 for c in s["configs"]) and s["eval"]["bootstrap"] == 5
    with pytest.raises(ValueError, match="unknown experiment"):
        sw.settings_for("train", {}, 0)
    with pytest.raises(ValueError, match="no_such_key"):
        sw.run("fixed", sw.settings_for("fixed", {"no_such_key": 1}, 0))


def test_seeds_run_apart_merge_into_one_table():
    one, two = (sw.run("compare", sw.settings_for("compare", TINY_COMPARE, s)) for s in (1, 2))
    table = sw.merge_tables([one, two])
    assert table["seeds"] == [1, 2] and table["evaluations"] == one["evaluations"] + two["evaluations"]
    for row, a, b in zip(table["rows"], one["rows"], two["rows"]):
        assert row["elo"] == a["elo"] + b["elo"]
        assert row["elo_mean"] == pytest.approx((a["elo"][0] + b["elo"][0]) / 2)
    with pytest.raises(ValueError, match="seed 1 is already"):
        sw.merge_tables([one, one])


def test_sweeps_on_a_local_cluster_equal_running_in_process():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        results = sw.sweep("fixed", [TINY_FIXED], seeds=[0, 1])
        # One training task per algorithm and seed, then one evaluation task per seed.
        tables = sw.sweep("compare", [TINY_COMPARE], seeds=[1])
    finally:
        ray.shutdown()
    local_table = sw.run("compare", sw.settings_for("compare", TINY_COMPARE, 1))
    assert tables[0]["results"]["evaluations"] == local_table["evaluations"]
    assert [r["algorithm"] for r in tables[0]["results"]["rows"]] == [r["algorithm"] for r in local_table["rows"]]
    assert len(local_table["rows"]) == 4 and local_table["generations"] == 2
    assert [r["seed"] for r in results] == [0, 1]
    for r in results:
        assert len(r["results"]["teams"]) == 28
    local = sw.run("fixed", sw.settings_for("fixed", TINY_FIXED, 1))
    # Same seed, same games: the same table (timings aside).
    assert [t["occurrence"] for t in local["teams"]] == [t["occurrence"] for t in results[1]["results"]["teams"]]

