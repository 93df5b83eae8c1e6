"""One RLlib PPO iteration on WeaveUpperEnv (HLC lower level: cheap steps)."""

import math

import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("ray.rllib")
pytest.importorskip("torch")

from weave.rllib import ppo_config, train  # noqa: E402


def test_one_rllib_ppo_iteration_trains_on_the_upper_env(tiny_peak, tmp_path):
    path = tmp_path / "tiny_rllib.toml"
    path.write_text(tiny_peak.to_toml())
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        # 3 upper-level steps per episode (3 s measured): a batch of 24 ends 8 episodes.
        cfg = ppo_config(scenario=str(path), predictor="cv", lower="hlc", batch=24, minibatch=8, env_runners=1)
        (r,) = train(cfg, 1)
    finally:
        ray.shutdown()
    assert r["env_steps_sampled"] >= 24
    ret = r["episode_return_mean"]
    assert ret is not None and math.isfinite(ret) and ret > 0
