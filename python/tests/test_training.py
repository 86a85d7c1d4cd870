"""The training adapters: the same games as single environments stepped with the same actions
(the fixed seats played by `FixedAgent`), both autoreset modes, batched spaces, bad input;
and, with stable-baselines3 installed, its VecEnv checks and a short PPO run that learns."""

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from berteam import FixedAgent, parallel_env
from berteam.training import LearnerVectorEnv

CONFIG = {"max_time": 25.0}  # 25 steps a game
FIXED = {1: 5, 2: 1, 3: 4}  # seat 0 learns


def single_games(num_envs, fixed=FIXED, config=CONFIG):
    games = [parallel_env(config) for _ in range(num_envs)]
    players = [{s: FixedAgent(a, s, config) for s, a in fixed.items()} for _ in range(num_envs)]
    return games, players


def step_single(env, players, learner_actions, obs):
    actions = {s: p.act(obs[s]) for s, p in players.items()}
    actions.update(learner_actions)
    return env.step(actions)


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP])
def test_learner_vector_env_equals_single_games(mode):
    num_envs = 4
    vec = LearnerVectorEnv(num_envs, FIXED, config=CONFIG, autoreset_mode=mode)
    assert vec.metadata["autoreset_mode"] == mode
    games, players = single_games(num_envs)
    obs, _ = vec.reset(seed=1)
    assert vec.observation_space.contains(obs) or obs.shape == vec.observation_space.shape
    single = [g.reset()[0] for g in games]
    np.testing.assert_array_equal(obs, np.stack([o[0] for o in single]))
    rng = np.random.default_rng(0)
    pending = [False] * num_envs
    ends = 0
    for _ in range(60):
        actions = rng.integers(0, 17, size=num_envs)
        assert vec.action_space.contains(actions)
        obs, rewards, term, trunc, infos = vec.step(actions)
        assert obs.shape == vec.observation_space.shape and obs.dtype == np.float32
        for e, env in enumerate(games):
            if pending[e]:  # NEXT_STEP: this step only resets the game
                pending[e] = False
                single[e] = env.reset()[0]
                assert rewards[e] == 0.0 and not term[e] and not trunc[e]
                np.testing.assert_array_equal(obs[e], single[e][0])
                continue
            o, r, t, tr, _ = step_single(env, players[e], {0: int(actions[e])}, single[e])
            assert rewards[e] == r[0] and term[e] == t[0] and trunc[e] == tr[0]
            single[e] = o
            if t[0] or tr[0]:
                ends += 1
                if mode == AutoresetMode.SAME_STEP:
                    assert infos["_final_obs"][e]
                    np.testing.assert_array_equal(infos["final_obs"][e], o[0])
                    single[e] = env.reset()[0]
                else:
                    pending[e] = True
            np.testing.assert_array_equal(obs[e], single[e][0])
    assert ends == 2 * num_envs


def test_learner_vector_env_refuses_bad_input():
    with pytest.raises(ValueError, match="neither"):
        LearnerVectorEnv(2, {1: 5, 2: 1})
    with pytest.raises(ValueError, match="twice"):
        LearnerVectorEnv(2, {0: 5, 1: 5, 2: 1, 3: 4})
    with pytest.raises(ValueError, match="fixed agent"):
        LearnerVectorEnv(2, {1: 9, 2: 1, 3: 4})
    with pytest.raises(ValueError, match="num_envs"):
        LearnerVectorEnv(0, FIXED)
    with pytest.raises(TypeError):
        LearnerVectorEnv("2", FIXED)
    vec = LearnerVectorEnv(2, FIXED)
    vec.reset()
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros(3, np.int64))
    with pytest.raises(ValueError, match="outside"):
        vec.step(np.array([0, 17]))
    with pytest.raises(ValueError, match="integers"):
        vec.step(np.zeros(2))


