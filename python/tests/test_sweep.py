"""Sweeps on a local Ray cluster, and the in-process experiments they run."""

import pytest

from berteam import sweep as sw

ray = pytest.importorskip("ray")

TINY_FIXED = {"games": 150, "truth_samples": 1}


def test_settings_merge_and_refuse_unknown_keys():
    s = sw.settings_for("compare", {"generations": 3, "eval": {"bootstrap": 5}}, seed=4)
    assert [c["generations"] for c in s["configs"]] == [3] * 4
    assert all(c["seed"] == 4 for c in s["configs"]) and s["eval"]["bootstrap"] == 5
    with pytest.raises(ValueError, match="unknown experiment"):
        sw.settings_for("train", {}, 0)
    with pytest.raises(ValueError, match="no_such_key"):
        sw.run("fixed", sw.settings_for("fixed", {"no_such_key": 1}, 0))


def test_a_sweep_on_a_local_cluster_equals_running_in_process():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        results = sw.sweep("fixed", [TINY_FIXED], seeds=[0, 1])
    finally:
        ray.shutdown()
    assert [r["seed"] for r in results] == [0, 1]
    for r in results:
        assert len(r["results"]["teams"]) == 28
    local = sw.run("fixed", sw.settings_for("fixed", TINY_FIXED, 1))
    # Same seed, same games: the same table (timings aside).
    assert [t["occurrence"] for t in local["teams"]] == [t["occurrence"] for t in results[1]["results"]["teams"]]

