import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import weave  # noqa: F401  (registers weave/Upper-v0)
from weave.gym import WeaveUpperEnv


def test_the_env_passes_gymnasiums_checker(tiny_peak):
    env = WeaveUpperEnv(tiny_peak, predictor="cv", penetration=0.6)
    assert env.observation_space.shape == (3 * 60 * 5 + 1,)
    assert env.action_space.shape == (300,)
    check_env(env, skip_render_check=True)


def test_make_finds_the_registered_env_and_the_hlc_variant(tiny_peak):
    env = gymnasium.make("weave/Upper-v0", scenario=tiny_peak, predictor="cv", penetration=0.2)
    obs, info = env.reset(seed=5)
    assert obs.shape == (901,) and info["penetration"] == 0.2
    hlc = WeaveUpperEnv(tiny_peak, predictor="cv", lower="hlc")
    assert hlc.action_space.shape == (180,)


def test_seeded_resets_and_the_same_actions_repeat_the_episode(tiny_peak):
    def episode(seed):
        env = WeaveUpperEnv(tiny_peak, predictor="cv")
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(0)
        out = [obs]
        rewards = []
        done = False
        while not done:
            obs, r, done, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
            assert set(info) == {"reward_speed", "reward_flow", "reward_miss"}
            assert r == pytest.approx(info["reward_speed"] + info["reward_flow"] - 2 * info["reward_miss"])
            out.append(obs)
            rewards.append(r)
        return np.stack(out), rewards

    a, b, c = episode(11), episode(11), episode(12)
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]
    assert len(a[1]) == 3
    assert not np.array_equal(a[0], c[0])


def test_a_bad_action_raises_naming_the_cell(tiny_peak):
    env = WeaveUpperEnv(tiny_peak, predictor="cv", penetration=0.6)
    env.reset(seed=1)
    a = np.zeros(300, dtype=np.float32)
    a[7] = np.nan
    with pytest.raises(ValueError, match="cell 1, exit_y"):
        env.step(a)
    with pytest.raises(ValueError, match="action: 3 numbers"):
        env.step(np.zeros(3, dtype=np.float32))
