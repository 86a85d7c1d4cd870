"""The vectorised environment: identical to stepping single environments, automatic reset,
bad shapes refused."""

import numpy as np
import pytest

from berteam import VectorEnv, parallel_env

CONFIG = {"max_time": 25.0}


def test_vector_equals_single_environments_through_resets():
    num_envs, steps = 5, 70  # games end after 25 steps: every game resets twice
    vec = VectorEnv(num_envs, CONFIG)
    singles = [parallel_env(CONFIG) for _ in range(num_envs)]
    obs, _ = vec.reset()
    single_obs = [env.reset()[0] for env in singles]
    for e in range(num_envs):
        np.testing.assert_array_equal(obs[e], np.stack([single_obs[e][a] for a in range(4)]))
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(steps):
        actions = rng.integers(0, 17, size=(num_envs, 4))
        obs, rewards, term, trunc, infos = vec.step(actions)
        for e, env in enumerate(singles):
            o, r, t, tr, _ = env.step({a: int(actions[e, a]) for a in range(4)})
            last = np.stack([o[a] for a in range(4)])
            np.testing.assert_array_equal(rewards[e], [r[a] for a in range(4)])
            assert term[e] == t[0] and trunc[e] == tr[0]
            if t[0] or tr[0]:
                resets += 1
                np.testing.assert_array_equal(infos["final_observation"][e], last)
                o, _ = env.reset()
                last = np.stack([o[a] for a in range(4)])
            np.testing.assert_array_equal(obs[e], last)
    assert resets == 2 * num_envs


def test_bad_shapes_and_values_raise():
    vec = VectorEnv(3)
    vec.reset()
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros((3, 3), np.int64))
    with pytest.raises(ValueError, match="outside"):
        vec.step(np.full((3, 4), 40))
    with pytest.raises(ValueError, match="integers"):
        vec.step(np.zeros((3, 4)))
    with pytest.raises(ValueError, match="num_envs"):
        VectorEnv(0)
    with pytest.raises(TypeError):
        VectorEnv("4")


def test_bench_runs_and_reports_every_figure(capsys):
    import json

    from berteam import bench

    bench.main(["--seconds", "0.05", "--repeats", "2", "--num-envs", "4", "--json"])
    figures = json.loads(capsys.readouterr().out)
    for key in ("parallel_env_steps_per_s", "vector_env_steps_per_s_4", "learner_vector_env_steps_per_s_4"):
        assert figures[key] > 0
        assert figures[f"{key}_median"] <= figures[key]
    assert figures["repeats"] == 2
    with pytest.raises(SystemExit):
        bench.main(["--repeats", "0"])