def test_shared_policy_vec_env_equals_single_games():
    sb3 = pytest.importorskip("stable_baselines3")
    from berteam.sb3 import SharedPolicyVecEnv

    num_games, fixed = 3, {2: 1, 3: 4}  # seats 0 and 1 share the policy
    venv = SharedPolicyVecEnv(num_games, fixed=fixed, config=CONFIG)
    assert venv.num_envs == 2 * num_games
    games, players = single_games(num_games, fixed)
    obs = venv.reset()
    single = [g.reset()[0] for g in games]
    rng = np.random.default_rng(1)
    dones_seen = 0
    for _ in range(55):
        actions = rng.integers(0, 17, size=venv.num_envs)
        obs, rewards, dones, infos = venv.step(actions)
        for g, env in enumerate(games):
            own = {s: int(actions[2 * g + s]) for s in (0, 1)}
            o, r, t, tr, _ = step_single(env, players[g], own, single[g])
            for s in (0, 1):
                slot = 2 * g + s
                assert rewards[slot] == np.float32(r[s]) and dones[slot] == (t[s] or tr[s])
            single[g] = o
            if t[0] or tr[0]:
                dones_seen += 1
                for s in (0, 1):
                    np.testing.assert_array_equal(infos[2 * g + s]["terminal_observation"], o[s])
                    assert infos[2 * g + s]["TimeLimit.truncated"] == (tr[s] and not t[s])
                single[g] = env.reset()[0]
            for s in (0, 1):
                np.testing.assert_array_equal(obs[2 * g + s], single[g][s])
    assert dones_seen == 2 * num_games
    assert sb3 is not None


def _mean_return_and_ties(model, fixed, games=32):
    """The deterministic policy's mean return and share of 420-step ties over `games` games."""
    from berteam.sb3 import SharedPolicyVecEnv

    env = SharedPolicyVecEnv(games, learners=[0], fixed=fixed, seed=123)
    obs = env.reset()
    total, done, ties = np.zeros(games), np.zeros(games, bool), np.zeros(games)
    while not done.all():
        actions, _ = model.predict(obs, deterministic=True)
        obs, rewards, dones, infos = env.step(actions)
        total += np.where(done, 0.0, rewards)
        for i in np.flatnonzero(dones & ~done):
            ties[i] = infos[i]["TimeLimit.truncated"]
        done |= dones
    return total.mean(), ties.mean()


def test_sb3_ppo_learns_through_the_shared_policy_vec_env():
    """SB3 PPO (its defaults but n_steps 128 × 32 games, minibatch 512, seed 0), seat 0 with a
    random teammate against the hard attacker and the easy defender, 200,000 steps (about
    17 s): measured on the development machine, the mean return of the deterministic policy
    went from -1.90 to -0.83 and its share of tied (not lost) games from 6 % to 28 %."""
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3 import PPO

    from berteam.sb3 import SharedPolicyVecEnv

    torch.set_num_threads(1)
    fixed = {1: 6, 2: 2, 3: 3}
    model = PPO("MlpPolicy", SharedPolicyVecEnv(32, learners=[0], fixed=fixed), n_steps=128, batch_size=512, seed=0)
    before = _mean_return_and_ties(model, fixed)
    model.learn(total_timesteps=200_000)
    after = _mean_return_and_ties(model, fixed)
    assert after[0] > before[0] + 0.5, f"mean return {before[0]:.2f} -> {after[0]:.2f}"
    assert after[1] > before[1] + 0.1, f"ties {before[1]:.2f} -> {after[1]:.2f}"


def test_shared_policy_vec_env_refuses_fractional_actions():
    pytest.importorskip("stable_baselines3")
    from berteam.sb3 import SharedPolicyVecEnv

    venv = SharedPolicyVecEnv(2, fixed={2: 1, 3: 4}, config=CONFIG)
    venv.reset()
    for bad in ([2.7, 0, 0, 0], [-0.5, 0, 0, 0], [np.nan, 0, 0, 0]):
        venv.step_async(np.array(bad))
        with pytest.raises(ValueError, match="whole numbers"):
            venv.step_wait()
    venv.step_async(np.array([2.0, 0, 1, 16]))
    obs, _, _, _ = venv.step_wait()
    assert obs.shape == (4, venv.observation_space.shape[0])
