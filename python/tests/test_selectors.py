"""The team selectors: sampling follows the exact distribution, save and load round trips,
learning, and bad results refused."""

import numpy as np
import pytest

from berteam import BERTeam, MCAA


def small():
    return BERTeam(5, d_model=16, n_heads=2, layers=1, seed=3)


def test_berteam_round_trip_and_learning():
    sel = small()
    for _ in range(200):
        sel.record([1, 3], 1.0)
    assert not sel.record([0, 2], 0.0)
    before = sel.distribution(2)
    assert before.shape == (5, 5) and abs(before.sum() - 1) < 1e-9
    copy = BERTeam.load(sel.save())
    np.testing.assert_array_equal(copy.distribution(2), before)
    for _ in range(30):
        loss = sel.update(64, 32)
        assert loss is not None and np.isfinite(loss)
        assert copy.update(64, 32) == loss  # the same generator, the same steps
    after = sel.distribution(2)
    assert after[1, 3] > 5 * before[1, 3], (after[1, 3], before[1, 3])
    np.testing.assert_array_equal(copy.distribution(2), after)
    teams = sel.sample(10, 2, captain=4)
    assert all(4 in members and members[first] == 4 for members, first, _ in teams)


def test_mcaa_learns_the_winning_island_and_round_trips():
    sel = MCAA([0, 0, 1, 1, 2], seed=1)
    for _ in range(300):
        for members, _, _ in sel.sample(8, 2):
            sel.record(members, float(4 in members))
        sel.update()
    assert sel.island_probs()[2] > 0.6
    copy = MCAA.load(sel.save())
    np.testing.assert_array_equal(copy.distribution(2), sel.distribution(2))
    assert copy.sample(3, 2) == sel.sample(3, 2)


@pytest.mark.parametrize("make", [small, lambda: MCAA([0, 1, 1, 2, 2])])
def test_bad_results_are_refused(make):
    sel = make()
    with pytest.raises(ValueError, match="outside the population"):
        sel.record([0, 5], 1.0)
    with pytest.raises(ValueError, match="outcome"):
        sel.record([0, 1], 2.0)
    with pytest.raises(ValueError, match="weight"):
        sel.record([0, 1], 1.0, float("nan"))
    with pytest.raises(ValueError):
        sel.sample(1, 2, captain=9)
    with pytest.raises(ValueError, match="team member"):
        sel.record([0, -1], 1.0)
    with pytest.raises(ValueError, match="count"):
        sel.sample(-1, 2)
    with pytest.raises(ValueError):
        type(sel).load(b"not a selector")


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"d_model": 10**9}, "d_model"),
        ({"n_heads": 3}, "multiple"),
        ({"layers": 10**6}, "layers"),
        ({"num_agents": 10**9}, "num_agents"),
    ],
)
def test_absurd_sizes_are_refused_not_allocated(kwargs, needle):
    args = {"num_agents": 5, **kwargs}
    with pytest.raises(ValueError, match=needle):
        BERTeam(**args)


def test_absurd_requests_are_refused():
    sel = small()
    sel.record([1, 2], 1.0)
    with pytest.raises(ValueError, match="limit"):
        sel.sample(10**9, 2)
    with pytest.raises(ValueError, match="limit"):
        sel.update(10**9, 1)
    with pytest.raises(ValueError, match="minibatch"):
        sel.update(8, 0)
    with pytest.raises(ValueError, match="buffer holds teams of 2"):
        sel.record([3], 1.0)
    with pytest.raises(ValueError, match="limit"):
        MCAA([0, 1]).sample(10**9, 2)


def test_one_name_per_selector_and_defaults_from_the_library():
    from berteam import _core
    from berteam.selectors import BERTEAM_DEFAULTS

    assert _core.BERTeam.__name__ == "BERTeam" and _core.MCAA.__name__ == "MCAA"
    assert not hasattr(_core, "Berteam") and not hasattr(_core, "Mcaa")
    # The library's documented defaults (the paper's network, coevolution's update sizes).
    assert BERTEAM_DEFAULTS == {
        "d_model": 128, "n_heads": 4, "layers": 3, "dropout": 0.1, "learning_rate": 1e-3,
        "capacity": 5000, "batch": 512, "minibatch": 64,
    }
